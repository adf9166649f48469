"""The one result type of every force split: :class:`ForceDistribution`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..distribution.force_split import ForceSplit
from ..drives.model import drive_outputs

__all__ = ["ForceDistribution"]


@dataclass(frozen=True, kw_only=True)
class ForceDistribution:
    """Result of every force split: :meth:`Mechanism.distribute`, :func:`~rpm_casadi.distribute`,
    :func:`~rpm_casadi.distribute_state`, :meth:`ForceController.batch` (and, with the motion's
    data added, :class:`~rpm_casadi.ForceSolution`).

    **One rule for one sample:** the shapes below are for a batch of N samples; when the input
    was one sample (q of shape (n,), J of shape (4, n), a one-sample :class:`KinematicState`) the
    leading N is dropped from every per-sample field: ``F`` is (4,), ``feasible``, ``s``,
    ``margin``, ``reaction``, ``condition_number`` and ``solver_status`` are scalars (0-d), and
    ``w``, ``tm``, ``i`` are (4,).
    A batch of one sample (q of shape (1, n)) keeps N = 1.

    Attributes
    ----------
    F : array, shape (N, 4) [N, N, N, N m]
        Actuator forces, positive along increasing d_i. Where infeasible, the F
        that violates the bounds least (relative to each actuator's range); for
        ``pinv`` and ``zero-reaction``, which do not look at the bounds, their own F.
    feasible : array of bool, shape (N,)
        F satisfies ``fmin <= F <= fmax`` (to 1e-9 relative); for ``qp:`` methods
        also the solver's own success status.
    s : array, shape (N,)
        Null-space parameter: ``F = F0 + s n`` with F0 the ``pinv`` split and n the
        unit cofactor null vector of ``J^T``.
    margin : array, shape (N,)
        Smallest distance of any f_i to its bounds, in that actuator's unit (N or
        N m); negative where a bound is violated, inf without bounds.
    reaction : array, shape (N,) or None
        Load mu on the reconfigurable joint [N m] (inf at the switch configuration
        unless zero); None when the call had no base-coordinate state.
    condition_number : array, shape (N,)
        Condition number of ``J^T W^-1 J`` (W normalised, see :attr:`ForceSplit.w`).
    split : ForceSplit
        The split that produced the forces (method, weights, bounds, cond_max).
    solve_time : float [s]
        Wall time of the whole call.
    solver_status : array of str, shape (N,), or None
        For ``qp:`` methods the solver's own outcome per sample: ``solved``,
        ``infeasible`` (the solver certified it) or ``failed`` (no convergence; F is
        then the ``exact`` split and ``feasible`` is False).
    w : array, shape (N, 4) [rad/s], or None
        Motor speeds ``r_i d_i'`` when the split has drives (:attr:`ForceSplit.drives`) and the
        call knew the motion's rates (:meth:`Mechanism.distribute`, :func:`solve_trajectory`);
        None otherwise.
    tm : array, shape (N, 4) [N m], or None
        Motor torques of the drive model (``docs/drives.md``, :func:`~rpm_casadi.drives.drive_outputs`)
        for these forces; None as ``w``.
    i : array, shape (N, 4) [A], or None
        Motor currents ``tm_i / kt_i``; None as ``w``, or when some drive has no torque constant.
    """

    F: np.ndarray
    feasible: np.ndarray
    s: np.ndarray
    margin: np.ndarray
    reaction: np.ndarray | None
    condition_number: np.ndarray
    split: ForceSplit
    solve_time: float
    solver_status: np.ndarray | None = None
    w: np.ndarray | None = None
    tm: np.ndarray | None = None
    i: np.ndarray | None = None

    @property
    def method(self) -> str:
        """The split's method name."""
        return self.split.method

    @property
    def weights(self) -> NDArray[np.float64]:
        """The weights used, normalised to a largest weight of 1, shape (4,) (:attr:`ForceSplit.w`)."""
        return self.split.w

    @property
    def fmin(self) -> NDArray[np.float64]:
        """Lower bounds, shape (4,) [N, N, N, N m] (``-inf`` where unbounded)."""
        return self.split.lower

    @property
    def fmax(self) -> NDArray[np.float64]:
        """Upper bounds, shape (4,) [N, N, N, N m] (``+inf`` where unbounded)."""
        return self.split.upper

    def first(self) -> ForceDistribution:
        """The first sample alone (every per-sample field without its leading N)."""
        pick: dict[str, Any] = {k: (None if getattr(self, k) is None else getattr(self, k)[0])
                for k in ("F", "feasible", "s", "margin", "reaction", "condition_number", "solver_status", "w",
                          "tm", "i")}
        return dataclasses.replace(self, **pick)

    def with_drive_outputs(self, d_dot: ArrayLike, d_ddot: ArrayLike) -> ForceDistribution:
        """This result with ``w``, ``tm`` and ``i`` of its split's drives filled in (itself without drives).

        d_dot, d_ddot : arrays, shape (N, 4) (or (4,) for a single sample) [m/s, rad/s for d4; /s^2]
            The actuator rates and accelerations of the samples.
        """
        drives = self.split.drives
        if drives is None:
            return self
        out = drive_outputs(drives, d_dot, d_ddot, F=np.atleast_2d(self.F))
        if self.F.ndim == 1:
            return dataclasses.replace(self, w=out.w[0], tm=out.tm[0], i=None if out.i is None else out.i[0])
        return dataclasses.replace(self, w=out.w, tm=out.tm, i=out.i)

    @property
    def n_samples(self) -> int:
        """N (1 for a single sample)."""
        return 1 if self.F.ndim == 1 else len(self.F)

    @property
    def time_per_sample(self) -> float:
        """Wall time per sample [s]."""
        return self.solve_time / self.n_samples

    @property
    def all_feasible(self) -> bool:
        """Whether every sample is feasible."""
        return bool(np.all(self.feasible))
