"""One call for every distribution method: :func:`distribute`."""

from __future__ import annotations

import time

import numpy as np

from ..errors import InputError
from ..model.batch import as_batch, evaluate
from .bounds import check_bounds
from .closed_form import DEFAULT_COND_MAX, check_conditioning, check_weights
from .qp import SOLVED, available_qp_solvers, solve_qp_batch
from .result import ForceDistribution
from .split import SX_METHODS, assess_function, method_function

__all__ = ["METHODS", "ForceDistribution", "distribute", "available_methods"]

#: The closed-form methods; ``qp:<solver>`` adds one per installed QP solver.
METHODS = SX_METHODS


def available_methods() -> list[str]:
    """Every method name usable here: the closed-form ones, then ``qp:<solver>``."""
    return list(SX_METHODS) + [f"qp:{s}" for s in available_qp_solvers()]


def _split_function(method: str, n: int, compiled: bool | None):
    """The method's graph: compiled C when enabled and available (n = 3), else SX."""
    from ..codegen.core import compile_enabled, split_core

    sx = method_function(method, n) if method != "assess" else assess_function(n)
    if n != 3 or not (compile_enabled() if compiled is None else compiled):
        return sx
    core = split_core()
    return sx if core is None else core[sx.name()]


def distribute(J, tau=None, *, method: str = "pinv", weights=None, fmin=None, fmax=None,
               cond_max: float = DEFAULT_COND_MAX, compiled: bool | None = None) -> ForceDistribution:
    """Split generalised forces over the four actuators, ``J^T F = tau``.

    Parameters
    ----------
    J : KinematicState, or array of shape (4, n) or (N, 4, n)
        Either the state from :meth:`Mechanism.state` (which carries J, tau and the
        base-coordinate quantities; then leave ``tau`` out), or the Jacobian dd/dq.
    tau : array, shape (n,) or (N, n) [N m for angles, N for lengths]
        Generalised forces, when J is an array.
    method : str
        ``pinv`` (Eq. 35, default), ``exact`` (min F^T W F within the bounds),
        ``max-margin`` (largest smallest distance to the bounds, relative to each
        range; needs finite bounds), ``min-max`` (min max_i w_i |f_i| within the
        bounds), ``zero-reaction`` (F = J4^-T tau4, no load on the reconfigurable
        joint; needs a state), or ``qp:<solver>`` (the ``exact`` problem through
        qpsolvers, see :func:`available_methods`).
    weights : array, shape (4,), optional
        Diagonal of W, positive; default identity.
    fmin, fmax : float or array of 4, optional
        Bounds [N, N, N, N m]; default unbounded.
    cond_max : float
        Largest accepted condition number of ``J^T W^-1 J``.
    compiled : bool, optional
        Use the compiled C core for the closed-form methods (default: on unless
        ``RPM_CASADI_COMPILE=0``; falls back to the SX virtual machine without a compiler).

    Returns
    -------
    ForceDistribution
        ``F`` (N, 4) [N, N, N, N m], ``feasible``, ``s``, ``margin``, ``reaction``,
        ``condition_number`` (N,). A single J (4, n) gives F (4,) and scalars; a
        KinematicState is always batched (leading N, N = 1 for one sample).

    Raises
    ------
    InputError
        Unknown method, bad weights or bounds, missing solver, wrong shapes.
    SingularityError
        ``J^T W^-1 J`` is near singular at some sample.
    """
    t0 = time.perf_counter()
    state = None
    if hasattr(J, "J") and hasattr(J, "tau"):
        if tau is not None:
            raise InputError("give either a KinematicState or J and tau, not both")
        state, J, tau = J, J.J, J.tau
    J = np.asarray(J, dtype=float)
    single = J.ndim == 2 and (state is None)
    Jb = J[None] if J.ndim == 2 else J
    if Jb.ndim != 3 or Jb.shape[1] != 4 or Jb.shape[2] not in (3, 4):
        raise InputError(f"J must have shape (4, n) or (N, 4, n) with n = 3 or 4, got {J.shape}")
    if tau is None:
        raise InputError("tau is missing")
    n = Jb.shape[2]
    tau_b, _ = as_batch(tau, n, "tau")
    if tau_b.shape[0] != Jb.shape[0]:
        raise InputError(f"J has {Jb.shape[0]} samples, tau has {tau_b.shape[0]}")
    if not np.all(np.isfinite(Jb)):
        raise InputError("J has non-finite entries")
    w = check_weights(weights)
    lo, hi = check_bounds(fmin, fmax)
    methods = available_methods()
    if method not in methods and not method.startswith("qp:"):
        raise InputError(f"unknown distribution method {method!r}; valid methods are {', '.join(methods)}")
    if method == "max-margin" and not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("max-margin needs finite fmin and fmax for all four actuators")
    have_base = state is not None and state.J4 is not None
    if method == "zero-reaction" and not have_base:
        raise InputError("zero-reaction needs the base-coordinate state: pass Mechanism.state(q, qd, qdd)")
    cond = check_conditioning(Jb, w, cond_max)

    N = len(Jb)
    if have_base:
        base, shared = [state.J4, state.tau4, state.grad_g], (2, 3, 4)
    else:
        base, shared = [np.zeros((4, 4)), np.zeros(4), np.zeros(4)], (2, 3, 4, 5, 6, 7)
    common = [Jb, tau_b, w, lo, hi]

    def run(fn, *extra):
        sh = tuple(i + len(extra) for i in shared)
        return evaluate(fn, N, *extra, *common, *base, shared=sh)

    if method.startswith("qp:"):
        F0 = run(_split_function("pinv", n, compiled))[0]
        Fq, status = solve_qp_batch(method[3:], Jb, tau_b, w, lo, hi, warm=F0)
        found = status == SOLVED
        Ffb = run(_split_function("exact", n, compiled))[0]
        F = np.where(found[:, None], Fq, Ffb)
        s, feas, margin, reaction = run(_split_function("assess", n, compiled), F)
        feas = (feas > 0.5) & found
        solver_status = np.array(["solved", "infeasible", "failed"])[status]
    else:
        F, s, feas, margin, reaction = run(_split_function(method, n, compiled))
        feas = feas > 0.5
        solver_status = None

    def pick(a):
        return a[0] if single else a

    return ForceDistribution(
        F=pick(F), feasible=pick(feas), s=pick(s), margin=pick(margin),
        reaction=pick(reaction) if have_base else None, condition_number=pick(cond),
        method=method, weights=w, fmin=lo, fmax=hi, solve_time=time.perf_counter() - t0,
        solver_status=pick(solver_status) if solver_status is not None else None,
    )
