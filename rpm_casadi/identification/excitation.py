"""Excitation motions: finite Fourier series inside the limits that make the base regressor well conditioned.

Each coordinate of the mode follows, over one period ``T`` (``w = 2 pi / T``),

    q_j(t) = q0_j + sum_{k=1..H} a_jk sin(k w t) + b_jk (1 - cos(k w t))

with ``a_j1 = -sum_{k>=2} k a_jk`` and ``b_j1 = -sum_{k>=2} k^2 b_jk``, so that the motion starts and
ends at rest at ``q0`` with zero acceleration (and can be repeated). The free coefficients minimise
the logarithm of the condition number of the column-normalised base regressor stacked over
``samples`` instants (the base columns of the mode: :func:`~.base.base_parameters` at random states),
subject to every limit of the mechanism (:mod:`rpm_casadi.description.workspace`), the reach, and
the force bounds if given, at those instants with a share of each range kept free (``limit_reserve``; SLSQP,
:func:`scipy.optimize.minimize`).
The result is checked at 1 kHz without that reserve, and shrunk towards ``q0`` (its coefficients
scaled by 0.95 at a time) until every limit and bound holds there.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..description.workspace import limit_bounds
from ..distribution.force_split import ForceSplit, SplitLike, as_split
from ..errors import InputError, RpmError, SolverError
from ..io.atomic import atomic_write_text
from ..io.table import table_text
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.dynamics import model_functions
from ..trajectories import Trajectory
from .base import BaseParameters, base_parameters
from .regressor import regressor

__all__ = ["DEFAULT_CENTRES", "Excitation", "FourierMotion", "excitation", "trajectory_csv_text",
           "write_trajectory_csv"]

LOGGER = logging.getLogger(__name__)

_DEG = math.pi / 180
#: The default centre pose ``q0`` of each mode: the middle of the paper's motion [rad, m].
DEFAULT_CENTRES = {"1R2T": (5 * _DEG, -0.015, 0.24), "2R1T": (5 * _DEG, 5 * _DEG, 0.24)}


@dataclass(frozen=True, kw_only=True)
class FourierMotion:
    """A finite-Fourier-series motion (see the module text); a :class:`~rpm_casadi.MotionLike`.

    mode : Mode
    q0 : array, shape (n,)            the centre, start and end pose [rad, m]
    a, b : array, shape (n, H)        sine and (1 - cosine) amplitudes [rad, m], harmonic k in column k-1
    duration : float                  the period T [s]
    """

    mode: Mode
    q0: NDArray[np.float64]
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    duration: float

    @property
    def t0(self) -> float:
        return 0.0

    @property
    def t_end(self) -> float:
        return self.duration

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """q, qd, qdd, each shape (N, n), at times t (N,) [s]."""
        tt = np.asarray(t, dtype=float).reshape(-1)
        w = 2 * math.pi / self.duration
        k = np.arange(1, self.a.shape[1] + 1) * w  # (H,)
        ph = np.outer(tt, k)  # (N, H)
        s, c = np.sin(ph), np.cos(ph)
        q = self.q0 + s @ self.a.T + (1 - c) @ self.b.T
        qd = (c * k) @ self.a.T + (s * k) @ self.b.T
        qdd = (-s * k**2) @ self.a.T + (c * k**2) @ self.b.T
        return q, qd, qdd

    def sample(self, rate: float = 1000.0) -> Trajectory:
        """Samples at ``rate`` [Hz], both ends included."""
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"rate must be a positive number of Hz, got {rate!r}")
        t = np.linspace(0.0, self.duration, max(int(round(self.duration * rate)), 1) + 1)
        q, qd, qdd = self.evaluate(t)
        return Trajectory(self.mode, t, q, qd=qd, qdd=qdd)


@dataclass(frozen=True, kw_only=True)
class Excitation:
    """The result of :func:`excitation`.

    motion : FourierMotion
    cond : float                  condition number of the column-normalised base regressor at 1 kHz
    base : BaseParameters         the mode's base parameters (structural)
    """

    motion: FourierMotion
    cond: float
    base: BaseParameters


def _coefficients(x: NDArray[np.float64], n: int, H: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Free coefficients (n, 2, H-1) -> a, b (n, H) with the rest conditions."""
    free = x.reshape(n, 2, H - 1)
    k = np.arange(2, H + 1)
    a = np.column_stack([-(free[:, 0] @ k), free[:, 0]])
    b = np.column_stack([-(free[:, 1] @ k**2), free[:, 1]])
    return a, b


def _structural_base(mode: str, q0: NDArray[np.float64], params: Parameters,
                     rng: np.random.Generator) -> BaseParameters:
    """The base parameters of random states near q0: what any rich enough motion of the mode identifies."""
    n = len(q0)
    q = q0 + 0.01 * rng.standard_normal((200, n))
    qd = 0.1 * rng.standard_normal((200, n))
    qdd = rng.standard_normal((200, n))
    return base_parameters(regressor(mode, q, qd, qdd, params=params).reshape(-1, 17))


