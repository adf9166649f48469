"""The acceptance screen of the one-sample fast path, as two small SX Functions.

:class:`~rpm_casadi.backend.SingleSample` runs the kinematics of one sample on bound buffers;
whether the result may be returned as it is (or the generic, batched path must decide and
raise its error) is a few dozen comparisons. Written in Python they cost more than the C code
they guard; here they are CasADi Functions on the SX virtual machine whose inputs are bound
to the very buffers the kinematics read and write, so a screen is one call and one float read.

:func:`screen_function` takes q, qd, qdd (3,) and the kinematics' outputs radicands (3,), q4
(4,), J (12, column-major), tau (3,), limits (11,) (order :data:`SCREEN_INPUTS`) and gives
``ok`` (3,), 1.0 or 0.0 for

0. ``ik``: every radicand >= 0, link 3's projection on the x-z plane at least
   :data:`MIN_PROJECTION`, the angle coordinates in [-pi, pi], the range limits met (z > z_min
   strictly, the others closed; d1..d4 are among them), q, radicands, q4 and limits finite;
1. ``jacobian``: 0 and J finite;
2. ``inverse_dynamics``: 1 and qd, qdd, tau finite;

and with ``condition=True`` (inputs w and a threshold added)

3. ``forces`` (pinv): 2 and the condition number of ``J^T W^-1 J`` (closed-form
   eigenvalues) at most the threshold (:func:`condition_function` alone). Every comparison with a NaN is
false, so anything undecided screens out (0.0).

:func:`fk_screen_function` screens a result of the exported forward kinematics ``rpm_fk_<m>``
(:data:`FK_SCREEN_INPUTS`): it passes only where :func:`~rpm_casadi.model.forward_kinematics`
would return the same pose, with a margin wherever that path's checks are decided near a bound.
"""

from __future__ import annotations

import functools
import math
from types import ModuleType
from typing import Any

import casadi as ca
import numpy as np

from ..description.modes import get_mode
from ..description.parameters import Parameters
from ..description.workspace import limit_bounds
from ..model.forward_kinematics import (
    BRANCH_TOL,
    COND_MAX,
    MIN_PROJECTION,
    STEP_TOL,
    fk_reach_ok,
    fk_residual_function,
    wrapped_residual,
)

__all__ = ["FK_SCREEN_INPUTS", "MIN_PROJECTION", "SCREEN_INPUTS", "condition_function",
           "fk_screen_function", "link3_projection", "screen_function", "within_reach"]


#: (name, size) of the screen's inputs, in order.
SCREEN_INPUTS = (("q", 3), ("qd", 3), ("qdd", 3), ("radicands", 3), ("q4", 4), ("J", 12), ("tau", 3),
                 ("limits", 11))

#: (name, shape) of the forward kinematics screen's inputs, in order: the measured d, the start q0, the
#: result q and residual of ``rpm_fk_<m>``, the caller's tolerance, and the kinematics at q.
FK_SCREEN_INPUTS = (("d", (4, 1)), ("q0", (3, 1)), ("q", (3, 1)), ("residual", (1, 1)), ("tol", (1, 1)),
                    ("radicands", (3, 1)), ("q4", (4, 1)), ("d_q", (4, 1)), ("J", (4, 3)), ("limits", (11, 1)))
#: The forward kinematics screen passes cond(J) up to COND_MAX times this (its bound of the condition
#: number of J^T J is accurate there; the general path decides nearer the limit).
_FK_COND_SAFETY = 1e-4

#: The coordinates that are angles [rad]; they must lie in [-pi, pi].
_ANGLES = ("theta", "phi")


def link3_projection(q4: Any, *, a: float, xp: ModuleType = np) -> Any:
    """Length of link 3's projection on the x-z plane [m]: |(B3x, B3z)| with B3 = o' + R (0, a, 0).

    ``q4`` is (theta, phi, x, z) [rad, rad, m, m]: four arrays of N samples (e.g. ``q4.T`` of an
    (N, 4) array) with ``xp = numpy``, four floats with ``xp = math`` or four SX with
    ``xp = casadi``; ``a`` [m] the platform's attachment radius. R = Ry(theta) Rx(phi) as in
    :mod:`rpm_casadi.model.kinematics`.
    """
    theta, phi, x, z = q4
    s = a * xp.sin(phi)
    return xp.hypot(x + s * xp.sin(theta), z + s * xp.cos(theta))


def within_reach(min_radicand: float, min_projection: float) -> bool:
    """The reach screen: every limb's radicand (Eq. 6) non-negative and link 3 not along y.

    ``min_radicand`` is the smallest radicand of the samples, ``min_projection`` the shortest
    :func:`link3_projection`. NaN fails.
    """
    return bool(min_radicand >= 0 and min_projection >= MIN_PROJECTION)


def _all(terms: list[ca.SX]) -> ca.SX:
    """The product of 0/1 terms: 1 when every one holds."""
    out = terms[0]
    for x in terms[1:]:
        out = out * x
    return out


