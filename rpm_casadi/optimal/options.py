"""The option groups of an optimal-control problem: :class:`IpoptOptions` and :class:`Refinement`.

Both are small frozen values, checked at construction (an :class:`~rpm_casadi.errors.InputError`
names what is wrong), so that :func:`~rpm_casadi.optimal.optimize` and
:class:`~rpm_casadi.optimal.OptimalProblem` take them whole: ``ipopt=IpoptOptions(max_iter=200)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError

__all__ = ["MU_INIT", "OBJECTIVE_OPTIONS", "START_SHRINK", "VIOLATION_TOL", "IpoptOptions", "Refinement"]

#: IPOPT's initial barrier parameter per objective (IpoptOptions.mu_init None): the monotone barrier of ``time``
#: starts near its guess (the time-optimal law along the segment); the adaptive one of the integrals picks its own.
MU_INIT = {"time": 1e-3, "effort": 0.1, "energy": 0.1}
#: Further IPOPT options per objective (``IpoptOptions.extra`` wins over them). ``energy``: the dual step of the
#: equality multipliers is the one that minimises the dual infeasibility (``alpha_for_y``), not the primal step: the
#: slacks of ``|p|`` keep the primal steps short near the optimum, and the multipliers then lag behind (at 100
#: intervals 112 instead of 139 iterations in 1R2T, 162 instead of 266 in 2R1T, the same optimum).
OBJECTIVE_OPTIONS: dict[str, dict[str, Any]] = {"energy": {"alpha_for_y": "min-dual-infeas"}}
#: Largest accepted force (and speed) excess between the nodes, relative to each bound's range: the split's own
#: feasibility tolerance, so that every output sample counts as feasible (the bounds are tightened until then).
VIOLATION_TOL = 1e-9
#: Default Refinement.start_shrink: the bounds' tightening of the first solve, a fraction of their range.
START_SHRINK = 1e-8


def _positive_int(value: object, name: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise InputError(f"{name} must be an integer from {low} to {high}, got {value!r}")
    return int(value)


def _positive_float(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class IpoptOptions:
    """How IPOPT solves the transcription.

    Parameters
    ----------
    tol : float
        IPOPT's relative convergence tolerance (``tol``), default 1e-8.
    max_iter : int
        Iterations allowed per solve (``max_iter``), default 3000.
    print_level : int
        IPOPT's own output on standard output, 0 (none, default) to 12.
    mu_strategy : str or None
        ``monotone`` or ``adaptive``; None (default) picks per objective: monotone for ``time``,
        adaptive (far fewer iterations) for the integral objectives.
    mu_init : float or None
        IPOPT's initial barrier parameter (``mu_init``); None (default) picks per objective
        (:data:`MU_INIT`: 1e-3 for ``time``, whose warm start is close enough to the optimum that
        IPOPT's own default, 0.1, only spends iterations pushing the guess away from it; 0.1 for
        the integrals). 0.1 restores IPOPT's default.
    jit : bool
        Compile the whole NLP (functions and derivatives) to C before solving, on every solve
        (CasADi's jit, needs a C compiler); it then starts from the SX graphs rather than the
        cached compiled node function.
    extra : mapping, optional
        Any further IPOPT options by name (e.g. ``{"linear_solver": "mumps"}``); they win over
        the fields above.
    """

    tol: float = 1e-8
    max_iter: int = 3000
    print_level: int = 0
    mu_strategy: str | None = None
    mu_init: float | None = None
    jit: bool = False
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tol", _positive_float(self.tol, "IpoptOptions.tol"))
        object.__setattr__(self, "max_iter", _positive_int(self.max_iter, "IpoptOptions.max_iter", 1, 10**7))
        object.__setattr__(self, "print_level", _positive_int(self.print_level, "IpoptOptions.print_level", 0, 12))
        if self.mu_strategy not in (None, "monotone", "adaptive"):
            raise InputError(f"IpoptOptions.mu_strategy must be 'monotone', 'adaptive' or None, "
                             f"got {self.mu_strategy!r}")
        if self.mu_init is not None:
            object.__setattr__(self, "mu_init", _positive_float(self.mu_init, "IpoptOptions.mu_init"))
        if not isinstance(self.jit, bool):
            raise InputError(f"IpoptOptions.jit must be True or False, got {self.jit!r}")
        if not isinstance(self.extra, Mapping) or not all(isinstance(k, str) for k in self.extra):
            raise InputError(f"IpoptOptions.extra must map IPOPT option names to values, got {self.extra!r}")
        object.__setattr__(self, "extra", dict(self.extra))

    def __hash__(self) -> int:
        return hash((self.tol, self.max_iter, self.print_level, self.mu_strategy, self.mu_init, self.jit,
                     tuple(sorted((k, repr(v)) for k, v in self.extra.items()))))

    def solver_options(self, objective: str) -> dict[str, Any]:
        """IPOPT's option dictionary for an objective (``time``, ``effort`` or ``energy``)."""
        mu = self.mu_strategy or ("monotone" if objective == "time" else "adaptive")
        opts: dict[str, Any] = {"print_level": self.print_level, "sb": "yes", "max_iter": self.max_iter,
                                "tol": self.tol, "hessian_approximation": "exact", "mu_strategy": mu,
                                "mu_init": MU_INIT[objective] if self.mu_init is None else self.mu_init,
                                **OBJECTIVE_OPTIONS.get(objective, {})}
        opts.update(self.extra)
        return opts


@dataclass(frozen=True, kw_only=True)
class Refinement:
    """How the motion between the nodes is checked after a solve, and the bounds tightened until it holds.

    After each solve every interval is sampled at ``points + 1`` instants (both ends), the forces
    recomputed with the bounded ``exact`` split and the mechanism limits evaluated; an excess
    tightens the bounds (or the limits, at the nodes) and the NLP is solved again, warm.

    Parameters
    ----------
    max_solves : int
        Solves allowed in all (default 6); 1 takes the first solution as it is.
    points : int
        Check points per interval (default 8).
    tolerance : float
        Largest accepted force (or speed) excess between the nodes, relative to each bound's range
        (default 1e-9, the split's own feasibility tolerance).
    start_shrink : float
        The force (and speed) bounds are tightened by this fraction of their range from the first
        solve on (default :data:`START_SHRINK`): IPOPT relaxes every bound by about 1e-8 of its
        size, which alone breaks ``tolerance`` at the nodes and cost a re-solve. 0 solves with the
        bounds as given first.
    """

    max_solves: int = 6
    points: int = 8
    tolerance: float = VIOLATION_TOL
    start_shrink: float = START_SHRINK

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_solves", _positive_int(self.max_solves, "Refinement.max_solves", 1, 100))
        object.__setattr__(self, "points", _positive_int(self.points, "Refinement.points", 1, 1000))
        object.__setattr__(self, "tolerance", _positive_float(self.tolerance, "Refinement.tolerance"))
        ss = self.start_shrink
        if isinstance(ss, bool) or not isinstance(ss, (int, float)) or not (math.isfinite(ss) and 0 <= ss < 0.5):
            raise InputError(f"Refinement.start_shrink must be a fraction from 0 to below 0.5, got {ss!r}")
        object.__setattr__(self, "start_shrink", float(ss))
