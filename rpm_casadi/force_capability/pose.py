"""Force capability at rest, per pose: static feasibility and margin, and the accelerations available.

With ``tau = J^T F`` and ``fmin <= F <= fmax`` the feasible generalised forces form the
zonotope ``Z(q) = {tau : A tau <= b}`` (12 facets, unit normals a_k). At rest
(``qd = 0``) the pose needs ``tau = M qdd + G``:

- ``feasible``: the static load is held, ``G in Z``;
- ``margin``: the signed Euclidean distance from G to the boundary of Z (>= 0 inside:
  ``min_k (b_k - a_k . G)``; < 0 outside: minus the exact distance from G to Z);
- ``accel_iso``: the largest r such that every ``qdd`` with ``||qdd|| <= r`` is feasible.
  Feasible means ``a_k . M qdd <= s_k = b_k - a_k . G`` for all k, and the largest value
  of ``a_k . M qdd = (M a_k) . qdd`` over the ball is ``r ||M a_k||`` (M is symmetric),
  so ``r = min_k s_k / ||M a_k||``, reached along ``qdd = r M a_k / ||M a_k||`` for the
  minimising k (the worst direction). Defined where G is in Z (NaN elsewhere: then even
  ``qdd = 0`` is not feasible);
- ``accel_pos``, ``accel_neg``: along each coordinate j alone, ``qdd = t e_j``, the
  feasible t form the interval ``t (a_k . M e_j) <= s_k`` for all k, so
  ``t_max = min_{k: a_k.M e_j > 0} s_k / (a_k . M e_j)`` and ``-t_min`` likewise; both
  >= 0 where G is in Z (NaN elsewhere).

Units. tau's components are N m for angles and N for lengths, qdd's rad/s^2 and
m/s^2. ``margin`` and ``accel_iso`` use the Euclidean norm of the scaled vectors
``D tau`` and ``D^-1 qdd`` with ``D = diag(1/length for angles, 1 for lengths)``: with
``length = 1 m`` (the default) the plain Euclidean norm of the components as they are
(1 N m counts as 1 N, 1 rad/s^2 as 1 m/s^2); with another characteristic length L an
angular acceleration counts as the tangential acceleration ``L * qdd`` of a point at
distance L, and a moment as the force ``tau / L`` at that lever arm, so both figures
are in N and m/s^2. The whole computation then runs on ``J D``, ``D M D`` and ``D G``.
The per-coordinate figures do not depend on the scaling.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from ..distribution.force_split import ForceSplit, SplitLike, as_split
from ..distribution.zonotope import facet_margin, finite_bounds, zonotope_facets
from ..errors import InputError
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import as_batch, as_real_array
from .distance import signed_distance
from .terms import check_payload, rest_terms

__all__ = ["LENGTH_RANGE", "Capability", "capability", "capability_from_terms", "check_length", "scale_vector",
           "split_bounds"]


#: Accepted characteristic lengths of the norm [m]: a micrometre to a thousand kilometres. Beyond
#: them the scaled moments and angular terms differ from the forces by more than 12 orders of
#: magnitude and the margin's arithmetic loses its digits (at 1e-300 it overflows).
LENGTH_RANGE = (1e-6, 1e6)


def check_length(length: float) -> float:
    """The characteristic length [m] of the norm: a number within :data:`LENGTH_RANGE`."""
    try:
        v = float(length)
    except (TypeError, ValueError):
        raise InputError(f"length must be a positive length in metres, got {length!r}") from None
    if isinstance(length, bool) or not (np.isfinite(v) and v > 0):
        raise InputError(f"length must be a positive finite length in metres, got {length!r}")
    lo, hi = LENGTH_RANGE
    if not lo <= v <= hi:
        raise InputError(f"length must be from {lo:g} m to {hi:g} m (a characteristic length of the mechanism), "
                         f"got {v:g} m")
    return v


def split_bounds(split: SplitLike) -> tuple[NDArray, NDArray]:
    """The finite bounds (fmin, fmax), each (4,) [N, N, N, N m], of ``split=`` for the capability.

    Raises
    ------
    InputError
        The split has an infinite bound (none given, or beyond ``ForceSplit.INFINITE``): the
        feasible generalised forces then have no boundary to measure a margin to.
    """
    s = as_split(split)
    if not s.finite:
        raise InputError("the capability needs finite force bounds on every actuator: give "
                         "split=ForceSplit(fmin=..., fmax=...) (bounds beyond "
                         f"{ForceSplit.INFINITE:g} count as infinite); got fmin = {list(s.fmin)}, "
                         f"fmax = {list(s.fmax)}")
    return s.lower, s.upper


def scale_vector(mode: Mode, length: float = 1.0) -> NDArray:
    """The diagonal of D (n,): ``1/length`` for angle coordinates, 1 for lengths."""
    return np.array([1.0 / length if u == "rad" else 1.0 for u in mode.units])


@dataclass(frozen=True, kw_only=True)
class Capability:
    """Force capability at rest at N poses (scalars and per-pose shapes without N for a single pose).

    Attributes
    ----------
    mode : Mode
    q : array, shape (N, n) [rad, m]
    feasible : array, shape (N,) bool           the static load G lies in Z
    margin : array, shape (N,)                  signed distance of G to the boundary of Z (> 0 inside)
                                                [N m for angles, N for lengths, see the module docstring]
    accel_iso : array, shape (N,)               largest acceleration magnitude available in every
                                                direction at rest [rad/s^2 and m/s^2 mixed; NaN if infeasible]
    accel_pos, accel_neg : array, shape (N, n)  largest acceleration along +e_j and -e_j alone, as
                                                magnitudes [rad/s^2 or m/s^2; NaN if infeasible]
    worst_direction : array, shape (N, n)       unit (in the scaled norm) qdd direction that attains accel_iso
    J : array, shape (N, 4, n); M : (N, n, n); G : (N, n)   the model at rest, payload included
    A, b : arrays, shapes (N, 12, n), (N, 12)   the facets of the scaled zonotope ``D Z``
    scale : array, shape (n,)                   the diagonal of D
    fmin, fmax : array, shape (4,) [N, N, N, N m]
    payload : float [kg]; length : float [m]
    """

    mode: Mode
    q: NDArray
    feasible: NDArray
    margin: NDArray
    accel_iso: NDArray
    accel_pos: NDArray
    accel_neg: NDArray
    worst_direction: NDArray
    J: NDArray
    M: NDArray
    G: NDArray
    A: NDArray
    b: NDArray
    scale: NDArray
    fmin: NDArray
    fmax: NDArray
    payload: float
    length: float

    def along(self, direction: ArrayLike) -> tuple[NDArray, NDArray]:
        """The feasible interval of t for ``qdd = t u`` at rest, u = ``direction`` (n,) or (N, n).

        Returns ``(t_min, t_max)`` [1/s^2 per unit of u], each shape (N,) (scalars for a single
        pose): the 1-D LP ``t (a_k . M u) <= b_k - a_k . G`` over the 12 facets, in closed
        form. Empty (t_min > t_max) or not containing 0 where G is not in Z.
        """
        single = np.ndim(self.feasible) == 0
        M, A, b, G = ((x[None] if single else x) for x in (self.M, self.A, self.b, self.G))
        u = as_real_array(direction, "direction")
        u = np.broadcast_to(u.reshape(-1, self.mode.dof) if u.ndim > 1 else u[None], (len(M), self.mode.dof))
        if not np.all(np.isfinite(u)):
            raise InputError("direction must be finite")
        lo, hi = _interval(A, b, G * self.scale, self.scale[None, :, None] * M, u[:, :, None])
        return (lo[0, 0], hi[0, 0]) if single else (lo[:, 0], hi[:, 0])


def _interval(A: NDArray, b: NDArray, Gs: NDArray, DM: NDArray, U: NDArray) -> tuple[NDArray, NDArray]:
    """t_min, t_max of ``t A (D M u) <= b - A D G`` for each column u of U (N, n, m) -> (N, m) each.

    A, b are the facets of the scaled zonotope.
    """
    slack = b - (A @ Gs[:, :, None])[..., 0]                          # (N, 12)
    coef = A @ (DM @ U)                                               # (N, 12, m)
    scale = np.abs(coef).max(axis=1, keepdims=True)
    tiny = np.abs(coef) <= 1e-14 * np.maximum(scale, 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = slack[:, :, None] / coef
    t_hi = np.where((coef > 0) & ~tiny, ratio, np.inf).min(axis=1)
    t_lo = np.where((coef < 0) & ~tiny, ratio, -np.inf).max(axis=1)
    return t_lo, t_hi


def capability_from_terms(mode: Mode, q: NDArray, J: NDArray, M: NDArray, G: NDArray, fmin: ArrayLike,
                          fmax: ArrayLike, *, payload: float = 0.0, length: float = 1.0) -> Capability:
    """The capability from the model at rest (batched arrays, see :class:`Capability`), numpy only."""
    lo, hi = finite_bounds(fmin, fmax)
    d = scale_vector(mode, check_length(length))
    Js, Gs = J * d[None, None, :], G * d[None, :]
    Ms = d[None, :, None] * M * d[None, None, :]
    margin, A, b = signed_distance(Js, Gs, lo, hi)
    if np.any(d != 1.0):
        # Whether G is in Z does not depend on the norm: decide it in the units as they are, and keep
        # the sign of the scaled margin consistent with it (they can differ by rounding at the boundary).
        A1, b1 = zonotope_facets(J, lo, hi)
        inside = facet_margin(A1, b1, G) >= 0
        margin = np.where(inside, np.maximum(margin, 0.0), np.minimum(margin, -0.0))
    else:
        inside = margin >= 0
    slack = b - (A @ Gs[:, :, None])[..., 0]                          # (N, 12)
    MA = A @ Ms                                                       # rows M_s a_k (M_s symmetric), (N, 12, n)
    nMA = np.sqrt((MA * MA).sum(axis=2))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(nMA > 0, slack / nMA, np.inf)
    k = np.argmin(r, axis=1)
    rows = np.arange(len(q))
    feasible = inside
    accel_iso = np.where(feasible, r[rows, k], np.nan)
    # Unit direction in the scaled coordinates y = D^-1 qdd, then back to qdd = D y.
    worst = MA[rows, k] / nMA[rows, k][:, None] * d[None, :]
    n = mode.dof
    t_lo, t_hi = _interval(A, b, Gs, d[None, :, None] * M, np.broadcast_to(np.eye(n), (len(q), n, n)))
    pos, neg = t_hi, -t_lo
    pos[~feasible], neg[~feasible] = np.nan, np.nan
    return Capability(mode=mode, q=q, feasible=feasible, margin=margin, accel_iso=accel_iso, accel_pos=pos,
                      accel_neg=neg, worst_direction=worst, J=J, M=M, G=G, A=A, b=b, scale=d, fmin=lo, fmax=hi,
                      payload=payload, length=length)


def capability(mech: MechanismLike, q: ArrayLike, *, split: SplitLike, payload: float = 0.0, length: float = 1.0,
               params: Parameters | None = None) -> Capability:
    """Force capability at rest at one pose or a batch.

    Parameters
    ----------
    mech : Mechanism, or a mode name / Mode
        A 3-DOF operation mode (1R2T or 2R1T) and its parameters (a name: built with ``params``).
    q : array, shape (n,) or (N, n) [rad, m]
        Poses (within reach).
    split : ForceSplit
        Its bounds ``fmin``, ``fmax`` [N, N, N, N m] (finite on every actuator) define the
        feasible generalised forces; its method and weights play no part.
    payload : float [kg]
        A point mass at the platform centre o', added to G and M.
    length : float [m]
        Characteristic length of the norm of ``margin`` and ``accel_iso`` (default 1: the
        plain Euclidean norm of the mixed components; see the module docstring), within
        :data:`LENGTH_RANGE`. ``feasible`` does not depend on it.
    params : Parameters, optional
        With a mode name; default the paper's.

    Returns
    -------
    Capability
        For a single pose (q of shape (n,)) the leading N is dropped from every field.

    Raises
    ------
    InputError
        Infinite bounds, bad payload or length, or a 4-DOF mechanism.
    WorkspaceError
        A pose out of reach.

    Examples
    --------
    >>> c = capability("1R2T", [0.0, 0.0, 0.23], split=ForceSplit(fmin=-3.0, fmax=3.0))
    >>> bool(c.feasible), c.accel_pos.shape
    (True, (3,))
    """
    mech = as_mechanism(mech, params=params)
    mode = get_mode(mech.mode)
    if mode.dof != 3:
        raise InputError(f"the capability is defined for the 3-DOF operation modes (1R2T, 2R1T), not {mode.name}")
    fmin, fmax = split_bounds(split)
    payload = check_payload(payload)
    check_length(length)
    arr, single = as_batch(q, mode.dof, "q")
    mech.check_reach(arr)
    t = rest_terms(mech.params, mode.name, arr, payload)
    if not t.reachable.all():
        i = int(np.argmin(t.reachable))
        raise InputError(f"the model is not finite at pose {arr[i].tolist()}")
    cap = capability_from_terms(mode, arr, t.J, t.M, t.G, fmin, fmax, payload=payload, length=length)
    if not single:
        return cap
    keep = {"mode", "scale", "fmin", "fmax", "payload", "length"}
    return dataclasses.replace(cap, **{f.name: getattr(cap, f.name)[0] for f in dataclasses.fields(cap)
                                       if f.name not in keep})