def _log_cond(Y: NDArray[np.float64], cols: list[int]) -> float:
    A = Y[:, :, cols].reshape(-1, len(cols))
    if not np.isfinite(A).all():  # out of reach (a line search step): worse than any motion inside
        return 1e3
    A = A / np.maximum(np.linalg.norm(A, axis=0), 1e-300)
    s = np.linalg.svd(A, compute_uv=False)
    return float(np.log(s[0] / max(s[-1], 1e-300)))


def _bounded(split: SplitLike) -> ForceSplit | None:
    """The split whose forces are bounded, or None without finite bounds."""
    sp = as_split(split)
    return sp if sp.bounded else None


def _check_limit_reserve(limit_reserve: object) -> float:
    if isinstance(limit_reserve, bool) or not isinstance(limit_reserve, (int, float)) or \
            not (math.isfinite(limit_reserve) and 0 <= limit_reserve < 0.5):
        raise InputError(f"limit_reserve must be a fraction of each range limit's span from 0 to below 0.5, got "
                         f"{limit_reserve!r}")
    return float(limit_reserve)


def _check_options(mode: str, duration: float, harmonics: int, samples: int) -> None:
    if mode not in DEFAULT_CENTRES:
        raise InputError(f"excitation needs an operation mode (1R2T or 2R1T), got {mode}")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (isinstance(harmonics, int) and 2 <= harmonics <= 20):
        raise InputError(f"harmonics must be an integer from 2 to 20, got {harmonics!r}")
    if not (isinstance(samples, int) and samples >= 10):
        raise InputError(f"samples must be an integer >= 10, got {samples!r}")


