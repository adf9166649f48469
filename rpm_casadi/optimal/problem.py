"""The transcription of an optimal motion into a nonlinear program (CasADi Opti, solved by IPOPT).

Per phase (one operation mode, coordinates q of size n, N intervals of length h = T / N):

- states ``q_k, qd_k`` at the nodes k = 0..N, controls ``qdd_k`` constant on interval k;
- the chain q -> qd -> qdd integrated exactly (multiple shooting in closed form)::

      q_{k+1} = q_k + h qd_k + h^2 / 2 qdd_k,    qd_{k+1} = qd_k + h qdd_k,

  so the motion between the nodes is the piecewise quadratic the output samples;
- forces ``F`` (4) as decision variables at both ends of every interval (with that
  interval's qdd), each with ``J(q)^T F = tau(q, qd, qdd)`` and ``fmin <= F <= fmax``: the
  exact condition of the redundant actuation, no fixed split; the model's own SX graphs
  (:func:`rpm_casadi.model.symbolic_model`) give J and tau;
- optional actuator speeds ``|J qd| <= vmax`` and the workspace margin (each radicand of
  Eq. 6 at least ``margin^2``, link 3's projection on the x-z plane kept off zero) at
  every node;
- the mechanism's range limits of the parameters (z above z_min, strokes d1-d4, base and
  platform joint angles; :mod:`rpm_casadi.description.workspace`) at every node, each side
  that can bind, ``LIMIT_MARGIN`` inside (plus a tightening the caller sets after checking
  the motion between the nodes);
- rest at both ends of each phase (``qd = 0``); the phase's end poses are given or, at a
  switch configuration, ``(theta_s, z_s tan(theta_s), z_s)`` in 1R2T and ``(theta_s, 0, z_s)``
  in 2R1T with ``theta_s, z_s`` fixed or decision variables.

On a fixed straight segment (``segment``) the coordinates are written as
``q = q0 + sigma (q1 - q0)`` with one scalar state ``sigma`` per node instead.

With drives (``drives=``) the motor speeds, torques and their limits are added at every force
column, the RMS torque over the whole motion bounded, and the ``energy`` objective becomes the
electrical energy when the drives have torque constants and resistances (:mod:`.drive_terms`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..description.modes import get_mode
from ..description.parameters import Parameters
from ..description.workspace import LIMIT_NAMES, limit_bounds
from ..distribution.nullspace import cofactor_null_sx, null_vectors
from ..drives.model import Drives
from ..errors import InputError, SolverError
from ..model.batch import evaluate
from ..model.dynamics import model_functions, symbolic_model
from .drive_terms import drive_function, midpoint_function, midpoint_power_function, scale_rows
from .objectives import REGULARISATION, is_electrical
from .options import IpoptOptions
from .switch import switch_poses

__all__ = ["DEFAULT_LIMITS", "LIMIT_MARGIN", "MIN_PROJECTION", "MIN_RADICAND", "PhaseSpec", "PhaseVariables",
           "Transcription", "WarmStart", "limit_sides", "node_function", "null_node_function", "uses_null_form"]

#: Smallest radicand of Eq. (6) allowed with margin 0 [m^2]: keeps each square root differentiable.
MIN_RADICAND = 1e-8
#: Smallest squared length of link 3's projection on the x-z plane [m^2] (d4 is undefined at 0).
MIN_PROJECTION = 1e-6
#: How far inside each mechanism range limit the nodes are kept [m or rad]: above IPOPT's bound relaxation, so that
#: the nodes are strictly within (z > z_min is strict).
LIMIT_MARGIN = 1e-7
#: The values each limited quantity can take at all [m, rad] (order LIMIT_NAMES): a bound at or beyond one of these
#: cannot bind and is not imposed (d4 = atan2(.), the base joints atan2(h, sqrt(radicand)), the platform joints in
#: [0, pi]).
_NATURAL = ((-math.inf, math.inf),) * 4 + ((-math.pi, math.pi),) + ((-math.pi / 2, math.pi / 2),) * 3 + \
    ((0.0, math.pi),) * 3


#: Default pose limits of the optimised motions [rad, m]: an envelope of the paper's workspace that keeps
#: the platform above the sliders and away from folded assemblies.
DEFAULT_LIMITS = {"theta": (-math.pi / 6, math.pi / 6), "phi": (-math.pi / 6, math.pi / 6), "x": (-0.1, 0.1),
                  "z": (0.15, 0.30)}

#: The formulation of the mechanical energy (an internal switch; the benchmark's baseline sets the one before issue 19):
#: ``slacks`` 1 (``|p| = p + 2 s``, ``s >= max(0, -p)``) or 2 (``p = p+ - p-``, integrand ``p+ + p-``); ``simpson``
#: Simpson's rule with the midpoints (one slack only) or the trapezoidal rule on the force columns; ``null`` the forces
#: as ``F_p + n lam`` (:func:`null_node_function`, one variable per force column, no ``J^T F = tau`` constraints):
#: measured, fewer iterations but each dearer (docs/optimal.md), so off.
ENERGY_FORM: dict[str, Any] = {"slacks": 1, "simpson": True, "null": False}

def uses_null_form(objective: str, drives: Drives | None) -> bool:
    """Whether the forces are written in the null-space form (:data:`ENERGY_FORM` ``null``: the mechanical energy,
    no drives)."""
    return objective == "energy" and drives is None and bool(ENERGY_FORM["null"])


#: The value of an expression at the final iterate (``OptiSol.value``): a float for a scalar, else an array.
Value = Callable[[ca.MX], "float | NDArray"]
#: The switch configuration as (1R2T pose, 2R1T pose): numbers, or expressions of the decision variables.
SwitchPoses = tuple[tuple[Any, ...], tuple[Any, ...]]


@functools.lru_cache(maxsize=16)
def node_function(params: Parameters, mode: str) -> ca.Function:
    """The quantities constrained at one node, from the model's SX graphs.

    ``(q, qd, qdd, F) -> (r, rad, proj, v, p, lim)``: the residual ``J^T F - tau`` (n,), the radicands
    of Eq. (6) (3,) [m^2], the squared length of link 3's projection on x-z (1,) [m^2], the
    actuator speeds ``v = J qd`` (4,), the powers ``p = F * v`` (4,) [W] and the quantities of
    the mechanism's range limits (11,) [m, rad], order ``LIMIT_NAMES``.
    """
    s = symbolic_model(params, mode)
    F = ca.SX.sym("F", 4)
    v = ca.mtimes(s.J, s.qd)
    res = ca.mtimes(s.J.T, F) - s.tau
    proj = params.L**2 - s.radicands[2]
    return ca.Function("node", [s.q, s.qd, s.qdd, F], [res, s.radicands, proj, v, F * v, s.limits],
                       ["q", "qd", "qdd", "F"], ["residual", "radicands", "projection", "v", "power", "limits"])


@functools.lru_cache(maxsize=16)
def null_node_function(params: Parameters, mode: str) -> ca.Function:
    """The node function of the null-space form: the forces from one coordinate instead of four.

    ``(q, qd, qdd, lam) -> (F, rad, proj, v, p, lim)``: ``F = J (J^T J)^-1 tau + n lam`` (4,) [N, N, N, N m]
    with n the unit cofactor null vector of ``J^T`` (:func:`~rpm_casadi.distribution.nullspace.cofactor_null_sx`),
    so ``J^T F = tau`` holds identically; the other outputs as :func:`node_function`.
    """
    s = symbolic_model(params, mode)
    lam = ca.SX.sym("lam")
    F = ca.mtimes(s.J, ca.solve(ca.mtimes(s.J.T, s.J), s.tau)) + cofactor_null_sx(s.J) * lam
    v = ca.mtimes(s.J, s.qd)
    proj = params.L**2 - s.radicands[2]
    return ca.Function("node_null", [s.q, s.qd, s.qdd, lam], [F, s.radicands, proj, v, F * v, s.limits],
                       ["q", "qd", "qdd", "lam"], ["F", "radicands", "projection", "v", "power", "limits"])


def _jacobians(params: Parameters, mode: str, q: NDArray) -> NDArray:
    """J (N, 4, n) at the poses q (N, n)."""
    return evaluate(model_functions(params, mode)["jacobian"], len(q), q)[0]


def limit_sides(params: Parameters) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The mechanism limits the NLP imposes: bounds ``lo, hi`` (11,) [m, rad] and which sides bind (bool (11,))."""
    lo, hi = limit_bounds(params)
    nat_lo, nat_hi = np.array(_NATURAL).T
    return lo, hi, np.isfinite(lo) & (lo > nat_lo), np.isfinite(hi) & (hi < nat_hi)


