"""Bounded splits through general QP solvers (qpsolvers): the cross-check and fallback.

``qp:<solver>`` solves the same problem as ``exact``,

    minimise F^T W F   subject to   J^T F = tau,   fmin <= F <= fmax,

with the solver's tolerances tightened so that the answers agree with ``exact`` to
about 1e-7 relative (OSQP's defaults are far looser). Along a trajectory the
previous sample's F warm-starts the next solve where the solver takes one.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, SolverError

__all__ = ["EXTRA_FOR", "FAILED", "INFEASIBLE", "QP_SETTINGS", "SOLVED", "available_qp_solvers", "check_solver",
           "solve_qp_batch"]

#: Per-solver settings profiles, tried in order until one reports success, chosen on
#: seeded random problems for agreement with ``exact`` to 1e-7 relative. The second
#: profile catches the rare problem where the first stalls (OSQP) or falsely
#: certifies infeasibility (ProxQP).
QP_SETTINGS: dict[str, list[dict]] = {
    "osqp": [dict(eps_abs=1e-8, eps_rel=1e-8, polishing=True, adaptive_rho_interval=25, max_iter=20_000),
             dict(eps_abs=1e-8, eps_rel=1e-8, polishing=True, scaling=0, max_iter=20_000)],
    "clarabel": [dict(tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12, tol_ktratio=1e-10)],
    "daqp": [dict()],
    "proxqp": [dict(eps_abs=1e-10, eps_rel=0.0, mu_in=1e-3, max_iter=1000),
               dict(eps_abs=1e-10, eps_rel=0.0, compute_preconditioner=False, max_iter=1000)],
    "piqp": [dict(eps_abs=1e-12, eps_rel=1e-12)],
    "quadprog": [dict()],
}

#: Per-sample solver outcome codes of :func:`solve_qp_batch`.
SOLVED, INFEASIBLE, FAILED = 0, 1, 2

#: The pip extra that installs each optional solver.
EXTRA_FOR = {"daqp": "daqp", "proxqp": "proxqp", "quadprog": "quadprog", "piqp": "piqp"}

#: Solvers that accept an initial guess (warm start) through qpsolvers.
_WARM = {"osqp", "proxqp", "daqp", "piqp"}


def available_qp_solvers() -> list[str]:
    """The qpsolvers backends installed here that rpm-casadi has settings for."""
    import qpsolvers

    return [s for s in QP_SETTINGS if s in qpsolvers.available_solvers]


def check_solver(name: str) -> None:
    """Raise InputError unless the qpsolvers backend `name` is installed and has settings here."""
    avail = available_qp_solvers()
    if name not in avail:
        known = ", ".join(f"qp:{s}" for s in avail) or "none"
        hint = (f"; install it with pip install 'rpm-casadi[{EXTRA_FOR[name]}]'" if name in EXTRA_FOR
                else "" if name in QP_SETTINGS else f"; rpm-casadi knows {', '.join(QP_SETTINGS)}")
        raise InputError(f"QP solver {name!r} is not available (available: {known}){hint}")


def _infeasible_status(solver: str, sol: Any) -> bool:
    """Whether the solver itself certified the problem infeasible (not just failed)."""
    info = (sol.extras or {}).get("info")
    text = " ".join(str(getattr(info, a, "")) for a in ("status", "status_val")) if info is not None else ""
    text += " " + str((sol.extras or {}).get("status", ""))
    if solver in ("daqp", "quadprog"):
        return True  # exact active-set methods: with a definite P they fail only on inconsistent constraints
    return "infeasib" in text.lower()


def solve_qp_batch(solver: str, J: np.ndarray, tau: np.ndarray, w: np.ndarray,
                   fmin: np.ndarray, fmax: np.ndarray,
                   warm: np.ndarray | None = None) -> tuple[NDArray[np.float64], NDArray[np.int_]]:
    """Solve N bounded QPs, one per sample.

    Parameters
    ----------
    J : array, shape (N, 4, n);  tau : array, shape (N, n);  w : array, shape (4,)
    fmin, fmax : array, shape (4,), may hold infinities
    warm : array, shape (N, 4), optional
        Starting guesses (e.g. the closed-form F0); the previous solution is used
        where the solver takes a warm start.

    Returns
    -------
    F : array, shape (N, 4)
        The solver's solution (NaN where it found none).
    status : array of int, shape (N,)
        The solver's own outcome: :data:`SOLVED`, :data:`INFEASIBLE` (it certified
        infeasibility under every settings profile) or :data:`FAILED`.
    """
    check_solver(solver)
    import qpsolvers

    N = len(J)
    P = np.diag(2.0 * w)
    q = np.zeros(4)
    lb = None if np.all(np.isneginf(fmin)) else fmin
    ub = None if np.all(np.isposinf(fmax)) else fmax
    F = np.full((N, 4), np.nan)
    status = np.full(N, FAILED)
    prev = None
    for k in range(N):
        init = prev if prev is not None else (warm[k] if warm is not None else None)
        problem = qpsolvers.Problem(P, q, A=J[k].T.copy(), b=tau[k].copy(), lb=lb, ub=ub)
        certified = 0
        for settings in QP_SETTINGS[solver]:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sol = qpsolvers.solve_problem(problem, solver=solver,
                                                  initvals=init if solver in _WARM else None, **settings)
            except Exception as exc:  # solver-specific errors become the package's own
                raise SolverError(f"qp:{solver} failed at sample {k}: {exc}") from exc
            if bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x)):
                F[k], status[k], prev = sol.x, SOLVED, sol.x
                break
            certified += _infeasible_status(solver, sol)
        else:
            if certified == len(QP_SETTINGS[solver]):
                status[k] = INFEASIBLE
    return F, status
