"""The project model's forces for each method the verification knows.

``pinv`` is :meth:`rpm_casadi.model.Mechanism.forces`. ``zero-reaction`` is, for now,
computed here: ``F = J4^-T tau4`` in the four coordinates q4 with the motion mapped by
the chain rule (``Mechanism("4DOF")``). TEMPORARY: when
``rpm_casadi.distribution.distribute(..., method="zero-reaction")`` lands (issue 3),
:func:`zero_reaction_forces` becomes that one call.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .motion import mode_motion
from .multibody import check_method

__all__ = ["model_forces", "zero_reaction_forces"]


def zero_reaction_forces(mode, q, qd, qdd, *, params=None) -> np.ndarray:
    """Model forces that leave the reconfigurable joint unloaded, (N, 4) [N, N, N, N m].

    TEMPORARY helper (see the module docstring): swap for
    ``distribute(J, tau, method="zero-reaction")`` once issue 3 is merged.
    """
    from ..model.mechanism import Mechanism

    mm = mode_motion(mode, q, qd, qdd)
    m4 = Mechanism("4DOF", params)
    J4 = m4.jacobian(mm.q4)
    tau4 = m4.inverse_dynamics(mm.q4, mm.q4d, mm.q4dd)
    return np.linalg.solve(np.transpose(J4, (0, 2, 1)), tau4[:, :, None])[:, :, 0]


def model_forces(mode, q, qd, qdd, *, method: str = "pinv", weights=None, params=None) -> np.ndarray:
    """The project model's forces by ``method`` ("pinv" or "zero-reaction"), (N, 4)."""
    from ..model.mechanism import Mechanism

    check_method(method)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if method == "pinv":
        return Mechanism(mode, params).forces(q, np.atleast_2d(qd), np.atleast_2d(qdd), weights=weights)
    return zero_reaction_forces(mode, q, qd, qdd, params=params)
