"""The single-sample fast path: one sample's kinematics and pinv forces on buffers bound once.

:class:`SingleSample` serves :class:`~rpm_casadi.mechanism.Mechanism`'s one-sample calls
(``ik``, ``jacobian``, ``inverse_dynamics``, ``forces`` with ``pinv``): it takes plainly valid
input (3 finite reals per argument), runs the bound kinematics (and split) Functions of
:func:`~rpm_casadi.backend.select.single_functions` and returns plain results, or None whenever
the generic (batched) path must decide; that path then gives the same result or raises the
package's error with its message. So the fast path never raises for bad input or poses.

The reach screen is written once, :func:`within_reach`, for numpy batches and plain floats
alike (``xp`` is numpy or :mod:`math`); the batch path of :meth:`Mechanism.state` and this path
both use it. The detailed diagnosis (which limb, by how much) is the model's ``reach`` graph.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..description.parameters import Parameters
from ..description.workspace import limit_bounds
from .bound import BoundFunction
from .select import single_functions, single_functions_key

__all__ = ["MIN_PROJECTION", "SingleSample", "link3_projection", "within_reach"]

#: Shortest accepted projection of link 3 on the x-z plane [m]; below it d4 is undefined.
MIN_PROJECTION = 1e-12

#: Element types a one-sample input may hold on the fast path (bool, str, complex, None are not among them).
_PLAIN = (float, int, np.float64)
#: The fast path leaves a sample whose estimated condition number exceeds cond_max times this to the
#: batched check (so that both paths decide alike near the limit).
_COND_SAFETY = 0.1


def link3_projection(q4: Any, *, a: float, xp: ModuleType = np) -> Any:
    """Length of link 3's projection on the x-z plane [m]: |(B3x, B3z)| with B3 = o' + R (0, a, 0).

    ``q4`` is (theta, phi, x, z) [rad, rad, m, m]: four arrays of N samples (e.g. ``q4.T`` of an
    (N, 4) array) with ``xp = numpy``, or four floats with ``xp = math``; ``a`` [m] the platform's
    attachment radius. R = Ry(theta) Rx(phi) as in :mod:`rpm_casadi.model.kinematics`.
    """
    theta, phi, x, z = q4
    s = a * xp.sin(phi)
    return xp.hypot(x + s * xp.sin(theta), z + s * xp.cos(theta))


def within_reach(min_radicand: float, min_projection: float) -> bool:
    """The reach screen: every limb's radicand (Eq. 6) non-negative and link 3 not along y.

    ``min_radicand`` is the smallest radicand of the samples, ``min_projection`` the shortest
    :func:`link3_projection`. NaN fails.
    """
    return bool(min_radicand >= 0 and min_projection >= MIN_PROJECTION)


def _plain(value: Any, n: int) -> list[float] | None:
    """``value`` as a list of n finite real numbers if it plainly is one (list, tuple, 1-D array), else None."""
    t = type(value)
    if t is np.ndarray:
        if value.shape != (n,) or value.dtype.kind not in "iuf":
            return None
        value = value.tolist()
    elif t is not list and t is not tuple or len(value) != n:
        return None
    for x in value:
        if type(x) not in _PLAIN or x - x != 0:  # a NaN or an infinity gives x - x != 0
            return None
    return list(value)


def _sym3_condition(g00: float, g01: float, g02: float, g11: float, g12: float, g22: float) -> float:
    """2-norm condition number of a symmetric 3x3 matrix by its closed-form eigenvalues (inf if not PD)."""
    p1 = g01 * g01 + g02 * g02 + g12 * g12
    q = (g00 + g11 + g22) / 3.0
    a, b, c = g00 - q, g11 - q, g22 - q
    p = math.sqrt((a * a + b * b + c * c + 2.0 * p1) / 6.0)
    if p == 0.0:
        return 1.0 if q > 0 else math.inf
    det = a * (b * c - g12 * g12) - g01 * (g01 * c - g12 * g02) + g02 * (g01 * g12 - b * g02)
    r = max(-1.0, min(1.0, det / (2.0 * p * p * p)))
    phi = math.acos(r) / 3.0
    hi, lo = q + 2.0 * p * math.cos(phi), q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return hi / lo if lo > 0 else math.inf


def _finite(values: Sequence[float]) -> bool:
    s = sum(values)  # inf - inf or NaN anywhere gives NaN; an inf stays inf
    return s - s == 0


class SingleSample:
    """One-sample evaluation of an operation mode on pre-bound buffers (see the module doc).

    Parameters
    ----------
    params : Parameters
    mode : str
        ``"1R2T"`` or ``"2R1T"``.
    compiled : bool or None
        The backend wish (see :func:`~rpm_casadi.backend.select.single_functions`).
    angles : sequence of int
        Indices of the angle coordinates of q, which must lie in [-pi, pi] (no wrapping).
    """

    def __init__(self, params: Parameters, mode: str, *, compiled: bool | None, angles: Sequence[int]) -> None:
        self.params, self.mode, self.compiled = params, mode, compiled
        self._angles = tuple(angles)
        lo, hi = limit_bounds(params)
        self._lo: list[float] = lo.tolist()
        self._hi: list[float] = hi.tolist()
        self._key: tuple[bool, int] | None = None
        self._pair: tuple[BoundFunction, ...] = ()

    def _functions(self) -> tuple[BoundFunction, ...]:
        key = single_functions_key(self.compiled)
        if key != self._key:
            self._pair, self._key = single_functions(self.params, self.mode, self.compiled), key
        return self._pair

    def _accepted(self, q: list[float], out: list[NDArray[np.float64]], J: list[float] | None,
                  tau: list[float] | None) -> bool:
        """Reach, range limits and angle range of one evaluated sample (and J, tau finite where given)."""
        rad, q4, lim = out[0].tolist(), out[1].tolist(), out[5].tolist()
        if not within_reach(min(rad), link3_projection(q4, a=self.params.a, xp=math)):
            return False
        if (J is not None and not _finite(J)) or (tau is not None and not _finite(tau)):
            return False
        if any(not -math.pi <= q[i] <= math.pi for i in self._angles):
            return False
        lo, hi = self._lo, self._hi
        if not lim[0] > lo[0]:  # strict: z > z_min
            return False
        return all(a <= v <= b for a, v, b in zip(lo[1:], lim[1:], hi[1:], strict=True))

    def kinematics(self, q: Any, qd: Any = None, qdd: Any = None, *,
                   what: str) -> tuple[list[float], list[float], list[float]] | None:
        """(d (4,), J (12, column-major), tau (3,)) as lists for one sample, or None (generic path decides).

        ``what``: ``"ik"`` and ``"jacobian"`` (q only) or ``"dynamics"`` (q, qd, qdd).
        """
        vals = [_plain(q, 3)] + ([_plain(qd, 3), _plain(qdd, 3)] if what == "dynamics" else [])
        if any(v is None for v in vals):
            return None
        kin = self._functions()[0]
        with kin.lock:
            for buf, v in zip(kin.inputs, vals, strict=False):
                buf[:] = v
            kin.run()
            out = kin.outputs
            d, J, tau = out[2].tolist(), out[3].tolist(), out[4].tolist()
            ok = self._accepted(vals[0], out, J if what != "ik" else None,  # type: ignore[arg-type]
                                tau if what == "dynamics" else None)
        return (d, J, tau) if ok else None

    def pinv_forces(self, q: Any, qd: Any, qdd: Any, *, w: NDArray[np.float64],
                    cond_max: float) -> NDArray[np.float64] | None:
        """pinv forces (4,) of one sample with normalised weights ``w`` (4,), or None (generic path decides)."""
        vals = _plain(q, 3), _plain(qd, 3), _plain(qdd, 3)
        if vals[0] is None or vals[1] is None or vals[2] is None:
            return None
        v0, v1, v2, v3 = (1.0 / x for x in w.tolist())
        kin, split = self._functions()
        with kin.lock:
            ins = kin.inputs
            ins[0][:], ins[1][:], ins[2][:] = vals
            kin.run()
            out = kin.outputs
            J = out[3].tolist()
            if not self._accepted(vals[0], out, J, out[4].tolist()):
                return None
            a0, a1, a2, a3, b0, b1, b2, b3, c0, c1, c2, c3 = J  # the columns of J (4, 3)
            cond = _sym3_condition(
                v0 * a0 * a0 + v1 * a1 * a1 + v2 * a2 * a2 + v3 * a3 * a3,
                v0 * a0 * b0 + v1 * a1 * b1 + v2 * a2 * b2 + v3 * a3 * b3,
                v0 * a0 * c0 + v1 * a1 * c1 + v2 * a2 * c2 + v3 * a3 * c3,
                v0 * b0 * b0 + v1 * b1 * b1 + v2 * b2 * b2 + v3 * b3 * b3,
                v0 * b0 * c0 + v1 * b1 * c1 + v2 * b2 * c2 + v3 * b3 * c3,
                v0 * c0 * c0 + v1 * c1 * c1 + v2 * c2 * c2 + v3 * c3 * c3)
            if not cond <= _COND_SAFETY * cond_max:
                return None
            split.inputs[2][:] = w  # J and tau are the kinematics' outputs; fmin, fmax unbounded
            split.run()
            F = split.outputs[0].copy()
        return F if _finite(F.tolist()) else None
