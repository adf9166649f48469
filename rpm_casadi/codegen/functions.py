"""The exported functions: CasADi Functions with the C names, per operation mode.

For each mode ``m`` in ``1r2t``, ``2r1t`` (inputs and outputs dense, column-major):

=====================================  =====================================================  =========================
function                               inputs                                                  outputs
=====================================  =====================================================  =========================
``rpm_ik_<m>``                         q[3]                                                    d[4]
``rpm_jacobian_<m>``                   q[3]                                                    J[4x3]
``rpm_inverse_dynamics_<m>``           q[3], qd[3], qdd[3]                                     tau[3]
``rpm_forces_<m>``                     q[3], qd[3], qdd[3], w[4]                               f[4], tau[3]
``rpm_forces_bounded_<m>``             q[3], qd[3], qdd[3], w[4], fmin[4], fmax[4]             f[4], feasible[1]
``rpm_forces_zero_reaction_<m>``       q[3], qd[3], qdd[3]                                     f[4], tau[3]
``rpm_forces_max_margin_<m>``          q[3], qd[3], qdd[3], w[4], fmin[4], fmax[4]             f[4], feasible[1]
``rpm_forces_min_max_<m>``             q[3], qd[3], qdd[3], w[4], fmin[4], fmax[4]             f[4], feasible[1]
``rpm_fk_<m>``                         d[4], q0[3]                                             q[3], residual[1]
=====================================  =====================================================  =========================

Out of reach (a square root of Eq. 6 negative) every output is NaN; at a singular
pose the forces are not finite (NaN or inf). No other output is NaN.

``rpm_fk_<m>`` is the forward kinematics for a real-time loop that reads the actuators'
encoders: :data:`FK_STEPS` Gauss-Newton steps ``q <- q - (J^T J)^-1 J^T (d(q) - d)`` (four
equations, three unknowns; the angle entry wrapped) from ``q0``, a nearby pose such as the
previous sample's, with no line search, so its time is fixed; the angles come back wrapped
to (-pi, pi]. ``residual`` is
``max |d(q) - d|`` [m or rad] at the result: the step converges quadratically from a guess
within about 10 mm and 0.01 rad, and a residual above the caller's tolerance means the guess
was too far or ``d`` is no pose of the mode: NaN when an iterate left the reach, inf when the
result is of another assembly than the paper's (platform below the base, or an angle beyond
pi/2). A start far away may also land on another pose with the same ``d`` (the forward
kinematics of a parallel mechanism has several solutions); the nearest one is the previous
sample's.
:meth:`rpm_casadi.Mechanism.fk` is the robust version (line search, every check).
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass

import casadi as ca

from ..description.modes import OPERATION_MODES, get_mode
from ..description.parameters import Parameters
from ..distribution.methods import CLOSED_FORM_METHODS
from ..distribution.split import method_sx
from ..model.dynamics import Symbolic, symbolic_model
from ..model.forward_kinematics import wrapped_residual

__all__ = ["ExportSpec", "EXPORT_SPECS", "FK_STEPS", "export_functions", "export_functions_of", "fk_function",
           "export_function_names"]

#: Gauss-Newton steps of the exported forward kinematics ``rpm_fk_<m>``.
FK_STEPS = 6


@dataclass(frozen=True)
class ExportSpec:
    """One exported function: base name, inputs and outputs as (name, shape, unit, meaning)."""

    base: str
    inputs: tuple
    outputs: tuple
    summary: str

    def name(self, mode: str) -> str:
        return f"{self.base}_{get_mode(mode).slug}"


_Q = ("q", (3, 1), "rad, m", "pose in the mode's coordinates: (theta, x, z) in 1R2T, (theta, phi, z) in 2R1T")
_QD = ("qd", (3, 1), "rad/s, m/s", "velocity")
_QDD = ("qdd", (3, 1), "rad/s^2, m/s^2", "acceleration")
_W = ("w", (4, 1), "-", "diagonal of the weight W (positive)")
_FMIN = ("fmin", (4, 1), "N, N, N, N m", "lower force bounds (may be -HUGE_VAL)")
_FMAX = ("fmax", (4, 1), "N, N, N, N m", "upper force bounds (may be HUGE_VAL)")
_F = ("f", (4, 1), "N, N, N, N m", "actuator forces, positive along increasing d_i")
_TAU = ("tau", (3, 1), "N m / N", "generalised forces in the mode's coordinates")
_FEAS = ("feasible", (1, 1), "-", "1.0 if f is within the bounds, else 0.0 (then f violates them least)")
_D = ("d", (4, 1), "m, m, m, rad", "actuator values d1-d4 (measured)")
_Q0 = ("q0", (3, 1), "rad, m", "start pose of the iteration: a nearby pose, e.g. the previous sample's")
_RES = ("residual", (1, 1), "m or rad", "max |d(q) - d| at the result (check it against a tolerance)")

EXPORT_SPECS = (
    ExportSpec("rpm_ik", (_Q,), (("d", (4, 1), "m, m, m, rad", "actuator values d1-d4"),),
               "inverse kinematics (Eqs. 6-7, '+' assembly mode)"),
    ExportSpec("rpm_jacobian", (_Q,), (("J", (4, 3), "m/rad, -, rad/m", "actuator Jacobian dd/dq"),),
               "actuator Jacobian J = dd/dq"),
    ExportSpec("rpm_inverse_dynamics", (_Q, _QD, _QDD), (_TAU,), "tau = M(q) qdd + C(q, qd) qd + G(q)"),
    ExportSpec("rpm_forces", (_Q, _QD, _QDD, _W), (_F, _TAU),
               "closed-form split F = W^-1 J (J^T W^-1 J)^-1 tau (Eq. 35)"),
    ExportSpec("rpm_forces_bounded", (_Q, _QD, _QDD, _W, _FMIN, _FMAX), (_F, _FEAS),
               "exact bounded split: min F^T W F s.t. J^T F = tau, fmin <= F <= fmax"),
    ExportSpec("rpm_forces_zero_reaction", (_Q, _QD, _QDD), (_F, _TAU),
               "zero-reaction split F = J4^-T tau4 (no load on the reconfigurable joint)"),
    ExportSpec("rpm_forces_max_margin", (_Q, _QD, _QDD, _W, _FMIN, _FMAX), (_F, _FEAS),
               "max-margin split: largest smallest distance to the bounds, relative to each range"),
    ExportSpec("rpm_forces_min_max", (_Q, _QD, _QDD, _W, _FMIN, _FMAX), (_F, _FEAS),
               "min-max split: min max_i w_i |f_i| within the bounds"),
    ExportSpec("rpm_fk", (_D, _Q0), (("q", (3, 1), "rad, m", "the pose whose actuator values are d"), _RES),
               f"forward kinematics: {FK_STEPS} Gauss-Newton steps from q0 (no line search; check residual)"),
)

#: Exported base name -> distribution method.
_METHOD_OF = {m.export_name: m.name for m in CLOSED_FORM_METHODS}


def export_function_names(modes: Iterable[str] = OPERATION_MODES) -> list[str]:
    """Every exported C function name, in the order of the generated file."""
    return [spec.name(m) for m in modes for spec in EXPORT_SPECS]


@functools.lru_cache(maxsize=16)
def export_functions(params: Parameters, modes: tuple = OPERATION_MODES) -> tuple[ca.Function, ...]:
    """The exported Functions for ``params`` (baked in as constants), one set per mode."""
    return tuple(f for mode in modes for f in export_functions_of(symbolic_model(params, get_mode(mode).name)))


def export_functions_of(s: Symbolic) -> list[ca.Function]:
    """The exported Functions of one mode's model; a parametric model (``s.p`` not empty) adds the
    parameter vector ``p`` as the last input of each."""
    mode = s.mode.name
    out = []
    syms = {"q": s.q, "qd": s.qd, "qdd": s.qdd, "w": ca.SX.sym("w", 4),
            "fmin": ca.SX.sym("fmin", 4), "fmax": ca.SX.sym("fmax", 4)}
    extra = [s.p] if s.p.numel() else []
    reach_ok = ca.mmin(s.radicands) >= 0
    for spec in EXPORT_SPECS:
        if spec.base == "rpm_fk":
            out.append(fk_function(s))
            continue
        ins = [syms[name] for name, *_ in spec.inputs]
        if spec.base == "rpm_ik":
            outs = [s.d]
        elif spec.base == "rpm_jacobian":
            outs = [s.J]
        elif spec.base == "rpm_inverse_dynamics":
            outs = [s.tau]
        else:
            method = _METHOD_OF[spec.base]
            w = syms["w"] if len(spec.inputs) > 3 else ca.SX(ca.DM.ones(4))
            fmin = syms["fmin"] if len(spec.inputs) > 4 else ca.SX(-ca.inf * ca.DM.ones(4))
            fmax = syms["fmax"] if len(spec.inputs) > 4 else ca.SX(ca.inf * ca.DM.ones(4))
            r = method_sx(method, s.J, s.tau, w, fmin, fmax, s.J4, s.tau4, s.grad_g)
            outs = [r["F"], s.tau] if spec.outputs[1][0] == "tau" else [r["F"], r["feasible"]]
        # Out of reach: every output NaN, never a number that looks valid.
        outs = [ca.densify(ca.if_else(reach_ok, o, float("nan") * ca.DM.ones(o.shape))) for o in outs]
        out.append(ca.Function(spec.name(mode), ins + extra, ca.cse(outs),
                               [n for n, *_ in spec.inputs] + ["p"] * len(extra), [n for n, *_ in spec.outputs]))
    return out


def fk_function(s: Symbolic) -> ca.Function:
    """``rpm_fk_<m>`` of one mode's model (see the module doc): ``(d (4,), q0 (3,)[, p]) -> (q (3,), residual)``."""
    extra = [s.p] if s.p.numel() else []
    d, q0 = ca.SX.sym("d", 4), ca.SX.sym("q0", s.q.numel())
    return ca.Function(f"rpm_fk_{s.mode.slug}", [d, q0, *extra], _fk_steps(s, d, q0, extra),
                       ["d", "q0"] + ["p"] * len(extra), ["q", "residual"])


