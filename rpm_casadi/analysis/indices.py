"""Dynamic manipulability indices per pose (Sect. 5, Eqs. 39-43 as read in docs/model.md), batched.

One CasADi Function per (parameters, mode, parts) evaluates, for a whole batch of
poses in one (threaded) mapped call, the reach of every limb, ``J^T J`` and the Gram
matrices of each part (see :mod:`rpm_casadi.analysis.ellipsoids`); the rank-aware
step (one batched ``eigh`` per part) runs in numpy over the batch.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..backend import MIN_PROJECTION
from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from ..description.workspace import within_limits
from ..distribution.closed_form import DEFAULT_COND_MAX, condition_numbers
from ..errors import InputError
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import FixedInputFunction, as_batch, evaluate
from ..model.dynamics import Symbolic, model_functions, symbolic_model
from .ellipsoids import RANK_RTOL, EllipsoidPart, part_from_grams

__all__ = ["PARTS", "DmeIndices", "concat_indices", "dme_function", "dme_function_of", "dme_indices", "part_rows"]

#: The parts of the platform map ``J_P`` = K (rows of the twist map): rotation, translation, whole.
PARTS = {"R": slice(0, 3), "T": slice(3, 6), "P": slice(0, 6)}


@dataclass(frozen=True, kw_only=True)
class DmeIndices:
    """Dynamic manipulability at N poses of one mode.

    Attributes
    ----------
    mode : Mode
    q : array, shape (N, n)             the poses, in the mode's coordinates [rad, m]
    reachable : array, shape (N,) bool  every square root of Eq. (6) real, d4 defined and every
        range limit of the parameters kept (:mod:`rpm_casadi.description.workspace`)
    near_singular : array, shape (N,) bool
        reachable, but ``J^T J`` has a 2-norm condition number above ``cond_max``
        (or an index is not finite); such poses are masked like unreachable ones
    condition : array, shape (N,)       condition number of ``J^T J`` (NaN where unreachable)
    rotational, translational : EllipsoidPart
        The parts ``J_P,R`` (rows 0-2 of K) and ``J_P,T`` (rows 3-5)
    platform : EllipsoidPart or None
        The whole ``J_P`` (Eq. 40), if asked for

    Masked poses (``valid`` False) hold NaN in every float field of the parts.
    """

    mode: Mode
    q: np.ndarray
    reachable: np.ndarray
    near_singular: np.ndarray
    condition: np.ndarray
    rotational: EllipsoidPart
    translational: EllipsoidPart
    platform: EllipsoidPart | None = None

    @property
    def valid(self) -> np.ndarray:
        """(N,) bool: reachable and not near-singular."""
        return self.reachable & ~self.near_singular

    @property
    def omega_R(self) -> np.ndarray:
        """Rotational index of Eq. (42), shape (N,) (1 where rank_R = 1)."""
        return self.rotational.omega

    @property
    def omega_T(self) -> np.ndarray:
        """Translational index of Eq. (43), shape (N,)."""
        return self.translational.omega

    @property
    def rank_R(self) -> np.ndarray:
        """Rank of the rotational part, shape (N,) int (0 where masked)."""
        return self.rotational.rank

    @property
    def rank_T(self) -> np.ndarray:
        """Rank of the translational part, shape (N,) int (0 where masked)."""
        return self.translational.rank


def part_rows(K: ca.SX, name: str) -> ca.SX:
    """The rows of K of a part (see :data:`PARTS`) that are not structurally zero (at least one)."""
    rows = range(K.size1())[PARTS[name]]
    kept = [i for i in rows if K[i, :].nnz() > 0] or [rows[0]]
    return K[kept, :]


@functools.lru_cache(maxsize=32)
def dme_function(params: Parameters, mode: str, parts: tuple[str, ...] = ("R", "T")) -> ca.Function:
    """CasADi Function ``q (n,) -> radicands (3,), reach (3,), JTJ (n, n), then G, H, Q (k, k) per part``.

    ``G = P W P^T``, ``H = P W M W M W P^T``, ``Q = P M^-1 J^T J M^-1 P^T`` with
    ``W = (J^T J)^-1`` and ``P`` the rows of K named by ``parts`` (see :data:`PARTS`),
    less the rows that are structurally zero (:func:`part_rows`; they change nothing).
    Built once per (parameters, mode, parts) and cached; all outputs dense.
    """
    return dme_function_of(symbolic_model(params, get_mode(mode).name), parts)


def dme_function_of(s: Symbolic, parts: tuple[str, ...] = ("R", "T")) -> ca.Function:
    """The Function of :func:`dme_function` from a model; a parametric one (``s.p`` not empty) takes
    ``p`` as its last input."""
    n = s.mode.dof
    eye = ca.SX.eye(n)
    JTJ = ca.mtimes(s.J.T, s.J)
    W = ca.solve(JTJ, eye)
    Minv = ca.solve(s.M, eye)
    mid_H = ca.mtimes([W, s.M, W, s.M, W])
    mid_Q = ca.mtimes([Minv, JTJ, Minv])
    outs, names = [s.radicands, s.reach, JTJ], ["radicands", "reach", "JTJ"]
    for name in parts:
        P = part_rows(s.K, name)
        outs += [ca.mtimes([P, X, P.T]) for X in (W, mid_H, mid_Q)]
        names += [f"G_{name}", f"H_{name}", f"Q_{name}"]
    extra = [s.p] if s.p.numel() else []
    return ca.Function(f"dme_{s.mode.slug}", [s.q, *extra], ca.cse([ca.densify(o) for o in outs]),
                       ["q"] + ["p"] * len(extra), names)


def dme_indices(mech: MechanismLike, q: ArrayLike, *, params: Parameters | None = None, platform: bool = False,
                rtol: float = RANK_RTOL, cond_max: float = DEFAULT_COND_MAX,
                function: ca.Function | FixedInputFunction | None = None) -> DmeIndices:
    """Dynamic manipulability indices and ellipsoids at a batch of poses.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        A Mechanism (its mode and parameters), or a mode name: ``"1R2T"`` (q = theta, x, z),
        ``"2R1T"`` (q = theta, phi, z) or ``"4DOF"``, built with ``params``.
    q : array, shape (n,) or (N, n) [rad, m]
        Poses; they need not be reachable (unreachable ones are masked, not an error).
    params : Parameters, optional
        With a mode name; default :data:`~rpm_casadi.description.DEFAULT_PARAMETERS`.
    platform : bool
        Also the whole ``J_P`` (Eq. 40), where the literal and the forward-map ratios agree.
    rtol : float
        Rank tolerance (see :data:`~rpm_casadi.analysis.ellipsoids.RANK_RTOL`).
    cond_max : float
        Poses where ``J^T J`` has a larger 2-norm condition number are masked as near-singular.
    function : casadi.Function or FixedInputFunction, optional
        The Function of :func:`dme_function` to evaluate (default: built for the parameters),
        e.g. a parametric one bound to the parameter vector of the parameters.

    Returns
    -------
    DmeIndices
        Always batched (leading N, also for a single pose).

    Examples
    --------
    >>> r = dme_indices("2R1T", [0.1, 0.05, 0.23])
    >>> r.rank_R.tolist(), r.omega_R.shape
    ([2], (1,))
    """
    mechanism = as_mechanism(mech, params=params)
    m, params = mechanism.mode, mechanism.params
    if not (cond_max > 1):
        raise InputError(f"cond_max must be > 1, got {cond_max}")
    arr, _ = as_batch(q, m.dof, "q")
    names = ("R", "T", "P") if platform else ("R", "T")
    fn = dme_function(params, m.name, names) if function is None else function
    out = [o.reshape(len(arr), *fn.size_out(i)) for i, o in enumerate(evaluate(fn, len(arr), arr))]
    rad, reach, JTJ = out[0][:, :, 0], out[1][:, :, 0], out[2]
    reachable = np.all(rad >= 0, axis=1) & (reach[:, 2] >= MIN_PROJECTION)
    # Outside the mechanism's range limits is masked like out of reach (the check of every entry point).
    limits = evaluate(model_functions(params, m.name)["limits"], len(arr), arr)[0]
    reachable &= within_limits(params, limits)

    condition = np.full(len(arr), np.nan)
    if reachable.any():
        condition = np.where(reachable, condition_numbers(np.where(reachable[:, None, None], JTJ, np.eye(m.dof))),
                             np.nan)
    near_singular = reachable & ~(condition <= cond_max)

    keep = reachable & ~near_singular
    widths = [PARTS[name].stop - PARTS[name].start for name in names]
    parts = [part_from_grams(out[3 + 3 * i], out[4 + 3 * i], out[5 + 3 * i], rtol=rtol, width=widths[i]).masked(keep)
             for i in range(len(names))]
    # A non-finite index at a well-conditioned pose is masked as near-singular too.
    bad = keep & ~np.all([np.isfinite(p.omega) & np.isfinite(p.fwd_omega) for p in parts], axis=0)
    if bad.any():
        near_singular = near_singular | bad
        parts = [p.masked(~bad) for p in parts]
    return DmeIndices(mode=m, q=arr, reachable=reachable, near_singular=near_singular, condition=condition,
                      rotational=parts[0], translational=parts[1], platform=parts[2] if platform else None)


def concat_indices(parts: list[DmeIndices]) -> DmeIndices:
    """The indices of consecutive batches of poses of one mode as one batch (in order)."""
    def cat(items: list[Any]) -> Any:
        first = items[0]
        if first is None:
            return None
        if isinstance(first, EllipsoidPart):
            return EllipsoidPart(**{f.name: np.concatenate([getattr(x, f.name) for x in items])
                                    for f in dataclasses.fields(EllipsoidPart)})
        if isinstance(first, np.ndarray):
            return np.concatenate(items)
        return first
    return DmeIndices(**{f.name: cat([getattr(p, f.name) for p in parts]) for f in dataclasses.fields(DmeIndices)})