@dataclass
class PhaseSpec:
    """One phase: its mode, end poses (None: the switch configuration), duration (None: free)."""

    mode: str
    start: NDArray | None
    end: NDArray | None
    duration: float | None
    segment: bool = False


@dataclass
class WarmStart:
    """An initial guess of one phase: node values (N + 1, n), controls (N, n), forces (2N, 4), duration [s]."""

    q: NDArray
    qd: NDArray
    qdd: NDArray
    F: NDArray
    duration: float


@dataclass(frozen=True)
class PhaseVariables:
    """The decision variables of one phase, as CasADi expressions of the NLP (one column a node).

    Attributes
    ----------
    mode : str                  the phase's operation mode (its coordinates, n = 3)
    intervals : int             N
    q, qd : MX, shape (n, N + 1)   pose and velocity at the nodes [rad, m; rad/s, m/s]
    qdd : MX, shape (n, N)      acceleration on each interval, constant there [rad/s^2, m/s^2]
    F : MX, shape (4, 2N)       forces [N, N, N, N m]: columns 0..N-1 at the start of each interval,
                                N..2N-1 at its end
    T : MX, scalar              the phase's duration [s] (a variable for ``time``, else a constant)
    t0 : MX, scalar             its start time [s] (the durations of the phases before it)

    On a fixed straight segment ``q``, ``qd``, ``qdd`` are affine expressions of the path
    variables; they are used the same way.
    """

    mode: str
    intervals: int
    q: ca.MX
    qd: ca.MX
    qdd: ca.MX
    F: ca.MX
    T: ca.MX
    t0: ca.MX

    @property
    def h(self) -> ca.MX:
        """The interval length T / N [s]."""
        return self.T / self.intervals

    def between(self, points: int) -> tuple[ca.MX, ca.MX, ca.MX]:
        """Pose, velocity and acceleration at ``points + 1`` instants of every interval (both ends).

        Returns three MX of shape (n, N (points + 1)), interval after interval: the motion is
        exactly the piecewise quadratic that the result samples, so a constraint on these
        columns holds at those instants of the output too.
        """
        m = int(points)
        if m < 1:
            raise InputError(f"points must be a positive integer, got {points!r}")
        N = self.intervals
        taus = (self.h * (j / m) for j in range(m + 1))
        cols_q, cols_qd, cols_qdd = [], [], []
        for tau in taus:
            cols_q.append(self.q[:, :N] + tau * self.qd[:, :N] + (tau**2 / 2) * self.qdd)
            cols_qd.append(self.qd[:, :N] + tau * self.qdd)
            cols_qdd.append(self.qdd)
        order = [j * N + k for k in range(N) for j in range(m + 1)]
        return tuple(ca.horzcat(*c)[:, order] for c in (cols_q, cols_qd, cols_qdd))  # type: ignore[return-value]


