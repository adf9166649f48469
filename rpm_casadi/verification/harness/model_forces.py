"""The project model's forces for each method the verification knows.

Both come from the model under test, :meth:`rpm_casadi.mechanism.Mechanism.forces`:
``pinv`` (Eq. 35) and ``zero-reaction`` (``F = J4^-T tau4`` in the four base
coordinates, :func:`rpm_casadi.mechanism.distribute_state`). The independent models
(:mod:`rpm_casadi.verification.independent`) compute their own forces and are compared against these.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ...description.modes import Mode
from ...description.parameters import Parameters
from ...distribution.closed_form import DEFAULT_COND_MAX
from ...distribution.force_split import ForceSplit
from ...mechanism import Mechanism
from ..independent.multibody import check_method

__all__ = ["model_forces", "zero_reaction_forces"]


def zero_reaction_forces(mode: str | Mode, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *,
                         params: Parameters | None = None) -> np.ndarray:
    """Model forces that leave the reconfigurable joint unloaded, (N, 4) [N, N, N, N m]."""
    return model_forces(mode, q, qd, qdd, method="zero-reaction", params=params)


def model_forces(mode: str | Mode, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, method: str = "pinv",
                 weights: ArrayLike | None = None, params: Parameters | None = None,
                 cond_max: float = DEFAULT_COND_MAX) -> np.ndarray:
    """The project model's forces by ``method`` ("pinv" or "zero-reaction"), (N, 4).

    ``cond_max``: the largest condition number of ``J^T W^-1 J`` accepted.
    """
    check_method(method)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    split = ForceSplit(method, weights=weights, cond_max=cond_max)
    return Mechanism(mode, params).forces(q, np.atleast_2d(qd), np.atleast_2d(qdd), split=split)
