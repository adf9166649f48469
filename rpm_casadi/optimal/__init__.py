"""Optimal motions between poses and through the mode switch (CasADi Opti + IPOPT).

The optimiser chooses the path and its timing within the actuator bounds and the
workspace, with the exact redundant-actuation condition (forces as decision variables,
``J^T F = tau``, ``fmin <= F <= fmax``). :class:`OptimalProblem` sets up the transcription
(:mod:`.problem`) and lets a user add constraints and costs; its ``solve()`` solves it, checks
the forces between the nodes and returns an :class:`OptimalMotion` (a Scenario of
:class:`OptimalPhase`). :func:`optimize` is build and solve.
"""

from .objectives import OBJECTIVES, check_objective
from .options import VIOLATION_TOL, IpoptOptions, Refinement
from .problem import PhaseSpec, PhaseVariables, Transcription, WarmStart, node_function
from .result import OptimalMotion, OptimalPhase
from .solve import DEFAULT_INTERVALS, DEFAULT_MARGIN, OptimalProblem, optimize
from .switch import PAPER_SWITCH, check_switch, is_switch, switch_poses, switch_q4

__all__ = [
    "DEFAULT_INTERVALS", "DEFAULT_MARGIN", "IpoptOptions", "OBJECTIVES", "OptimalMotion", "OptimalPhase",
    "OptimalProblem", "PAPER_SWITCH", "PhaseSpec", "PhaseVariables", "Refinement", "Transcription", "VIOLATION_TOL",
    "WarmStart", "check_objective", "check_switch", "is_switch", "node_function", "optimize", "switch_poses",
    "switch_q4",
]
