"""Forward kinematics of a batch on the exported ``rpm_fk_<m>``: the fast path of :meth:`Mechanism.fk`.

Every sample starts where the general path (:func:`~rpm_casadi.model.forward_kinematics`) starts,
runs the fixed Gauss-Newton steps of ``rpm_fk_<m>`` (compiled, or its SX graph), and is screened
(:func:`~rpm_casadi.backend.screen.fk_screen_function`) with the kinematics at the result. The
caller keeps the samples that pass and leaves the others, and every error, to the general path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..model.batch import evaluate
from ..model.forward_kinematics import fk_guess_function
from .screen import fk_screen_function
from .select import forward_kinematics_function, kinematics_function

__all__ = ["fk_batch"]


def fk_batch(params: Parameters, mode: str, D: NDArray[np.float64], *, guess: NDArray[np.float64] | None,
             tol: float, compiled: bool | None) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Poses of N samples of actuator values and which of them the screen accepts.

    Parameters
    ----------
    params : Parameters
    mode : str
        An operation mode.
    D : array, shape (N, 4) [m, m, m, rad]
        Finite actuator values.
    guess : array, shape (1, 3) or (N, 3) [rad, m], or None
        Start poses; None: the closed-form estimate (where it is out of reach the general path, which
        then starts elsewhere, decides).
    tol : float
        Largest accepted residual [m or rad].
    compiled : bool or None
        The backend wish (see :mod:`rpm_casadi.backend.select`).

    Returns
    -------
    Q : array, shape (N, 3) [rad, m]
        The results of ``rpm_fk_<m>`` (meaningful where ``ok``).
    ok : array of bool, shape (N,)
    """
    n = len(D)
    if guess is None:
        Q0 = evaluate(fk_guess_function(params, mode), n, D)[0]
    else:
        Q0 = np.repeat(guess, n, axis=0) if len(guess) == 1 else guess
    Q, res = evaluate(forward_kinematics_function(params, mode, compiled), n, D, Q0)
    zero = np.zeros(3)
    rad, q4, dq, J, _, lim = evaluate(kinematics_function(params, mode, False, compiled), n, Q, zero, zero,
                                      shared=(1, 2))
    ok = evaluate(fk_screen_function(params, mode), n, D, Q0, Q, res, tol, rad, q4, dq, J, lim, shared=(4,))[0]
    return Q, ok == 1.0