@dataclass
class _Phase:
    spec: PhaseSpec
    n: int
    Z: ca.MX
    Zd: ca.MX
    U: ca.MX
    Fh: ca.MX
    T: ca.MX
    A: NDArray
    b: NDArray
    view: PhaseVariables
    pscale: float = 1.0
    #: The null-space form's force coordinates (1, 2N), scaled by ``lscale`` [N] (None: the forces are variables).
    lam: ca.MX | None = None
    lscale: float = 1.0
    slack: list[ca.MX] = field(default_factory=list)
    #: The electrical energy's epigraph slacks (4, 3N: the force columns, then the midpoints) and the powers
    #: they bound (scaled), in order.
    drive_slack: list[tuple[ca.MX, ca.MX]] = field(default_factory=list)



def _simpson(v: PhaseVariables, h: ca.MX) -> tuple[ca.MX, ca.MX, ca.DM]:
    """Simpson's rule on the intervals of a phase (N of length ``h``): the pose and velocity at their midpoints
    (n, N), the transcription's own motion there (``q + h/2 qd + h^2/8 qdd``), and the weights (1, 3N) of the
    columns ``[2N force columns, N midpoints]``, times h."""
    N, half = v.intervals, h / 2
    qm = v.q[:, :N] + half * v.qd[:, :N] + (half**2 / 2) * v.qdd
    qdm = v.qd[:, :N] + half * v.qdd
    return qm, qdm, ca.DM(np.r_[np.full(2 * N, 1.0 / 6.0), np.full(N, 4.0 / 6.0)]).T


def _nodes(x: ca.MX, N: int) -> ca.MX:
    """The columns of a quantity of (q, qd) alone at the N + 1 distinct nodes (of its 2N columns, interval
    starts then interval ends)."""
    return ca.horzcat(x[:, :N], x[:, 2 * N - 1])

