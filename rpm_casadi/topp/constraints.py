"""Path constraints of the time-optimal problem, as linear rows in ``(u, x) = (sddot, sdot^2)``.

Along a path q(s) every condition the package knows is linear in ``u = sddot`` and ``x = sdot^2``
at each path position: ``a(s) u + b(s) x <= c(s)``. A constraint object has one small interface
(toppra's model):

- :meth:`Constraint.rows` gives the rows at the gridpoints, arrays ``(a, b, c)`` of shape (N, m);
- :meth:`Constraint.excess` checks the motion on a fine sampling between the gridpoints (the
  verification pass) and returns the largest excess, relative to the bound.

The solver (:func:`~rpm_casadi.topp.time_optimal`) takes any number of them besides the force
zonotope, which is always in:

- :class:`ForceConstraint`: some split F of the forces within ``fmin..fmax`` gives tau, i.e.
  tau in the zonotope Z (see :mod:`rpm_casadi.distribution.zonotope`); each of its 12 facets is
  a row. Built by the solver from ``split``.
- :class:`ActuatorSpeed`: ``|d_i'| <= vmax_i``, i.e. ``(J q')_i^2 x <= vmax_i^2``.
- :class:`ActuatorAcceleration`: ``|d_i''| <= amax_i`` with ``d'' = (J q') u + (d^2 d / ds^2) x``.
- :class:`PlatformSpeed`: the mode's coordinate rates ``|q_j'| <= vmax_j``, i.e. ``q_j'^2 x <= vmax_j^2``.
- :class:`PathConstraint`: a user's own rows from a function ``rows(s, q, dq, ddq)``.

Every constraint must admit rest, ``(u, x) = (0, 0)``, at every gridpoint (``c >= 0``): the
reachability analysis starts and ends at rest.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit, check_reserve
from ..distribution.zonotope import PAIRS, facet_normals, finite_bounds
from ..errors import InputError
from ..mechanism import Mechanism
from ..mechanism.drive_bounds import actuator_accelerations
from .dynamics import PathDynamics

__all__ = ["ActuatorAcceleration", "ActuatorSpeed", "Constraint", "ForceConstraint", "ForceRows", "PathConstraint",
           "PathSamples", "PlatformSpeed", "Rows", "actuator_accelerations"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Rows:
    """Rows ``a u + b x <= c`` at N path positions; a, b, c arrays of shape (N, m)."""

    a: Array
    b: Array
    c: Array


@dataclass(frozen=True)
class PathSamples:
    """The motion at M path positions between the gridpoints, for the verification pass.

    Attributes
    ----------
    s : array, shape (M,)                    path positions
    q, dq, ddq : array, shape (M, n)         q(s), q'(s), q''(s) [rad, m]
    x, u : array, shape (M,)                 sdot^2 [1/s^2] and sddot [1/s^2]
    qd, qdd : array, shape (M, n)            the time derivatives [rad/s, m/s; rad/s^2, m/s^2]
    J : array, shape (M, 4, n)               actuator Jacobian dd/dq
    mechanism : Mechanism
    """

    s: Array
    q: Array
    dq: Array
    ddq: Array
    x: Array
    u: Array
    qd: Array
    qdd: Array
    J: Array
    mechanism: Mechanism


class Constraint:
    """One condition along the path, linear in ``(u, x) = (sddot, sdot^2)`` at each path position.

    Subclasses implement :meth:`rows` and :meth:`excess`.
    """

    #: A short name for messages.
    name: str = "constraint"
    #: Whether the constraint is the drives' limits (then a split with ``drives=`` is honoured).
    bounds_drives: bool = False

    def rows(self, dyn: PathDynamics, mechanism: Mechanism) -> Rows:
        """The rows ``a u + b x <= c`` at the gridpoints of ``dyn``: a, b, c of shape (K + 1, m)."""
        raise NotImplementedError

    def excess(self, samples: PathSamples) -> float:
        """Largest violation on the fine sampling, relative to the bound (<= 0 when met everywhere)."""
        raise NotImplementedError

    def reserved(self, reserve: float) -> Constraint:
        """The constraint a planner keeps to with ``reserve`` (fraction in [0, 1)) of its bound free for feedback.

        The default is the constraint itself: bounds that feedback does not draw on (speeds, a
        user's rows). Bounds on what a feedback correction needs (force, acceleration) shrink.
        """
        return self


def _positive(value: ArrayLike, n: int, what: str, unit: str) -> Array:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {value!r}") from None
    if v.size == 1:
        v = np.full(n, v[0])
    if v.shape != (n,) or np.any(np.isnan(v)) or np.any(v <= 0):
        raise InputError(f"{what} must be one positive number or {n} ({unit}), got {value!r}")
    return v


def _relative(value: Array, bound: Array) -> float:
    """Largest ``(|value| - bound) / bound`` over the finite bounds (value (M, m), bound (m,))."""
    fin = np.isfinite(bound)
    if not fin.any() or value.size == 0:
        return 0.0
    return float(np.max((np.abs(value[:, fin]) - bound[fin]) / bound[fin]))


class _RateBound(Constraint):
    """``|r_j| <= vmax_j`` for rates ``r = R(s) sdot`` linear in sdot: rows ``R_j^2 x <= vmax_j^2``."""

    n: int = 4
    unit: str = ""

    def __init__(self, vmax: ArrayLike) -> None:
        self.vmax = _positive(vmax, self.n, f"{type(self).__name__} vmax", self.unit)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(vmax={self.vmax.tolist()})"

    def per_sdot(self, dyn: PathDynamics) -> Array:
        """The rates per unit sdot at each gridpoint, shape (K + 1, m)."""
        raise NotImplementedError

    def rates(self, samples: PathSamples) -> Array:
        """The rates of the sampled motion, shape (M, m)."""
        raise NotImplementedError

    def rows(self, dyn: PathDynamics, mechanism: Mechanism) -> Rows:
        fin = np.isfinite(self.vmax)
        r = self.per_sdot(dyn)[:, fin]
        return Rows(a=np.zeros_like(r), b=r * r, c=np.broadcast_to(self.vmax[fin] ** 2, r.shape).copy())

    def excess(self, samples: PathSamples) -> float:
        return _relative(self.rates(samples), self.vmax)


class ActuatorSpeed(_RateBound):
    """Actuator speed bounds ``|d_i'| <= vmax_i`` [m/s for d1-d3, rad/s for d4].

    Parameters
    ----------
    vmax : float or array, shape (4,)
        Positive; ``inf`` leaves an actuator's speed free.
    """

    name = "actuator speed"
    unit = "m/s for d1-d3, rad/s for d4"

    def per_sdot(self, dyn: PathDynamics) -> Array:
        """``dd_i/ds = (J q')_i`` at each gridpoint, shape (K + 1, 4)."""
        return np.einsum("nij,nj->ni", dyn.J, dyn.dq)

    def rates(self, samples: PathSamples) -> Array:
        return np.einsum("nij,nj->ni", samples.J, samples.qd)


class PlatformSpeed(_RateBound):
    """Bounds on the mode's coordinate rates ``|q_j'| <= vmax_j`` [rad/s for angles, m/s for lengths].

    Parameters
    ----------
    vmax : float or array, shape (3,)
        One per coordinate of the mode, in its order (1R2T: theta, x, z; 2R1T: theta, phi, z);
        positive, ``inf`` leaves a coordinate free. One number applies to all three (mixing
        rad/s and m/s: give three to be clear).
    """

    name = "platform speed"
    n = 3
    unit = "rad/s for angles, m/s for lengths, in the mode's coordinate order"

    def per_sdot(self, dyn: PathDynamics) -> Array:
        return np.asarray(dyn.dq, dtype=float)

    def rates(self, samples: PathSamples) -> Array:
        return samples.qd


class ActuatorAcceleration(Constraint):
    """Actuator acceleration bounds ``|d_i''| <= amax_i`` [m/s^2 for d1-d3, rad/s^2 for d4].

    With ``d' = J q'`` and ``d'' = d^2 d / ds^2`` along the path, ``d_ddot = d' u + d'' x``:
    two rows per actuator, ``+-(d' u + d'' x) <= amax``.

    Parameters
    ----------
    amax : float or array, shape (4,)
        Positive; ``inf`` leaves an actuator free.
    """

    name = "actuator acceleration"

    def __init__(self, amax: ArrayLike) -> None:
        self.amax = _positive(amax, 4, "ActuatorAcceleration amax", "m/s^2 for d1-d3, rad/s^2 for d4")

    def __repr__(self) -> str:
        return f"ActuatorAcceleration(amax={self.amax.tolist()})"

    def reserved(self, reserve: float) -> ActuatorAcceleration:
        """``amax`` scaled by ``1 - reserve``: a feedback correction is an acceleration too."""
        r = check_reserve(reserve)
        return self if r == 0.0 else ActuatorAcceleration((1.0 - r) * self.amax)

    def rows(self, dyn: PathDynamics, mechanism: Mechanism) -> Rows:
        fin = np.isfinite(self.amax)
        d1 = np.einsum("nij,nj->ni", dyn.J, dyn.dq)[:, fin]
        d2 = actuator_accelerations(mechanism, dyn.q, qd=dyn.dq, qdd=dyn.ddq)[:, fin]
        c = np.broadcast_to(self.amax[fin], d1.shape)
        return Rows(a=np.concatenate([d1, -d1], axis=1), b=np.concatenate([d2, -d2], axis=1),
                    c=np.concatenate([c, c], axis=1))

    def excess(self, samples: PathSamples) -> float:
        acc = actuator_accelerations(samples.mechanism, samples.q, qd=samples.qd, qdd=samples.qdd)
        return _relative(acc, self.amax)


RowsFunction = Callable[[Array, Array, Array, Array], tuple[ArrayLike, ArrayLike, ArrayLike]]


class PathConstraint(Constraint):
    """A user's own linear condition ``a u + b x <= c`` (u = sddot [1/s^2], x = sdot^2 [1/s^2]).

    Parameters
    ----------
    rows : callable ``rows(s, q, dq, ddq) -> (a, b, c)``
        Vectorised over path positions: ``s`` shape (N,), ``q``, ``dq``, ``ddq`` (q(s), q'(s),
        q''(s)) shape (N, n) [rad, m]; returns arrays of shape (N, m) (or (N,) for one row).
        Rest must be admissible: ``c >= 0`` wherever the path goes. Called at the gridpoints
        and again on the verification's fine sampling.
    name : str
        For messages.

    The verification measures the excess of a row relative to the sum of its terms' magnitudes,
    ``(a u + b x - c) / (|a u| + |b x| + |c|)``.
    """

    def __init__(self, rows: RowsFunction, *, name: str = "path constraint") -> None:
        if not callable(rows):
            raise InputError(f"PathConstraint needs a function rows(s, q, dq, ddq) -> (a, b, c), got {rows!r}")
        self.function, self.name = rows, str(name)

    def __repr__(self) -> str:
        return f"PathConstraint({getattr(self.function, '__name__', self.function)!r}, name={self.name!r})"

    def _call(self, s: Array, q: Array, dq: Array, ddq: Array) -> Rows:
        out = self.function(s, q, dq, ddq)
        if not (isinstance(out, tuple) and len(out) == 3):
            raise InputError(f"{self.name}: rows(s, q, dq, ddq) must return a tuple (a, b, c)")
        try:
            a, b, c = (np.asarray(v, dtype=float) for v in out)
        except (TypeError, ValueError):
            raise InputError(f"{self.name}: rows(s, q, dq, ddq) must return numeric arrays (a, b, c)") from None
        n = len(s)
        a, b, c = (v.reshape(n, 1) if v.shape == (n,) else v for v in (a, b, c))
        if a.ndim != 2 or a.shape[0] != n or b.shape != a.shape or c.shape != a.shape:
            raise InputError(f"{self.name}: rows(s, q, dq, ddq) must return a, b, c of one shape ({n}, m) for "
                             f"{n} path positions, got {a.shape}, {b.shape}, {c.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise InputError(f"{self.name}: rows(s, q, dq, ddq) returned non-finite values")
        return Rows(a=a, b=b, c=c)

    def rows(self, dyn: PathDynamics, mechanism: Mechanism) -> Rows:
        return self._call(dyn.s, dyn.q, dyn.dq, dyn.ddq)

    def excess(self, samples: PathSamples) -> float:
        r = self._call(samples.s, samples.q, samples.dq, samples.ddq)
        u, x = samples.u[:, None], samples.x[:, None]
        lhs = r.a * u + r.b * x
        scale = np.abs(r.a * u) + np.abs(r.b * x) + np.abs(r.c)
        if lhs.size == 0:
            return 0.0
        return float(np.max((lhs - r.c) / np.maximum(scale, 1e-300)))


@dataclass(frozen=True)
class ForceRows:
    """The force constraint's rows at K + 1 gridpoints.

    ``alpha u + beta x <= gamma(shrink)`` with, per facet j (shape (K + 1, 12) each):
    ``alpha = A_j . a``, ``beta = A_j . b``, ``gamma = A_j . c_Z + (1 - shrink) h_j - A_j . c``,
    where c_Z is the zonotope's centre and ``h_j = sum_i |A_j . g_i| / 2`` its half-width
    along A_j. Rows j and j + 6 are opposite facets.

    ``gamma0`` (K + 1, 12) and ``margin0`` (K + 1,), optional, are :meth:`gamma` and
    :meth:`static_margin` at shrink 0 when already computed with the rows (the fused evaluation
    of :func:`~rpm_casadi.topp.rows.path_rows`); they are returned as they are (do not modify them).
    """

    A: Array
    alpha: Array
    beta: Array
    centre: Array
    half_width: Array
    static: Array
    gamma0: Array | None = None
    margin0: Array | None = None

    def gamma(self, shrink: float = 0.0) -> Array:
        """Right-hand sides with every force range shrunk about its centre by ``shrink`` (fraction)."""
        if shrink == 0.0 and self.gamma0 is not None:
            return self.gamma0
        return self.centre + (1.0 - shrink) * self.half_width - self.static

    def static_margin(self, shrink: float = 0.0) -> Array:
        """Facet margin of the static load ``c = G`` at each gridpoint, relative to the zonotope's size (K + 1,)."""
        if shrink == 0.0 and self.margin0 is not None:
            return self.margin0
        size = np.maximum(self.half_width.max(axis=1), 1e-300)
        return self.gamma(shrink).min(axis=1) / size


class ForceConstraint:
    """The exact force-bound constraint: ``J^T F = tau`` for some ``fmin <= F <= fmax``.

    Parameters
    ----------
    fmin, fmax : float or array of 4
        Finite bounds [N, N, N, N m].
    """

    name = "force"

    def __init__(self, fmin: ArrayLike, fmax: ArrayLike) -> None:
        self.fmin, self.fmax = finite_bounds(fmin, fmax)

    @classmethod
    def of_split(cls, split: ForceSplit) -> ForceConstraint:
        """The constraint of a ForceSplit's bounds (``split.lower``, ``split.upper``), which the split has
        validated already; InputError unless they are finite (:attr:`ForceSplit.finite`)."""
        if not split.finite:
            return cls(split.lower, split.upper)  # raises the bounds' error
        out = object.__new__(cls)
        out.fmin, out.fmax = split.lower, split.upper
        return out

    def __repr__(self) -> str:
        return f"ForceConstraint(fmin={self.fmin.tolist()}, fmax={self.fmax.tolist()})"

    def rows(self, dyn: PathDynamics) -> ForceRows:
        """The rows at the gridpoints of ``dyn``."""
        nrm, G, cz = facet_normals(dyn.J, self.fmin, self.fmax)
        # One batched product gives the normals against a, b, c, the centre and the generators.
        P = nrm @ np.concatenate([np.stack([dyn.a, dyn.b, dyn.c, cz], axis=2), G.transpose(0, 2, 1)], axis=2)
        h = 0.5 * np.abs(P[:, :, 4:]).sum(axis=2)

        def both(v: Array) -> Array:
            return np.concatenate([v, -v], axis=1)

        return ForceRows(A=np.concatenate([nrm, -nrm], axis=1), alpha=both(P[:, :, 0]), beta=both(P[:, :, 1]),
                         centre=both(P[:, :, 3]), half_width=np.concatenate([h, h], axis=1), static=both(P[:, :, 2]))

    @staticmethod
    def saturated_actuators(active: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Actuators at a bound when the facets ``active`` (..., 12) bool hold with equality.

        On the facet of generator pair (i, j) the forces of the other two actuators sit
        at their bounds (the facet is the set where only f_i and f_j can vary).
        Returns (..., 4) bool.
        """
        comp = np.zeros((12, 4), dtype=bool)
        for k, (i, j) in enumerate(PAIRS):
            others = [m for m in range(4) if m not in (i, j)]
            comp[k, others] = comp[k + 6, others] = True
        out: NDArray[np.bool_] = np.einsum("...k,ka->...a", active.astype(float), comp.astype(float)) > 0
        return out
