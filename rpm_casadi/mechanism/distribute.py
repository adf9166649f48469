"""The numpy entry points of every force split: :func:`distribute` and :func:`distribute_state`.

``distribute(J, tau, split=...)`` splits given generalised forces with given Jacobians;
``distribute_state(state, split=...)`` takes a :class:`~rpm_casadi.mechanism.KinematicState`
(from :meth:`Mechanism.state`), which also carries the base-coordinate quantities that
``zero-reaction`` and the joint reaction need. Both run the graphs of
:mod:`rpm_casadi.distribution` on the backend chosen by :mod:`rpm_casadi.backend`, with the
normalised weights of the :class:`~rpm_casadi.ForceSplit` (:attr:`ForceSplit.w`) on every path.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backend import split_function
from ..distribution.closed_form import check_conditioning
from ..distribution.force_split import ForceSplit, SplitLike, as_split
from ..distribution.methods import SX_METHODS
from ..distribution.qp import SOLVED, available_qp_solvers, solve_qp_batch
from ..errors import InputError
from ..model.batch import as_batch, as_real_array, evaluate
from .result import ForceDistribution
from .state import KinematicState

__all__ = ["METHODS", "ForceDistribution", "distribute", "distribute_state", "available_methods"]

#: The closed-form methods; ``qp:<solver>`` adds one per installed QP solver.
METHODS = SX_METHODS


def available_methods() -> list[str]:
    """Every method name usable here: the closed-form ones, then ``qp:<solver>``."""
    return list(SX_METHODS) + [f"qp:{s}" for s in available_qp_solvers()]


def distribute(J: ArrayLike, tau: ArrayLike, *, split: SplitLike = None,
               compiled: bool | None = None) -> ForceDistribution:
    """Split generalised forces over the four actuators, ``J^T F = tau``.

    Parameters
    ----------
    J : array, shape (4, n) or (N, 4, n)
        Actuator Jacobian dd/dq (n = 3, or 4 in the base coordinates).
    tau : array, shape (n,) or (N, n) [N m for angles, N for lengths]
        Generalised forces.
    split : ForceSplit or str, optional
        How to split (method, weights, bounds, cond_max); a method name is short for
        ``ForceSplit(name)``; default ``pinv``. ``zero-reaction`` needs a state
        (:func:`distribute_state`).
    compiled : bool, optional
        Use the compiled C core for the closed-form methods (default: on unless
        ``RPM_CASADI_COMPILE=0``; falls back to the SX virtual machine without a compiler).

    Returns
    -------
    ForceDistribution
        ``F`` (N, 4) [N, N, N, N m], ``feasible``, ``s``, ``margin``, ``condition_number``
        (N,), ``reaction`` None; a single J (4, n) drops the leading N of every field.

    Raises
    ------
    InputError
        Bad split, missing solver, wrong shapes, non-finite J or tau.
    SingularityError
        ``J^T W^-1 J`` is near singular at some sample (condition number above ``cond_max``).
    """
    if isinstance(J, KinematicState):
        raise InputError("distribute(J, tau) takes arrays; for a KinematicState use distribute_state(state)")
    sp = as_split(split)
    Ja = as_real_array(J, "J")
    if Ja.ndim not in (2, 3):
        raise InputError(f"J must have shape (4, n) or (N, 4, n) with n = 3 or 4, got {Ja.shape}")
    return _distribute(Ja[None] if Ja.ndim == 2 else Ja, tau, Ja.ndim == 2, None, sp, compiled)


def distribute_state(state: KinematicState, *, split: SplitLike = None,
                     compiled: bool | None = None) -> ForceDistribution:
    """Split the generalised forces of a kinematic state over the four actuators.

    Parameters
    ----------
    state : KinematicState
        From :meth:`Mechanism.state`: J (N, 4, n), tau (N, n) and, unless computed with
        ``base=False``, the base-coordinate quantities (needed by ``zero-reaction`` and
        for the joint reaction); a one-sample state (J (4, n)) gives a one-sample result.
    split : ForceSplit or str, optional
        How to split; a method name is short for ``ForceSplit(name)``; default ``pinv``.
    compiled : bool, optional
        As for :func:`distribute`.

    Returns
    -------
    ForceDistribution
        ``F`` (N, 4) [N, N, N, N m], ``feasible``, ``s``, ``margin``, ``reaction`` (None without
        the base quantities), ``condition_number`` (N,); the leading N dropped for one sample.

    Raises
    ------
    InputError
        Bad split, missing solver, wrong shapes, ``zero-reaction`` without the base quantities.
    SingularityError
        ``J^T W^-1 J`` is near singular at some sample.
    """
    if not isinstance(state, KinematicState):
        raise InputError(f"distribute_state takes a KinematicState (Mechanism.state(q, qd, qdd)), "
                         f"got {type(state).__name__}; for arrays use distribute(J, tau)")
    sp = as_split(split)
    J = np.asarray(state.J, dtype=float)
    if J.ndim not in (2, 3):
        raise InputError(f"state.J must have shape (4, n) or (N, 4, n), got {J.shape}")
    single = J.ndim == 2
    if single:
        state = state.batched()
        J = J[None]
    return _distribute(J, state.tau, single, state, sp, compiled)


def distribute_within(state: KinematicState, lo: ArrayLike, hi: ArrayLike, *, split: SplitLike = None,
                      compiled: bool | None = None) -> ForceDistribution:
    """:func:`distribute_state` with force bounds of each sample's own, lo and hi of shape (N, 4) [N, N, N, N m].

    They replace the split's fmin/fmax (e.g. :meth:`ForceSplit.bounds_at`, the drive envelope's box
    within them). ``qp:<solver>`` methods take the closed-form ``exact`` split here (the same problem).
    """
    sp = as_split(split)
    if sp.is_qp:
        sp = sp.replace(method="exact")
    st = state.batched()
    J = np.asarray(st.J, dtype=float)
    L, H = (np.asarray(v, dtype=float) for v in (lo, hi))
    if L.shape != (len(J), 4) or H.shape != L.shape:
        raise InputError(f"per-sample bounds must have shape ({len(J)}, 4), got {L.shape} and {H.shape}")
    return _distribute(J, st.tau, False, st, sp, compiled, bounds=(L, H))


def _check_inputs(Jb: NDArray[np.float64], tau: ArrayLike | None, single: bool) -> NDArray[np.float64]:
    """Check J (N, 4, n) and tau; return tau as (N, n)."""
    if Jb.shape[1] != 4 or Jb.shape[2] not in (3, 4):
        shape = Jb.shape[1:] if single else Jb.shape
        raise InputError(f"J must have shape (4, n) or (N, 4, n) with n = 3 or 4, got {shape}")
    if tau is None:
        raise InputError("tau is missing")
    tau_b, _ = as_batch(tau, Jb.shape[2], "tau")
    if tau_b.shape[0] != Jb.shape[0]:
        raise InputError(f"J has {Jb.shape[0]} samples, tau has {tau_b.shape[0]}")
    if not np.all(np.isfinite(Jb)):
        raise InputError("J has non-finite entries")
    return tau_b


def _distribute(Jb: NDArray[np.float64], tau: ArrayLike | None, single: bool, state: KinematicState | None,
                sp: ForceSplit, compiled: bool | None,
                bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None) -> ForceDistribution:
    """The shared body: Jb (N, 4, n), tau (n,) or (N, n); ``single`` drops the leading N of the result;
    ``bounds``: per-sample lo, hi (N, 4) instead of the split's fmin, fmax."""
    t0 = time.perf_counter()
    tau_b = _check_inputs(Jb, tau, single)
    n = Jb.shape[2]
    w, lo, hi = sp.w, sp.lower, sp.upper
    have_base = state is not None and state.J4 is not None
    if sp.method == "zero-reaction" and not have_base:
        raise InputError("zero-reaction needs the base-coordinate state: "
                         "use distribute_state(Mechanism.state(q, qd, qdd))")
    cond = check_conditioning(Jb, w, sp.cond_max)

    N = len(Jb)
    shared: tuple[int, ...]
    base: list[ArrayLike]
    if state is not None and state.J4 is not None:
        base, shared = [state.J4, state.tau4, state.grad_g], (2, 3, 4)  # type: ignore[list-item]
    else:
        base, shared = [np.zeros((4, 4)), np.zeros(4), np.zeros(4)], (2, 3, 4, 5, 6, 7)
    common: list[ArrayLike] = [Jb, tau_b, w, lo, hi]
    if bounds is not None:  # per-sample bounds: mapped over the samples, not shared
        common[3:5] = bounds
        shared = tuple(i for i in shared if i not in (3, 4))

    def run(fn: ca.Function, *extra: ArrayLike) -> list[NDArray[np.float64]]:
        sh = tuple(i + len(extra) for i in shared)
        return evaluate(fn, N, *extra, *common, *base, shared=sh)

    solver_status: NDArray[np.str_] | None = None
    if sp.is_qp:
        F0 = run(split_function("pinv", n, compiled))[0]
        Fq, status = solve_qp_batch(sp.method[3:], Jb, tau_b, w, lo, hi, warm=F0)
        found = status == SOLVED
        Ffb = run(split_function("exact", n, compiled))[0]
        F = np.where(found[:, None], Fq, Ffb)
        s, feas_value, margin, reaction = run(split_function("assess", n, compiled), F)
        feasible = (feas_value > 0.5) & found
        solver_status = np.array(["solved", "infeasible", "failed"])[status]
    else:
        F, s, feas_value, margin, reaction = run(split_function(sp.method, n, compiled))
        feasible = feas_value > 0.5

    pick: Callable[[NDArray], NDArray] = (lambda a: a[0]) if single else (lambda a: a)
    return ForceDistribution(
        F=pick(F), feasible=pick(feasible), s=pick(s), margin=pick(margin),
        reaction=pick(reaction) if have_base else None, condition_number=pick(cond),
        split=sp, solve_time=time.perf_counter() - t0,
        solver_status=pick(solver_status) if solver_status is not None else None,
    )