def _finite(*vs: ca.SX) -> ca.SX:
    """1 when every entry of the vectors is finite: their sum is (an inf or a NaN makes it inf or NaN;
    a sum that overflows screens out too, which only sends the sample to the generic path)."""
    return ca.fabs(ca.sum1(ca.vertcat(*vs))) < math.inf


def _condition_ok(J: ca.SX, w: ca.SX, threshold: ca.SX) -> ca.SX:
    """cond(J^T W^-1 J) <= threshold by the closed-form eigenvalues of the symmetric 3x3 matrix."""
    a, b, c = J[0:4], J[4:8], J[8:12]  # the columns of J (4, 3)
    va, vb = a / w, b / w
    g00, g01, g02 = ca.dot(va, a), ca.dot(va, b), ca.dot(va, c)
    g11, g12, g22 = ca.dot(vb, b), ca.dot(vb, c), ca.dot(c / w, c)
    q = (g00 + g11 + g22) / 3.0
    a, b, c = g00 - q, g11 - q, g22 - q
    p = ca.sqrt((a * a + b * b + c * c + 2.0 * (g01 * g01 + g02 * g02 + g12 * g12)) / 6.0)
    det = a * (b * c - g12 * g12) - g01 * (g01 * c - g12 * g02) + g02 * (g01 * g12 - b * g02)
    r = ca.fmax(-1.0, ca.fmin(1.0, det / (2.0 * p * p * p)))  # p = 0 (G = q I): NaN, screened out
    phi = ca.acos(r) / 3.0
    hi, lo = q + 2.0 * p * ca.cos(phi), q + 2.0 * p * ca.cos(phi + 2.0 * math.pi / 3.0)
    return (lo > 0) * (hi <= threshold * lo)


@functools.lru_cache(maxsize=128)
def screen_function(params: Parameters, mode: str, *, condition: bool = False) -> ca.Function:
    """The screen of an operation mode (see the module doc), an SX Function.

    With ``condition`` it also takes the pinv split's normalised weights w (4,) and a threshold
    (1,) and gives a fourth flag, ``forces``: the third and cond(J^T W^-1 J) <= threshold.
    """
    m = get_mode(mode)
    q, qd, qdd, rad, q4, J, tau, lim = (ca.SX.sym(n, k) for n, k in SCREEN_INPUTS)
    lo, hi = limit_bounds(params)
    # A limited quantity compared with a finite bound on each side is finite when it passes (NaN fails
    # every comparison); the others (z above z_min, unbounded ranges) are summed into the finiteness test.
    both = [k for k in range(len(lo)) if k > 0 and math.isfinite(lo[k]) and math.isfinite(hi[k])]
    rest = ca.vertcat(*(lim[k] for k in range(len(lo)) if k not in both))
    ik = [_finite(q, rad, q4, rest), *(rad[i] >= 0 for i in range(3)),
          link3_projection([q4[i] for i in range(4)], a=params.a, xp=ca) >= MIN_PROJECTION,
          *(ca.fabs(q[i]) <= math.pi for i, c in enumerate(m.coordinates) if c in _ANGLES),
          lim[0] > float(lo[0])]
    ik += [lim[k] >= float(lo[k]) for k in range(1, len(lo)) if math.isfinite(lo[k])]
    ik += [lim[k] <= float(hi[k]) for k in range(1, len(hi)) if math.isfinite(hi[k])]
    ok_ik = _all(ik)
    ok_jac = ok_ik * _finite(J)
    ok_dyn = ok_jac * _finite(qd, qdd, tau)
    ins, names, flags = [q, qd, qdd, rad, q4, J, tau, lim], [n for n, _ in SCREEN_INPUTS], [ok_ik, ok_jac, ok_dyn]
    if condition:
        w, thr = ca.SX.sym("w", 4), ca.SX.sym("cond_threshold")
        ins, names, flags = ins + [w, thr], names + ["w", "cond_threshold"], flags + [ok_dyn * _condition_ok(J, w, thr)]
    return ca.Function(f"rpm_screen{'_forces' if condition else ''}_{m.slug}", ins, [ca.vertcat(*flags)], names,
                       ["ok"])


@functools.lru_cache(maxsize=1)
def condition_function() -> ca.Function:
    """``(J (12,), w (4,), threshold) -> ok``: 1.0 when cond(J^T W^-1 J) <= threshold, the test that
    ``screen_function(..., condition=True)`` adds."""
    J, w, thr = ca.SX.sym("J", 12), ca.SX.sym("w", 4), ca.SX.sym("cond_threshold")
    return ca.Function("rpm_screen_condition", [J, w, thr], [_condition_ok(J, w, thr)], ["J", "w", "cond_threshold"],
                       ["ok"])


