"""The harness: drives the model under test and compares it with the independent models.

- :mod:`.model_forces`: the model's forces (:meth:`rpm_casadi.mechanism.Mechanism.forces`)
  for each method the verification knows;
- :mod:`.protocol`: the paper's protocol (impose d1-d3 and f4, recover f1-f3), with the
  actuator motion taken from the model;
- :mod:`.simulation`: forward simulation with the model's feedforward forces and a weak PD;
- :mod:`.report`: every check on a motion, with tolerances, for ``rpm-casadi verify``.
"""

from .model_forces import model_forces, zero_reaction_forces
from .protocol import ProtocolResult, actuator_motion, adams_protocol
from .report import Check, MotionReport, check_sim_steps, format_report, verify_motion, verify_motions
from .simulation import SimulationResult, simulate

__all__ = [
    "Check", "MotionReport", "ProtocolResult", "SimulationResult", "actuator_motion", "adams_protocol",
    "check_sim_steps", "format_report", "model_forces", "simulate", "verify_motion", "verify_motions",
    "zero_reaction_forces",
]