class _Problem:
    """The optimisation of :func:`excitation`: coefficients x -> motion, objective, constraints."""

    def __init__(self, m: Mechanism, centre: NDArray[np.float64], *, duration: float, harmonics: int,
                 samples: int, limit_reserve: float, split: ForceSplit | None, cols: list[int]) -> None:
        self.m, self.centre, self.duration, self.H, self.samples = m, centre, duration, harmonics, samples
        self.split, self.cols = split, cols
        lo, hi = (split.lower, split.upper) if split is not None else (np.full(4, -np.inf), np.full(4, np.inf))
        self.f_lo, self.f_hi = np.isfinite(lo), np.isfinite(hi)
        self.fmin, self.fmax = lo[self.f_lo], hi[self.f_hi]
        fn = model_functions(m.params, m.mode.name)
        self.limits, self.reach = fn["limits"].map(samples), fn["reach"].map(samples)
        lo, hi = limit_bounds(m.params)
        self.span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        self.lo = np.where(np.isfinite(lo), lo + limit_reserve * self.span, -np.inf)
        self.hi = np.where(np.isfinite(hi), hi - limit_reserve * self.span, np.inf)
        self.t = np.linspace(0.0, duration, samples, endpoint=False)
        self.unit = np.array([0.05 if c in ("theta", "phi") else 0.01 for c in m.mode.coordinates])

    def motion(self, x: NDArray[np.float64]) -> FourierMotion:
        n = len(self.centre)
        a, b = _coefficients(x * np.repeat(self.unit, 2 * (self.H - 1)), n, self.H)
        return FourierMotion(mode=self.m.mode, q0=self.centre, a=a, b=b, duration=float(self.duration))

    def objective(self, x: NDArray[np.float64]) -> float:
        q, qd, qdd = self.motion(x).evaluate(self.t)
        return _log_cond(regressor(self.m.mode.name, q, qd, qdd, params=self.m.params), self.cols)

    def constraints(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every entry >= 0 inside the limits (scaled by each limit's range)."""
        q, qd, qdd = self.motion(x).evaluate(self.t)
        v = np.nan_to_num(np.asarray(self.limits(q.T)).T, nan=-1e6)
        rad = np.nan_to_num(np.asarray(self.reach(q.T)[0]).T, nan=-1e6)
        lo_ok, hi_ok = np.isfinite(self.lo), np.isfinite(self.hi)
        out = [((v - self.lo) / self.span)[:, lo_ok].ravel(), ((self.hi - v) / self.span)[:, hi_ok].ravel(),
               (rad / self.m.params.L**2 - 1e-3).ravel()]
        if self.split is not None:
            try:
                F = np.nan_to_num(np.asarray(self.m.forces(q, qd, qdd, split=self.split)), nan=1e6)
            except RpmError:  # out of reach or singular: the other constraints push back
                F = np.full((len(q), 4), 1e6)
            out.append(((F[:, self.f_lo] - self.fmin) / (np.abs(self.fmin) + 1.0)).ravel())
            out.append(((self.fmax - F[:, self.f_hi]) / (np.abs(self.fmax) + 1.0)).ravel())
        return np.concatenate(out)


def excitation(mech: MechanismLike, *, duration: float, params: Parameters | None = None, harmonics: int = 5,
               q0: ArrayLike | None = None, split: SplitLike = None, samples: int = 80,
               seed: int = 0, maxiter: int = 60, limit_reserve: float = 0.02) -> Excitation:
    """A finite-Fourier-series excitation motion that minimises the condition number of the base regressor.

    Parameters
    ----------
    mech : Mechanism or str
        The mode (``1R2T`` or ``2R1T``) and the parameters whose limits bound the motion.
    duration : float [s]
        The period, start and end at rest at ``q0``.
    params : Parameters, optional
        With a mode name: the parameters (default the paper's).
    harmonics : int
        H, the number of harmonics (at least 2).
    q0 : array, shape (n,), optional
        The centre pose [rad, m]; default :data:`DEFAULT_CENTRES`.
    split : ForceSplit, optional
        With bounds (``fmin``/``fmax`` [N, N, N, N m]): the forces of its method stay within them at
        the sampled instants (``ForceSplit("exact", ...)``: some split of the forces exists within
        the bounds; ``"pinv"``: the weighted minimum-norm split does). A method name or none: no
        force bounds.
    samples : int
        Instants per period at which the condition number and the limits are evaluated.
    seed : int
        Seed of the start coefficients.
    maxiter : int
        SLSQP iterations.
    limit_reserve : float
        Fraction in [0, 0.5) of each range limit's span (pose limits and the mechanism's range limits) kept free at
        the sampled instants, as ``reserve`` keeps a fraction of the force bounds free elsewhere; the 1 kHz check
        after the fit uses the limits themselves.

    Raises
    ------
    InputError for bad options, WorkspaceError for a centre outside the limits, SolverError if
    no start motion inside the limits (and force bounds) is found.
    """
    share = _check_limit_reserve(limit_reserve)
    m = as_mechanism(mech, params=params)
    mode = m.mode.name
    _check_options(mode, duration, harmonics, samples)
    n = m.mode.dof
    centre = np.asarray(DEFAULT_CENTRES[mode] if q0 is None else q0, dtype=float).reshape(-1)
    if centre.shape != (n,) or not np.isfinite(centre).all():
        raise InputError(f"q0 must be {n} finite values, got {q0!r}")
    m.state(centre[None, :], np.zeros((1, n)), np.zeros((1, n)), base=False)  # WorkspaceError if outside
    rng = np.random.default_rng(seed)
    base = _structural_base(mode, centre, m.params, rng)
    pb = _Problem(m, centre, duration=float(duration), harmonics=harmonics, samples=samples,
                  limit_reserve=share, split=_bounded(split), cols=list(base.independent))
    x0 = 0.1 * rng.standard_normal(n * 2 * (harmonics - 1))
    for _ in range(30):  # shrink the start into the limits
        if np.all(pb.constraints(x0) >= 0):
            break
        x0 *= 0.5
    else:
        raise SolverError("no start motion inside the limits: move q0 away from the limits or the force bounds")
    sol = scipy.optimize.minimize(pb.objective, x0, method="SLSQP",
                                  constraints=[{"type": "ineq", "fun": pb.constraints}],
                                  options={"maxiter": maxiter, "ftol": 1e-6})
    x = sol.x if np.all(pb.constraints(sol.x) >= -1e-9) else x0
    # Every limit (and force bound) at 1 kHz without the reserve: shrink the motion towards q0 until it holds.
    rate = max(1000.0, 4 * samples / duration)
    dense = _Problem(m, centre, duration=float(duration), harmonics=harmonics,
                     samples=int(round(duration * rate)) + 1, limit_reserve=0.0, split=pb.split, cols=pb.cols)
    dense.t = np.linspace(0.0, duration, dense.samples)
    for _ in range(60):
        if np.all(dense.constraints(x) >= 0):
            break
        x = 0.95 * x
    else:
        raise SolverError("the excitation motion leaves the limits between its sampled instants; raise samples")
    best = pb.motion(x)
    tr = best.sample(rate)
    cond = float(np.exp(_log_cond(regressor(mode, tr.q, tr.qd, tr.qdd, params=m.params), pb.cols)))
    LOGGER.info("excitation: condition number %.4g after %d SLSQP iterations (%s)", cond, sol.nit, sol.message)
    return Excitation(motion=best, cond=cond, base=base)


def trajectory_csv_text(trajectory: Trajectory) -> str:
    """``t``, the mode's coordinates, ``d<name>`` and ``dd<name>``: the format ``solve --trajectory`` reads."""
    names = trajectory.mode.coordinates
    header = ["t", *names, *(f"d{c}" for c in names), *(f"dd{c}" for c in names)]
    cols = [trajectory.t, *trajectory.q.T, *trajectory.qd.T, *trajectory.qdd.T]
    return table_text(header, cols)


def write_trajectory_csv(path: str | os.PathLike, trajectory: Trajectory) -> None:
    """Write :func:`trajectory_csv_text` atomically."""
    atomic_write_text(path, trajectory_csv_text(trajectory))