def _gauss_newton(J: ca.SX, r: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The Gauss-Newton step (J^T J)^-1 J^T r of a 4x3 J, by the adjugate of the symmetric G = J^T J
    (inf or NaN where G is singular), and 1 where cond(G) is surely at most ``(COND_MAX / 10^4)^2``:
    ``trace(G)^3 / (4 det G)`` bounds it from above (the smallest eigenvalue is at least
    ``det / (trace / 2)^2``)."""
    G, b = ca.mtimes(J.T, J), ca.mtimes(J.T, r)
    c00 = G[1, 1] * G[2, 2] - G[1, 2] * G[1, 2]
    c01 = G[0, 2] * G[1, 2] - G[0, 1] * G[2, 2]
    c02 = G[0, 1] * G[1, 2] - G[0, 2] * G[1, 1]
    c11 = G[0, 0] * G[2, 2] - G[0, 2] * G[0, 2]
    c12 = G[0, 1] * G[0, 2] - G[0, 0] * G[1, 2]
    c22 = G[0, 0] * G[1, 1] - G[0, 1] * G[0, 1]
    det = G[0, 0] * c00 + G[0, 1] * c01 + G[0, 2] * c02
    step = ca.vertcat(c00 * b[0] + c01 * b[1] + c02 * b[2], c01 * b[0] + c11 * b[1] + c12 * b[2],
                      c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    trace = G[0, 0] + G[1, 1] + G[2, 2]
    return step, (det > 0) * (trace * trace * trace <= 4.0 * (_FK_COND_SAFETY * COND_MAX) ** 2 * det)


def _gauss_newton_step(J: ca.SX, r: ca.SX) -> ca.SX:
    """The Gauss-Newton step of :func:`_gauss_newton` alone."""
    return _gauss_newton(J, r)[0]


@functools.lru_cache(maxsize=32)
def fk_screen_function(params: Parameters, mode: str) -> ca.Function:
    """The screen of a forward kinematics result (inputs :data:`FK_SCREEN_INPUTS`) -> ``ok``, 1.0 or 0.0.

    ``rpm_fk_<m>`` takes full Gauss-Newton steps; the general path halves a step until it stays in
    reach and lowers ``|r|``. They reach the same pose when the iteration from q0 contracts at once,
    which the screen checks on the first two steps (q0 -> q1 = q0 - step0, then step1 at q1, on the SX
    graph of :func:`~rpm_casadi.model.forward_kinematics.fk_residual_function`): ``ok`` is 1.0 when

    - q0 and q1 are within reach (the reach test of the general path), ``|r(q1)| < |r(q0)|`` (the
      general path takes the full first step) or q0 is converged already;
    - ``|step1| <= |step0| / 2`` and ``|step1| <= 0.1`` (rad or m), and the result q lies within
      ``2 |step1|`` of q1 (where a contracting iteration from q1 stays; so no angle has turned
      by 2 pi: ``rpm_fk_<m>`` wraps them, the general path does not);
    - the residual (that of ``rpm_fk_<m>``, inf for another assembly) is at most ``tol``;
    - q is converged: the Gauss-Newton step at q at most the general path's step tolerance (so the
      fixed steps of ``rpm_fk_<m>`` converged, also where ``d`` is no exact pose and the
      convergence is linear: the general path, taking the same steps, converges in as many);
    - q passes the ``jacobian`` screen (reach, angle range, range limits, finite, see the module
      doc), is of the paper's assembly (z > 0, angles below pi/2), and stays clear of both assembly
      modes (each link's slider-axis part at least twice the ambiguity threshold) and of singularity
      (an upper bound of cond(J) at most ``COND_MAX`` / 10^4).

    Everything else is left to the general path (which then also gives the error).
    """
    m = get_mode(mode)
    d, q0, q, res, tol, rad, q4, dq, J, lim = (ca.SX.sym(n, *shape) for n, shape in FK_SCREEN_INPUTS)
    zero = ca.SX.zeros(3)
    ok_jac = screen_function(params, m.name)(q, zero, zero, rad, q4, ca.vec(J), zero, lim)[1]
    residual = fk_residual_function(params, m.name)
    r0, J0, rad0, reach0 = residual(q0, d)
    step0 = _gauss_newton_step(J0, r0)
    q1 = q0 - step0
    r1, J1, rad1, reach1 = residual(q1, d)
    size0, size1 = ca.mmax(ca.fabs(step0)), ca.mmax(ca.fabs(_gauss_newton_step(J1, r1)))
    step, well_conditioned = _gauss_newton(J, wrapped_residual(dq, d))
    angles = [i for i, c in enumerate(m.coordinates) if c in _ANGLES]
    terms = [fk_reach_ok(r0, rad0, reach0[2]), fk_reach_ok(r1, rad1, reach1[2]),
             ca.logic_or(ca.norm_2(r1) < ca.norm_2(r0), size0 <= STEP_TOL),
             size1 <= 0.5 * size0 + STEP_TOL, size1 <= 0.1, ca.mmax(ca.fabs(q - q1)) <= 2 * size1 + STEP_TOL,
             res <= tol, ca.mmax(ca.fabs(step)) <= STEP_TOL, well_conditioned,
             ok_jac, q[m.coordinates.index("z")] > 0, *(ca.fabs(q[i]) < math.pi / 2 for i in angles),
             *(rad[i] > (2 * BRANCH_TOL) ** 2 for i in range(3))]
    ins = [d, q0, q, res, tol, rad, q4, dq, J, lim]
    return ca.Function(f"rpm_screen_fk_{m.slug}", ins, [ca.cse(_all(terms))], [n for n, _ in FK_SCREEN_INPUTS],
                       ["ok"])