class Transcription:
    """The NLP of an optimal motion over one or more phases, built on a :class:`casadi.Opti`.

    Parameters
    ----------
    phases : list of PhaseSpec
        One, or two for a reconfiguration (1R2T then 2R1T through a switch configuration).
    objective : str
        ``time``, ``effort`` or ``energy`` (see :mod:`.objectives`).
    params : Parameters
    intervals : int
        N per phase.
    fmin, fmax : array, shape (4,)
        Bounds [N, N, N, N m] (inf for none), already shrunk if the caller tightens them.
    vmax : array, shape (4,) or None
        Actuator speed bounds [m/s, m/s, m/s, rad/s].
    margin : float [m]
        Each square root of Eq. (6) at least this.
    weights : array, shape (4,)
        Diagonal of W.
    switch : (theta, z) or None
        The switch configuration, fixed; None makes it a decision variable (reconfiguration only).
    limits : dict, optional
        Coordinate name -> (lower, upper) [rad, m] at every node; default :data:`DEFAULT_LIMITS`.
    node_functions : dict, optional
        Mode -> the node Function to use (e.g. compiled, :mod:`.compiled`); default the SX graph.
    fscale, vscale : array, shape (4,)
        Typical force [N, N m] and actuator speed: the variables are scaled by them.
    drives : Drives, optional
        The drive limits at every force column and the RMS torque over the motion (:mod:`.drive_terms`);
        with torque constants and resistances the ``energy`` objective is the electrical energy.
    regen : bool
        With the electrical energy: braking power recovered (else counted as zero).
    midpoint_functions : dict, optional
        Mode -> the mechanical energy's midpoint power Function (e.g. compiled); default the SX graph.
    """

    def __init__(self, phases: Sequence[PhaseSpec], *, objective: str, params: Parameters, intervals: int,
                 fmin: NDArray, fmax: NDArray, vmax: NDArray | None, margin: float, weights: NDArray,
                 switch: tuple[float, float] | None, fscale: NDArray, vscale: NDArray,
                 scales: dict[str, float], limits: Mapping[str, tuple[float, float]] | None = None,
                 node_functions: dict[str, ca.Function] | None = None, drives: Drives | None = None,
                 regen: bool = False, midpoint_functions: dict[str, ca.Function] | None = None,
                 null_functions: dict[str, ca.Function] | None = None) -> None:
        self.opti = opti = ca.Opti()
        self._midpoint_functions = dict(midpoint_functions or {})
        self._null_functions = dict(null_functions or {})
        self.params = params
        self.drives = drives
        self.regen = bool(regen)
        #: Whether the energy objective is the electrical one (drives with kt and R).
        self.electrical = is_electrical(objective, drives)
        self._dshrink = opti.parameter()
        opti.set_value(self._dshrink, 0.0)
        self._rms: list[ca.MX] = []
        self.objective_name = objective
        self.N = int(intervals)
        self.fscale = np.asarray(fscale, dtype=float)
        w = np.asarray(weights, dtype=float)
        self.switch_vars: tuple[ca.MX, ca.MX] | None = None
        self.vscale = np.asarray(vscale, dtype=float)
        # The bounds (scaled) are parameters, so that tightening them re-solves the same NLP.
        self._lo, self._hi, self._vmax = opti.parameter(4), opti.parameter(4), opti.parameter(4)
        self.set_bounds(fmin, fmax, vmax)
        # The mechanism's range limits, as parameters too (tightened after a check between the nodes).
        self._limit_lo, self._limit_hi, self._limit_has_lo, self._limit_has_hi = limit_sides(params)
        self._lim_lo, self._lim_hi = opti.parameter(len(LIMIT_NAMES)), opti.parameter(len(LIMIT_NAMES))
        self.set_limit_tightening(np.zeros(len(LIMIT_NAMES)), np.zeros(len(LIMIT_NAMES)))
        sw = self._switch(switch, params) if len(phases) == 2 else None
        self.phases: list[_Phase] = []
        costs, regs = [], []
        self._rmin = max(margin, 0.0) ** 2 if margin > 0 else MIN_RADICAND
        self._limits = DEFAULT_LIMITS if limits is None else limits
        for spec in phases:
            fn = (node_functions or {}).get(spec.mode) or node_function(params, spec.mode)
            cost, reg = self._add_phase(spec, fn, sw, fmin, fmax, vmax, w, objective)
            costs.append(cost)
            regs.append(reg)
        if drives is not None:  # the RMS torque over the whole motion, against the rated torque
            total = sum((ph.T for ph in self.phases), ca.MX(0.0))
            opti.subject_to(sum(self._rms[1:], self._rms[0]) <= (1 - self._dshrink) ** 2 * total)
        self.cost = sum(costs[1:], costs[0])
        reg = sum(regs[1:], regs[0])
        eps = REGULARISATION[objective]
        self.value_scale = scales["objective"]
        self._total = self.cost / scales["objective"]
        if eps:
            self._total = self._total + eps * reg / scales["effort"]
        self.added_cost: ca.MX = ca.MX(0.0)
        self._has_added_cost = False
        opti.minimize(self._total)

    @property
    def variables(self) -> list[PhaseVariables]:
        """The decision variables of each phase."""
        return [ph.view for ph in self.phases]

    def add_cost(self, expr: ca.MX | float) -> None:
        """Add a scalar ``expr`` to the objective, in the objective's own units (s, N^2 s or J)."""
        scalar = isinstance(expr, (int, float)) or (isinstance(expr, (ca.MX, ca.DM)) and expr.numel() == 1)
        if isinstance(expr, bool) or not scalar:
            shape = f"shape {expr.shape}" if isinstance(expr, (ca.MX, ca.DM)) else type(expr).__name__
            raise InputError(f"add_cost needs a scalar expression of the problem's variables (MX), got {shape}")
        self.added_cost = self.added_cost + ca.MX(expr)
        self._has_added_cost = True
        self.opti.minimize(self._total + self.added_cost / self.value_scale)

    def _switch(self, switch: tuple[float, float] | None, params: Parameters) -> SwitchPoses:
        """The switch configuration as (1R2T pose, 2R1T pose): constants, or of two new decision variables."""
        if switch is not None:
            return switch_poses(float(switch[0]), float(switch[1]))
        opti = self.opti
        th, zs = opti.variable(), opti.variable()
        opti.subject_to(opti.bounded(-np.pi / 3, th, np.pi / 3))
        opti.subject_to(opti.bounded(0.0, zs, 2 * params.L))
        self.switch_vars = (th, zs)
        return switch_poses(th, zs, ca.tan)

    def _add_phase(self, spec: PhaseSpec, fn: ca.Function, sw: SwitchPoses | None, fmin: NDArray, fmax: NDArray,
                   vmax: NDArray | None, w: NDArray, objective: str) -> tuple[ca.MX, ca.MX]:
        """Variables and constraints of one phase; returns its cost and its effort (for the regularisation)."""
        opti, N = self.opti, self.N
        n = fn.size1_in(0)
        if spec.segment:
            q0, q1 = np.asarray(spec.start, float), np.asarray(spec.end, float)
            A, b = (q1 - q0).reshape(n, 1), q0
        else:
            A, b = np.eye(n), np.zeros(n)
        nz = A.shape[1]
        Z, Zd, U = opti.variable(nz, N + 1), opti.variable(nz, N + 1), opti.variable(nz, N)
        T = opti.variable() if spec.duration is None else ca.MX(float(spec.duration))
        if spec.duration is None:
            opti.subject_to(opti.bounded(1e-3, T, 1e4))
        h = T / N
        opti.subject_to(Z[:, 1:] == Z[:, :-1] + h * Zd[:, :-1] + (h**2 / 2) * U)
        opti.subject_to(Zd[:, 1:] == Zd[:, :-1] + h * U)
        self._ends(spec, Z, Zd, sw)
        Q = ca.mtimes(ca.DM(A), Z) + ca.repmat(ca.DM(b), 1, N + 1)
        if not spec.segment:
            for i, c in enumerate(get_mode(spec.mode).coordinates):
                lim = self._limits.get(c)
                if lim is not None:
                    opti.subject_to(opti.bounded(lim[0], Q[i, :].T, lim[1]))
        Qd, Qdd = ca.mtimes(ca.DM(A), Zd), ca.mtimes(ca.DM(A), U)
        cols = (ca.horzcat(Q[:, :N], Q[:, 1:]), ca.horzcat(Qd[:, :N], Qd[:, 1:]), ca.horzcat(Qdd, Qdd))
        null = uses_null_form(objective, self.drives)
        Fh, lam, lscale, (F, rad, proj, v, p, mlim) = self._force_columns(spec.mode, fn, cols, null)
        opti.subject_to(ca.vec(_nodes(rad, N)) >= self._rmin)
        opti.subject_to(ca.vec(_nodes(proj, N)) >= MIN_PROJECTION)
        self._range_limits(_nodes(mlim, N))
        self._bounds(Fh, _nodes(v, N), fmin, fmax, vmax)
        drive = None
        if self.drives is not None:
            drive = self._drive_limits(spec.mode, cols, F, h)
        t0 = sum((p.T for p in self.phases), ca.MX(0.0))
        view = PhaseVariables(mode=spec.mode, intervals=N, q=Q, qd=Qd, qdd=Qdd, F=F, T=T, t0=t0)
        ph = _Phase(spec=spec, n=n, Z=Z, Zd=Zd, U=U, Fh=Fh, T=T, A=A, b=b, view=view, lam=lam,
                    lscale=lscale)
        self.phases.append(ph)
        effort_hat = (h / 2) * ca.sum1(ca.mtimes(ca.DM(w * self.fscale**2).T, Fh * Fh).T)
        if objective == "time":
            return T, effort_hat
        if objective == "effort":
            return effort_hat, effort_hat
        pscale = float(np.max(self.fscale * self.vscale))
        if self.electrical and drive is not None:
            return self._electrical_energy(ph, drive, h, pscale), effort_hat
        return self._mechanical_energy(ph, p, h, pscale), effort_hat

    def _force_columns(self, mode: str, fn: ca.Function, cols: tuple[ca.MX, ca.MX, ca.MX],
                       null: bool) -> tuple[ca.MX, ca.MX | None, float, tuple[ca.MX, ...]]:
        """The forces at the 2N force columns and the node function's outputs there.

        Returns ``Fh`` (4, 2N) the forces over ``fscale``, the null-space coordinates (None unless ``null``) and
        their scale [N], and ``(F, radicands, projection, v, power, limits)``. The forces are decision variables
        with ``J^T F = tau`` as constraints, or with ``null`` (``ENERGY_FORM["null"]``) ``F = F_p + n lam``, one
        variable ``lam`` per column and ``J^T F = tau`` by construction (:func:`null_node_function`)."""
        N2 = cols[0].shape[1]
        if null:
            lam, lscale = self.opti.variable(1, N2), float(np.max(self.fscale))
            nfn = self._null_functions.get(mode) or null_node_function(self.params, mode)
            out = nfn.map(N2)(*cols, lscale * lam)
            return ca.mtimes(ca.diag(ca.DM(1.0 / self.fscale)), out[0]), lam, lscale, tuple(out)
        Fh = self.opti.variable(4, N2)
        F = ca.mtimes(ca.diag(ca.DM(self.fscale)), Fh)
        res, *rest = fn.map(N2)(*cols, F)
        self.opti.subject_to(ca.vec(res) == 0)
        return Fh, None, 1.0, (F, *rest)

    def _mechanical_energy(self, ph: _Phase, p: ca.MX, h: ca.MX, pscale: float) -> ca.MX:
        """The mechanical energy of a phase [J], ``integral of sum_i |p_i| dt`` with ``|p| = p + 2 max(0, -p)`` and
        ``max(0, -p)`` an epigraph slack (``s >= -p / pscale``, ``s >= 0``, minimised); ``p`` (4, 2N) the powers at
        the force columns [W].

        Simpson's rule on every interval as the electrical energy (:meth:`_electrical_energy`): the force columns
        at its ends and its midpoint, the transcription's own motion there and the mean of the end forces projected
        onto ``J^T F = tau`` (:func:`~.drive_terms.midpoint_power_function`), as the energy check carries them.
        ``sum_i p_i = tau^T qd`` whatever the split (``J^T F = tau`` at every column, the midpoints included), so
        only the slacks see the split."""
        if ENERGY_FORM["slacks"] == 2:  # (the formulation before issue 19: p = p+ - p-, integrand p+ + p-)
            pp, pn = self.opti.variable(4, 2 * self.N), self.opti.variable(4, 2 * self.N)
            self.opti.subject_to(ca.vec(pp) >= 0)
            self.opti.subject_to(ca.vec(pn) >= 0)
            self.opti.subject_to(ca.vec(p / pscale - pp + pn) == 0)
            ph.slack, ph.pscale = [pp, pn], pscale
            return pscale * (h / 2) * ca.sum1(ca.sum2(pp + pn))
        if not ENERGY_FORM["simpson"]:  # (the trapezoidal rule on the force columns alone)
            s = self.opti.variable(4, 2 * self.N)  # max(0, -p) / pscale: |p| = p + 2 max(0, -p)
            self.opti.subject_to(ca.vec(s) >= 0)
            self.opti.subject_to(ca.vec(s + p / pscale) >= 0)
            ph.slack, ph.pscale = [s], pscale
            return (h / 2) * ca.sum1(ca.sum2(p + 2 * pscale * s))
        v, N = ph.view, self.N
        qm, qdm, weights = _simpson(v, h)
        fn = self._midpoint_functions.get(ph.spec.mode) or midpoint_power_function(self.params, ph.spec.mode)
        pmid = fn.map(N)(qm, qdm, v.qdd, v.F[:, :N], v.F[:, N:])
        power = ca.horzcat(p, pmid)  # (4, 3N): the force columns, then the midpoints
        opti = self.opti
        s = opti.variable(4, 3 * N)
        opti.subject_to(ca.vec(s) >= 0)
        opti.subject_to(ca.vec(s + power / pscale) >= 0)
        ph.drive_slack, ph.pscale = [(s, -power / pscale)], pscale
        return h * ca.sum2(weights * ca.sum1(power + 2 * pscale * s))

    def _drive_limits(self, mode: str, cols: tuple[ca.MX, ca.MX, ca.MX], F: ca.MX,
                      h: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The drive limits at the 2N force columns of a phase, its RMS integral noted; returns the mechanical
        powers, the copper losses and the load powers (4, 2N) [W]."""
        assert self.drives is not None
        fn = drive_function(self.params, mode, self.drives).map(cols[0].shape[1])
        g, tm2, pm, cu, pl, _, _ = fn(*cols, F, self._dshrink)
        self.opti.subject_to(ca.vec(g) <= ca.MX(0.0))
        self._rms.append((h / 2) * ca.sum2(tm2))
        return pm, cu, pl

    def _electrical_energy(self, ph: _Phase, drive: tuple[ca.MX, ca.MX, ca.MX], h: ca.MX, pscale: float) -> ca.MX:
        """The electrical energy of a phase [J]: the motors' mechanical power (the load power ``P = F d'`` over eta
        when driving, times eta when braking; positive part only unless regen) plus copper losses, each
        ``max(0, .)`` through an epigraph slack (:mod:`.drive_terms`).

        Simpson's rule on every interval, ``h / 6 (p_a + 4 p_m + p_b)``: the force columns at its ends and its
        midpoint, where the motion is the transcription's own (``q + h/2 qd + h^2/8 qdd``) and the forces are
        carried as the check between the nodes carries them (:func:`~.drive_terms.midpoint_function`), so that no
        power can hide between the nodes."""
        dr = self.drives
        assert dr is not None
        v, N = ph.view, self.N
        qm, qdm, weights = _simpson(v, h)
        mid = midpoint_function(self.params, ph.spec.mode, dr).map(N)(
            v.q[:, :N], v.q[:, 1:], qm, qdm, v.qdd, v.F[:, :N], v.F[:, N:])
        mech, copper, load = (ca.horzcat(e, m) for e, m in zip(drive, mid, strict=True))
        opti = self.opti
        u = opti.variable(4, mech.shape[1])  # max(0, P) / pscale
        opti.subject_to(ca.vec(u) >= 0)
        opti.subject_to(ca.vec(u - load / pscale) >= 0)
        k = 1.0 / dr.eta - dr.eta
        power = mech - scale_rows(k, load) + scale_rows(k * pscale, u)
        slacks: list[tuple[ca.MX, ca.MX]] = [(u, load / pscale)]
        if self.regen:
            ph.drive_slack = slacks
            return h * ca.sum2(weights * ca.sum1(power + copper))
        s = opti.variable(4, mech.shape[1])  # max(0, motor power) / pscale
        opti.subject_to(ca.vec(s) >= 0)
        opti.subject_to(ca.vec(s - power / pscale) >= 0)
        ph.drive_slack = slacks + [(s, power / pscale)]
        return h * ca.sum2(weights * ca.sum1(pscale * s + copper))

    def set_drive_shrink(self, shrink: float) -> None:
        """Tighten every drive limit by ``shrink`` in [0, 1): ``shrink tm_peak`` kept free along the envelope, the
        maximum speed and the rated torque times ``1 - shrink`` (the re-solves after a check between the nodes)."""
        self.opti.set_value(self._dshrink, float(shrink))

    def _ends(self, spec: PhaseSpec, Z: ca.MX, Zd: ca.MX, sw: SwitchPoses | None) -> None:
        """Both ends of a phase: the given poses, or the switch configuration; at rest."""
        opti = self.opti
        for k, pose in ((0, spec.start), (self.N, spec.end)):
            if spec.segment:
                opti.subject_to(Z[0, k] == (0.0 if k == 0 else 1.0))
            elif pose is not None:
                opti.subject_to(Z[:, k] == ca.DM(np.asarray(pose, float)))
            elif sw is None:
                end = "start" if k == 0 else "end"
                raise InputError(f"a {spec.mode} phase without a {end} pose ends at the switch configuration, which "
                                 "only a reconfiguration (two phases) has; give the pose")
            else:
                opti.subject_to(Z[:, k] == ca.vertcat(*(sw[0] if spec.mode == "1R2T" else sw[1])))
            opti.subject_to(Zd[:, k] == 0)

    def _bounds(self, Fh: ca.MX, v: ca.MX, fmin: NDArray, fmax: NDArray, vmax: NDArray | None) -> None:
        """Force bounds on every force variable, speed bounds on every node's actuator speeds (as parameters)."""
        opti = self.opti
        for i in range(4):
            if np.isfinite(fmin[i]) and np.isfinite(fmax[i]):
                opti.subject_to(opti.bounded(self._lo[i], Fh[i, :].T, self._hi[i]))
            elif np.isfinite(fmin[i]):
                opti.subject_to(Fh[i, :].T >= self._lo[i])
            elif np.isfinite(fmax[i]):
                opti.subject_to(Fh[i, :].T <= self._hi[i])
            if vmax is not None and np.isfinite(vmax[i]):
                opti.subject_to(opti.bounded(-self._vmax[i], v[i, :].T / self.vscale[i], self._vmax[i]))

    def _range_limits(self, lim: ca.MX) -> None:
        """The mechanism's range limits at every node: ``lim`` (11, N + 1), each side that can bind."""
        opti = self.opti
        for i in range(len(LIMIT_NAMES)):
            if self._limit_has_lo[i]:
                opti.subject_to(lim[i, :].T >= self._lim_lo[i])
            if self._limit_has_hi[i]:
                opti.subject_to(lim[i, :].T <= self._lim_hi[i])

    def set_limit_tightening(self, lower: NDArray, upper: NDArray) -> None:
        """Keep each range limit ``LIMIT_MARGIN + lower`` above its lower and ``LIMIT_MARGIN + upper`` below its
        upper bound at the nodes (arrays (11,) [m, rad], order ``LIMIT_NAMES``)."""
        lo = np.where(self._limit_has_lo, self._limit_lo, 0.0) + LIMIT_MARGIN + np.asarray(lower, dtype=float)
        hi = np.where(self._limit_has_hi, self._limit_hi, 0.0) - LIMIT_MARGIN - np.asarray(upper, dtype=float)
        self.opti.set_value(self._lim_lo, lo)
        self.opti.set_value(self._lim_hi, hi)

    def set_bounds(self, fmin: NDArray, fmax: NDArray, vmax: NDArray | None) -> None:
        """New values of the force and speed bounds (same finiteness as those the NLP was built with)."""
        fs = self.fscale
        self.opti.set_value(self._lo, np.where(np.isfinite(fmin), fmin, 0.0) / fs)
        self.opti.set_value(self._hi, np.where(np.isfinite(fmax), fmax, 0.0) / fs)
        vm = np.ones(4) if vmax is None else np.where(np.isfinite(vmax), vmax, 1.0)
        self.opti.set_value(self._vmax, vm / self.vscale)

    # -- initial guess ------------------------------------------------------------------------
    def set_initial(self, warm: Sequence[WarmStart], switch: tuple[float, float] | None = None) -> None:
        """Set every variable's initial value from one :class:`WarmStart` per phase (and the switch guess)."""
        opti = self.opti
        for ph, ws in zip(self.phases, warm, strict=True):
            if ph.spec.segment:
                d = ph.A[:, 0]
                proj = d / float(d @ d)
                z, zd, u = ((ws.q - ph.b) @ proj)[None, :], (ws.qd @ proj)[None, :], (ws.qdd @ proj)[None, :]
            else:
                z, zd, u = ws.q.T, ws.qd.T, ws.qdd.T
            opti.set_initial(ph.Z, z)
            opti.set_initial(ph.Zd, zd)
            opti.set_initial(ph.U, u)
            if ph.lam is None:
                opti.set_initial(ph.Fh, (ws.F / self.fscale).T)
            else:  # (the guess's null-space coordinates n . F at its force columns)
                J = _jacobians(self.params, ph.spec.mode, np.vstack([ws.q[:-1], ws.q[1:]]))
                opti.set_initial(ph.lam, np.sum(null_vectors(J) * ws.F, axis=1)[None, :] / ph.lscale)
            if ph.spec.duration is None:
                opti.set_initial(ph.T, ws.duration)
            if ph.slack:
                N = self.N
                fn = node_function(self.params, ph.spec.mode).map(2 * N)
                qn = np.vstack([ws.q[:-1], ws.q[1:]]).T
                qdn = np.vstack([ws.qd[:-1], ws.qd[1:]]).T
                p = np.asarray(fn(qn, qdn, np.vstack([ws.qdd, ws.qdd]).T, ws.F.T)[4]) / ph.pscale
                if len(ph.slack) == 2:
                    opti.set_initial(ph.slack[0], np.maximum(p, 0.0) + 1e-6)
                    opti.set_initial(ph.slack[1], np.maximum(-p, 0.0) + 1e-6)
                else:
                    opti.set_initial(ph.slack[0], np.maximum(-p, 0.0) + 1e-6)
        if self.switch_vars is not None and switch is not None:
            opti.set_initial(self.switch_vars[0], switch[0])
            opti.set_initial(self.switch_vars[1], switch[1])
        for ph in self.phases:  # the electrical energy's slacks: the positive parts of the guess's powers
            for slack, power in ph.drive_slack:
                pv = np.asarray(opti.value(power, opti.initial() + opti.value_parameters()), dtype=float)
                opti.set_initial(slack, np.maximum(pv, 0.0) + 1e-6)

    def set_initial_from(self, values: dict[str, Any]) -> None:
        """Warm start from the raw values of an earlier solve of the same structure (:meth:`values`)."""
        opti = self.opti
        opti.set_initial(opti.x, values["x"])
        opti.set_initial(opti.lam_g, values["lam_g"])

    # -- solving --------------------------------------------------------------------------------
    def configure(self, ipopt: IpoptOptions, extra: Mapping[str, Any] | None = None) -> None:
        """Choose IPOPT (exact Hessian) with ``ipopt``'s options (and ``extra`` ones, e.g. a warm restart's);
        its ``jit`` compiles the NLP's derivatives to C."""
        plugin: dict[str, Any] = {"expand": False, "print_time": False, "detect_simple_bounds": True,
                                  "show_eval_warnings": False}
        if ipopt.jit:
            plugin.update({"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"], "verbose": False}})
        opts = {**(extra or {}), **ipopt.solver_options(self.objective_name)}
        self.opti.solver("ipopt", plugin, opts)

    def solve(self) -> tuple[bool, dict[str, Any], Value]:
        """Run IPOPT; returns (success, stats, value) where value(expr) reads the final iterate."""
        opti = self.opti
        try:
            sol = opti.solve()
            return True, opti.stats(), sol.value
        except RuntimeError as exc:
            try:  # IPOPT ran and stopped short: its status decides (see the caller)
                return False, opti.stats(), opti.debug.value
            except RuntimeError:  # the solver never ran (e.g. its jit compile failed)
                raise SolverError(f"IPOPT could not be started: {exc}") from exc

    def values(self, value: Value) -> dict[str, Any]:
        """The raw primal and dual values (for a warm start of the next solve)."""
        return {"x": value(self.opti.x), "lam_g": value(self.opti.lam_g)}

    def phase_values(self, value: Value) -> list[dict[str, Any]]:
        """Per phase: duration T [s], node q, qd (N + 1, n), controls qdd (N, n), forces (2N, 4)."""
        out = []
        for ph in self.phases:
            Z = np.atleast_2d(value(ph.Z)).reshape(ph.A.shape[1], -1)
            Zd = np.atleast_2d(value(ph.Zd)).reshape(ph.A.shape[1], -1)
            U = np.atleast_2d(value(ph.U)).reshape(ph.A.shape[1], -1)
            T = float(value(ph.T))
            q = (ph.A @ Z).T + ph.b
            out.append({"duration": T, "q": q, "qd": (ph.A @ Zd).T, "qdd": (ph.A @ U).T,
                        "F": (np.asarray(value(ph.Fh)).reshape(4, -1) * self.fscale[:, None]).T})
        return out

    def switch_value(self, value: Value) -> tuple[float, float] | None:
        """The switch configuration (theta, z) of the final iterate, if it was a decision variable."""
        if self.switch_vars is None:
            return None
        return float(value(self.switch_vars[0])), float(value(self.switch_vars[1]))

    def objective_value(self, value: Value) -> float:
        """The objective (without the regularisation and the added costs) at the final iterate [s, N^2 s or J]."""
        return float(value(self.cost))

    def added_cost_value(self, value: Value) -> float:
        """The costs added with :meth:`add_cost` at the final iterate (0 without any)."""
        return float(value(self.added_cost)) if self._has_added_cost else 0.0
