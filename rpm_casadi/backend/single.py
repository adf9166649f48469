"""The single-sample fast path: one sample's kinematics and pinv forces on buffers bound once.

:class:`SingleSample` serves :class:`~rpm_casadi.mechanism.Mechanism`'s one-sample calls
(``ik``, ``jacobian``, ``inverse_dynamics``, ``forces`` with ``pinv``, ``fk``): it takes plainly valid
input (3 real numbers per argument as a list, tuple or 1-D array), copies it into the bound
buffers of :func:`~rpm_casadi.backend.select.single_functions`, runs the kinematics and the
screen (:mod:`.screen`: reach, range limits, angle range, finiteness, conditioning, one SX
call) and returns a copy of the result, or None whenever the generic (batched) path must
decide; that path then gives the same result or raises the package's error with its message.
So the fast path never raises for bad input or poses, reads no environment variable and runs
no Python loop.

The reach screen of batches is written once, :func:`within_reach` with
:func:`link3_projection` (numpy or :mod:`math`); the detailed diagnosis (which limb, by how
much) is the model's ``reach`` graph.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from .screen import MIN_PROJECTION, link3_projection, within_reach
from .select import SingleSet, single_functions, single_functions_key

__all__ = ["MIN_PROJECTION", "SingleSample", "link3_projection", "within_reach"]

#: Element types a one-sample list or tuple may hold on the fast path (bool, str, complex, None are not among them).
_PLAIN = frozenset((float, int, np.float64))
#: The fast path leaves a sample whose condition number exceeds cond_max times this to the
#: batched check (so that both paths decide alike near the limit).
_COND_SAFETY = 0.1


def _put(buf: NDArray[np.float64], value: Any) -> bool:
    """Copy ``value`` into ``buf`` (n,) if it plainly is n real numbers (list, tuple, 1-D array); else False.

    Finiteness is the screen's to check.
    """
    if not _plain(value, buf.size):
        return False
    try:
        buf[:] = value
    except OverflowError:  # an int beyond the float range
        return False
    return True


def _plain(value: Any, n: int = 3) -> bool:
    """Whether ``value`` plainly is n real numbers (list, tuple, 1-D array)."""
    t = type(value)
    if t is np.ndarray:
        return bool(value.shape == (n,) and value.dtype.kind in "iuf")
    if (t is list or t is tuple) and len(value) == n:
        for x in value:
            if type(x) not in _PLAIN:
                return False
        return True
    return False


def _put3(b: SingleSet, q: Any, qd: Any, qdd: Any) -> bool:
    """q, qd, qdd into the kinematics' input buffers if each plainly is 3 real numbers; else False."""
    if not (_plain(q) and _plain(qd) and _plain(qdd)):
        return False
    try:
        b.q[:], b.qd[:], b.qdd[:] = q, qd, qdd
    except OverflowError:  # an int beyond the float range
        return False
    return True


class SingleSample:
    """One-sample evaluation of an operation mode on pre-bound buffers (see the module doc).

    Parameters
    ----------
    params : Parameters
    mode : str
        ``"1R2T"`` or ``"2R1T"``.
    compiled : bool or None
        The backend wish (see :func:`~rpm_casadi.backend.select.single_functions`), resolved
        again only when :func:`~rpm_casadi.backend.select.single_functions_key` changes.

    Each method returns a new array, or None: the generic path decides (bad input, a pose out
    of reach or limits, a non-finite result, a condition number near the split's limit).
    """

    def __init__(self, params: Parameters, mode: str, *, compiled: bool | None) -> None:
        self.params, self.mode, self.compiled = params, mode, compiled
        self._key: tuple[int, int] | None = None
        self._set: SingleSet | None = None

    def _bound(self) -> SingleSet:
        key = single_functions_key()
        if key != self._key or self._set is None:
            self._set, self._key = single_functions(self.params, self.mode, self.compiled), key
        return self._set

    def ik(self, q: Any) -> NDArray[np.float64] | None:
        """Actuator values d (4,) [m, m, m, rad] of one pose q (3,), or None."""
        return self._kinematics(0, q)

    def jacobian(self, q: Any) -> NDArray[np.float64] | None:
        """Actuator Jacobian J (4, 3) of one pose, or None."""
        return self._kinematics(1, q)

    def inverse_dynamics(self, q: Any, qd: Any, qdd: Any) -> NDArray[np.float64] | None:
        """Generalised forces tau (3,) of one sample, or None."""
        return self._kinematics(2, q, qd, qdd)

    def _kinematics(self, what: int, q: Any, qd: Any = None, qdd: Any = None) -> NDArray[np.float64] | None:
        """A copy of d, J or tau (``what`` 0, 1, 2: the screen's flag) of one sample, or None."""
        b = self._bound()
        with b.lock:
            if not (_put(b.q, q) if what != 2 else _put3(b, q, qd, qdd)):
                return None
            b.run_kin()
            b.run_screen()
            if b.ok[what] != 1.0:
                return None
            return (b.d, b.J_rows, b.tau)[what].copy()

    def fk(self, d: Any, guess: Any, tol: float) -> NDArray[np.float64] | None:
        """The pose q (3,) [rad, m] of one sample of actuator values d (4,) [m, m, m, rad], or None.

        ``guess`` (3,) or None (the closed-form estimate the general path starts from) starts ``rpm_fk_<m>``;
        the result is returned only when the forward kinematics screen passes with the accepted
        residual ``tol`` (see :func:`~rpm_casadi.backend.screen.fk_screen_function`).
        """
        b = self._bound()
        with b.lock:
            f = b.fk
            if not _put(f.d, d):
                return None
            if guess is None:
                f.run_guess()
            elif not _put(f.q0, guess):
                return None
            f.tol[0] = tol
            f.run_fk()
            b.run_kin()
            f.run_screen()
            if f.ok[0] != 1.0:
                return None
            return b.q.copy()

    def pinv_forces(self, q: Any, qd: Any, qdd: Any, split: Any) -> NDArray[np.float64] | None:
        """pinv forces F (4,) [N, N, N, N m] of one sample with a pinv ForceSplit ``split``, or None.

        The split's normalised weights ``split.w`` and ``split.cond_max`` are used.
        """
        b = self._bound()
        with b.lock:
            if not _put3(b, q, qd, qdd):
                return None
            if split is not b.split_of:  # a ForceSplit is frozen: the same object, the same values
                b.w[:] = split.w
                b.threshold[0] = _COND_SAFETY * split.cond_max
                b.split_of = split
            b.run_kin()
            b.run_screen_forces()
            if b.ok_forces[3] != 1.0:
                return None
            b.run_split()
            v = b.F_view
            s = v[0] + v[1] + v[2] + v[3]
            return b.F.copy() if s - s == 0.0 else None