def _fk_steps(s: Symbolic, d: ca.SX, q0: ca.SX, extra: list[ca.SX]) -> list[ca.SX]:
    """``[q, residual]`` after :data:`FK_STEPS` Gauss-Newton steps on ``d(q) = d`` from ``q0``."""
    dj = ca.Function("fk_dj", [s.q, *extra], [s.d, s.J])

    def residual(q: ca.SX) -> tuple[ca.SX, ca.SX]:
        dq, J = dj(q, *extra)
        return wrapped_residual(dq, d), J

    q = q0
    for _ in range(FK_STEPS):
        r, J = residual(q)
        q = q - ca.solve(ca.mtimes(J.T, J), ca.mtimes(J.T, r))
    # The angles wrapped to (-pi, pi]: d(q) is 2 pi periodic in them, so a start a turn away lands a turn away.
    q = ca.vertcat(*(ca.atan2(ca.sin(q[i]), ca.cos(q[i])) if c in ("theta", "phi") else q[i]
                     for i, c in enumerate(s.mode.coordinates)))
    r, _ = residual(q)
    # The paper's assembly only (platform above the base, not flipped), as Mechanism.fk: else residual inf.
    angles = [q[i] for i, c in enumerate(s.mode.coordinates) if c in ("theta", "phi")]
    paper = ca.logic_and(q[s.mode.coordinates.index("z")] > 0, ca.mmax(ca.fabs(ca.vertcat(*angles))) < ca.pi / 2)
    res = ca.mmax(ca.fabs(r))
    res = ca.if_else(paper, res, ca.inf + res)  # inf + NaN: NaN stays NaN (out of reach)
    return [ca.densify(o) for o in ca.cse([q, res])]
