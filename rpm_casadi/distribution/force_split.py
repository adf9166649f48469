"""The force-split specification: one frozen, validated value that every entry point takes as ``split=``.

A :class:`ForceSplit` says *how* the four actuator forces are chosen among the infinitely many that
satisfy ``J^T F = tau``: the method, the weights W, the force bounds and the conditioning limit.
It is checked once, at construction, so every later call can trust it. Wherever the package splits
forces (:meth:`rpm_casadi.Mechanism.forces`, :func:`rpm_casadi.distribute`, the controller, the
planners, the maps, the sweeps) the keyword is ``split=``, and a bare method name is short for
``ForceSplit(name)``::

    split = ForceSplit("exact", fmin=-40.0, fmax=40.0)
    mech.forces(q, qd, qdd, split=split)
    mech.forces(q, qd, qdd, split="pinv")
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..description.limits import check_bounds, check_weights
from ..drives.model import Drives, drive_weights, force_box
from ..errors import InputError
from .closed_form import DEFAULT_COND_MAX
from .methods import SX_METHODS
from .qp import available_qp_solvers, check_solver

__all__ = ["BOUND_BLIND_METHODS", "UNWEIGHTED_METHODS", "ForceSplit", "SplitLike", "as_split", "check_reserve",
           "known_method"]

#: Methods that need finite bounds on every actuator.
_NEEDS_FINITE = ("max-margin",)
#: Methods whose result does not depend on the weights (a ForceSplit refuses weights for them).
UNWEIGHTED_METHODS = ("zero-reaction", "max-margin")
#: Methods whose forces do not depend on the bounds (pinv's closed form, zero-reaction's unique split).
BOUND_BLIND_METHODS = ("pinv", "zero-reaction")
_UNWEIGHTED = UNWEIGHTED_METHODS


def known_method(method: object) -> str:
    """Check a method name: a closed-form method or ``qp:<solver>`` with the solver installed.

    Returns the name; raises :class:`InputError` naming the known methods otherwise.
    """
    if not isinstance(method, str):
        raise InputError(f"method must be a string such as 'pinv', got {type(method).__name__}")
    if method in SX_METHODS:
        return method
    if method.startswith("qp:"):
        check_solver(method[3:])
        return method
    known = ", ".join(list(SX_METHODS) + [f"qp:{s}" for s in available_qp_solvers()])
    raise InputError(f"unknown method {method!r}; known: {known}")


def _as_tuple(values: NDArray) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


@dataclass(frozen=True)
class ForceSplit:
    """How the actuator forces are chosen: method, weights, bounds and conditioning limit.

    Parameters
    ----------
    method : str
        ``pinv`` (Eq. 35, the weighted minimum norm, default), ``exact`` (min F^T W F within the
        bounds), ``max-margin`` (largest smallest distance to the bounds relative to each range;
        needs finite bounds), ``min-max`` (min max_i w_i |f_i| within the bounds), ``zero-reaction``
        (F = J4^-T tau4, no load on the reconfigurable joint) or ``qp:<solver>`` (the ``exact``
        problem through qpsolvers; the solver must be installed).
    weights : array, shape (4,), optional
        Diagonal of W, positive and finite; default all ones. Every method is invariant to a
        common scale of the weights, so they are stored as given and used normalised
        (:attr:`w`, largest weight 1). Refused with ``zero-reaction`` and ``max-margin``, which
        ignore them.
    fmin, fmax : float or array of 4, optional
        Force bounds [N, N, N, N m]: one number for all four actuators or four numbers; default
        unbounded (``-inf``/``+inf``). Bounds whose magnitude exceeds :attr:`INFINITE` are taken as
        infinite: no mechanism reaches such a force, and the zonotope and margin arithmetic of
        larger finite numbers overflows.
    cond_max : float
        Largest accepted condition number of ``J^T W^-1 J`` (finite, at least 1).
    drives : Drives, optional
        The actuators' drives (:class:`~rpm_casadi.drives.Drives`). With them ``weights="drives"``
        derives W from ``1 / (r_i eta_i tm_rated_i)^2`` (the split minimises the load torques
        relative to the rated torques), and :meth:`bounds_at` gives the per-sample force box of the
        drive envelope (within fmin..fmax when given too), with which the bounded methods bound the
        motor torques.

    Raises
    ------
    InputError
        Unknown method or missing QP solver, bad weights or bounds, weights given to a method
        that ignores them, a bound-based method without finite bounds, a bad ``cond_max``.

    Examples
    --------
    >>> ForceSplit("exact", fmin=-40, fmax=40).bounded
    True
    >>> ForceSplit().method
    'pinv'
    """

    method: str
    weights: tuple[float, ...] | None
    fmin: tuple[float, ...]
    fmax: tuple[float, ...]
    cond_max: float
    drives: Drives | None

    #: Bounds of larger magnitude than this [N, N m] count as infinite.
    INFINITE: ClassVar[float] = 1e12

    def __init__(self, method: str = "pinv", *, weights: ArrayLike | None = None, fmin: ArrayLike | None = None,
                 fmax: ArrayLike | None = None, cond_max: float = DEFAULT_COND_MAX,
                 drives: Drives | None = None) -> None:
        set_ = object.__setattr__
        set_(self, "method", method)
        set_(self, "weights", weights)
        set_(self, "fmin", fmin)
        set_(self, "fmax", fmax)
        set_(self, "cond_max", cond_max)
        set_(self, "drives", drives)
        self._validate()

    def _validate(self) -> None:
        set_ = object.__setattr__
        set_(self, "method", known_method(self.method))
        if self.drives is not None and not isinstance(self.drives, Drives):
            raise InputError(f"drives must be a Drives object (rc.Drives, rc.load_drives), got "
                             f"{type(self.drives).__name__}")
        if isinstance(self.weights, str):
            if self.weights != "drives":
                raise InputError(f"weights must be 4 numbers or 'drives', got {self.weights!r}")
            if self.drives is None:
                raise InputError("weights='drives' needs drives= (the drives the weights derive from)")
            set_(self, "weights", _as_tuple(drive_weights(self.drives)))
        if self.weights is not None:
            if self.method in _UNWEIGHTED:
                raise InputError(f"method {self.method!r} does not use weights; leave them out")
            set_(self, "weights", _as_tuple(check_weights(self.weights)))
        lo, hi = check_bounds(self.fmin, self.fmax)
        lo = np.where(lo < -self.INFINITE, -np.inf, lo)
        hi = np.where(hi > self.INFINITE, np.inf, hi)
        set_(self, "fmin", _as_tuple(lo))
        set_(self, "fmax", _as_tuple(hi))
        if self.method in _NEEDS_FINITE and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InputError(f"method {self.method!r} needs finite fmin and fmax on every actuator, "
                             f"got fmin = {list(self.fmin)}, fmax = {list(self.fmax)}")
        c = self.cond_max
        if isinstance(c, bool) or not isinstance(c, (int, float, np.floating, np.integer)):
            raise InputError(f"cond_max must be a number, got {type(c).__name__}")
        if not math.isfinite(float(c)) or float(c) < 1.0:
            raise InputError(f"cond_max must be a finite number of at least 1 (a condition number), got {c!r}")
        set_(self, "cond_max", float(c))

    # -- derived views -------------------------------------------------------------------------------

    @functools.cached_property
    def w(self) -> NDArray[np.float64]:
        """The weights normalised to a largest weight of 1, shape (4,) (read-only); all ones without weights.

        Every method is invariant to a common scale of W, and every path (graphs, compiled core, QP,
        controller) uses these, so that weights of any common magnitude (1e-300 or 1e300) give the
        forces of the same weights near 1.
        """
        w = np.ones(4) if self.weights is None else np.asarray(self.weights) / max(self.weights)
        w.setflags(write=False)
        return w

    @property
    def lower(self) -> NDArray[np.float64]:
        """fmin as an array, shape (4,) [N, N, N, N m]."""
        return np.asarray(self.fmin)

    @property
    def upper(self) -> NDArray[np.float64]:
        """fmax as an array, shape (4,) [N, N, N, N m]."""
        return np.asarray(self.fmax)

    @property
    def bounded(self) -> bool:
        """Whether any bound is finite."""
        return bool(np.any(np.isfinite(self.lower)) or np.any(np.isfinite(self.upper)))

    @property
    def finite(self) -> bool:
        """Whether every bound is finite (a zonotope of finite size)."""
        return bool(np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper)))

    def at_rest(self) -> ForceSplit:
        """The split without drives, its box cut to what the drives hold at rest (``|F_i| <= r_i eta_i tm_peak_i``).

        At rest (``w = a = 0``, no Coulomb term) the drives' force box is exactly this, so static checks, warm
        starts and scales use it; a motion is bounded by the full drive model. Without drives: the split itself.
        """
        dr = self.drives
        if dr is None:
            return self
        box = dr.load_scale * dr.peak
        return self.replace(fmin=np.maximum(self.lower, -box), fmax=np.minimum(self.upper, box), drives=None)

    @property
    def respects_bounds(self) -> bool:
        """Whether the method's forces keep to the bounds when some split can (not :data:`BOUND_BLIND_METHODS`)."""
        return self.method not in BOUND_BLIND_METHODS

    @property
    def is_qp(self) -> bool:
        """Whether the split runs through a general QP solver (``qp:<solver>``)."""
        return self.method.startswith("qp:")

    def bounds_at(self, d_dot: ArrayLike, d_ddot: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The force bounds at N samples, lo and hi of shape (N, 4) [N, N, N, N m].

        With :attr:`drives`: the force box of the drive envelope at each sample's actuator rates
        ``d_dot`` and accelerations ``d_ddot`` (N, 4) (:func:`~rpm_casadi.drives.force_box`),
        intersected with fmin..fmax; without: fmin..fmax repeated. An empty intersection (the
        drives need more force than fmin..fmax allow, or less) comes back with ``lo > hi``.
        """
        n = len(np.atleast_2d(np.asarray(d_dot, dtype=float)))
        lo, hi = np.tile(self.lower, (n, 1)), np.tile(self.upper, (n, 1))
        if self.drives is None:
            return lo, hi
        dlo, dhi = force_box(self.drives, d_dot, d_ddot)
        return np.maximum(lo, dlo), np.minimum(hi, dhi)

    def reserved(self, reserve: float) -> ForceSplit:
        """The split a planner uses to keep ``reserve`` of every bound free for feedback.

        ``reserve`` in [0, 1): a box ``[lo, hi]`` shrinks about its centre to
        ``centre +- (1 - reserve) (hi - lo) / 2``; a bound whose other side is infinite moves inwards
        by ``reserve |bound|``; with drives, every peak torque becomes ``(1 - reserve) tm_peak``
        (the speed limits stay; a rated torque above the new peak comes down to it).
        ``reserved(0)`` is the split itself.
        """
        r = check_reserve(reserve)
        if r == 0.0:
            return self
        lo, hi = self.lower.copy(), self.upper.copy()
        both = np.isfinite(lo) & np.isfinite(hi)
        with np.errstate(invalid="ignore"):
            centre, half = (lo + hi) / 2, (hi - lo) / 2
            new_lo = np.where(both, centre - (1 - r) * half, np.where(np.isfinite(lo), lo + r * np.abs(lo), lo))
            new_hi = np.where(both, centre + (1 - r) * half, np.where(np.isfinite(hi), hi - r * np.abs(hi), hi))
        drives = self.drives
        if drives is not None:
            drives = Drives([dataclasses.replace(d, peak_torque=(1 - r) * d.peak_torque,
                                                 rated_torque=min(d.rated_torque, (1 - r) * d.peak_torque))
                             for d in drives.drives])
        return self.replace(fmin=new_lo, fmax=new_hi, drives=drives)

    def replace(self, **changes: Any) -> ForceSplit:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def __str__(self) -> str:
        parts = [self.method]
        if self.weights is not None:
            parts.append("weights " + ",".join(f"{v:g}" for v in self.weights))
        if self.bounded:
            parts.append("fmin " + ",".join(f"{v:g}" for v in self.fmin))
            parts.append("fmax " + ",".join(f"{v:g}" for v in self.fmax))
        if self.drives is not None:
            parts.append("drive limits")
        return ", ".join(parts)


def check_reserve(reserve: object) -> float:
    """Check ``reserve=`` (the fraction of every bound a planner keeps free for feedback): a number in [0, 1)."""
    if isinstance(reserve, bool) or not isinstance(reserve, (int, float, np.floating, np.integer)):
        raise InputError(f"reserve must be a number in [0, 1), got {type(reserve).__name__}")
    r = float(reserve)
    if not (0.0 <= r < 1.0):
        raise InputError(f"reserve must be in [0, 1) (the fraction of each bound kept free for feedback), got {r!r}")
    return r


#: What ``split=`` accepts: a ForceSplit, a method name (short for ``ForceSplit(name)``) or None (pinv).
SplitLike = ForceSplit | str | None


def as_split(split: SplitLike = None, *, fmin: ArrayLike | None = None, fmax: ArrayLike | None = None) -> ForceSplit:
    """The ForceSplit that ``split=`` means.

    Parameters
    ----------
    split : ForceSplit, str or None
        A ForceSplit is returned as it is; a method name gives ``ForceSplit(name)``; None gives
        ``ForceSplit()`` (pinv).
    fmin, fmax : float or array of 4, optional
        Bounds to put into a split given by name (for callers whose bounds come from elsewhere).
        Refused together with a ForceSplit that has bounds of its own.
    """
    if isinstance(split, ForceSplit):
        if fmin is None and fmax is None:
            return split
        if split.bounded:
            raise InputError("give the force bounds once: in the ForceSplit or as fmin/fmax, not both")
        return split.replace(fmin=fmin, fmax=fmax)
    if split is None:
        split = "pinv"
    if not isinstance(split, str):
        raise InputError(f"split must be a ForceSplit or a method name, got {type(split).__name__}")
    if fmin is None and fmax is None:
        return _by_name(split)
    return ForceSplit(split, fmin=fmin, fmax=fmax)


@functools.lru_cache(maxsize=64)
def _by_name(method: str) -> ForceSplit:
    """``ForceSplit(method)``, built once per name (validating costs tens of microseconds; a split by name
    is given on every one-sample call)."""
    return ForceSplit(method)
