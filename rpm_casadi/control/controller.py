"""The API for controllers: one mechanism, one force split, preallocated buffers.

A :class:`ForceController` binds numpy buffers once to the compiled C function
(CasADi's buffer interface, ``Function.buffer()``), so a per-sample call only
copies q, qd, qdd in and runs the C code: about 1 us from Python, instead of tens of
microseconds for an ordinary CasADi Function call.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backend import BoundFunction, export_function
from ..description import OPERATION_MODES
from ..distribution.closed_form import condition_numbers, weighted_gram
from ..distribution.force_split import ForceSplit, SplitLike, as_split
from ..distribution.methods import CLOSED_FORM_METHODS
from ..errors import InputError, SingularityError
from ..mechanism import ForceDistribution, Mechanism, MechanismLike, as_mechanism
from ..model.batch import as_batch

__all__ = ["ForceController", "CONTROLLER_METHODS"]

#: A masked array's mask would be ignored by the copy into the buffers: refused.
_MASKED = np.ma.MaskedArray

#: Method name -> exported C function (without the ``_<mode>`` suffix).
CONTROLLER_METHODS = {m.name: m.export_name for m in CLOSED_FORM_METHODS}


class ForceController:
    """Actuator forces for a controller loop, one sample at a time or in batches.

    Parameters
    ----------
    mech : Mechanism or str
        The mechanism, or an operation mode (``"1R2T"``: q = theta, x, z; ``"2R1T"``:
        q = theta, phi, z) for the paper's parameters (build a :class:`~rpm_casadi.Mechanism`
        for others, and for the backend choice ``compiled=``).
    split : ForceSplit or str, optional
        A closed-form split: ``pinv`` (default), ``exact``, ``max-margin``, ``min-max`` or
        ``zero-reaction``, with its weights (used normalised, :attr:`ForceSplit.w`) and bounds.
    check_limits : bool
        Also check the mechanism's range limits (strokes, ``d4_range``, joint ranges, ``z_min``,
        angles in [-pi, pi]) in every one-sample call (some tens of microseconds more); off,
        only reach and singularity are checked there. The batch call always checks them.

    Attributes
    ----------
    q, qd, qdd : array, shape (3,) [rad, m], [rad/s, m/s], [rad/s^2, m/s^2]
        Input buffers in the mode's coordinates; :meth:`step` reads them (write into
        them to avoid a copy).
    f : array, shape (4,) [N, N, N, N m]
        Output buffer, overwritten by every call: copy it to keep it.
    tau : array, shape (3,) or None
        Generalised forces of the last call (``pinv``, ``zero-reaction``).
    backend : str
        ``"compiled C"`` or ``"SX virtual machine"``.

    Examples
    --------
    >>> ctrl = ForceController("1R2T", ForceSplit("exact", fmin=-3, fmax=3))
    >>> F = ctrl([0.1, 0.0, 0.25], [0, 0, 0], [0, 0, 0])   # (4,) view of ctrl.f
    """

    def __init__(self, mech: MechanismLike = "1R2T", split: SplitLike = None, *, check_limits: bool = False) -> None:
        self._mech = as_mechanism(mech)
        m = self._mech.mode
        if m.name not in OPERATION_MODES:
            raise InputError(f"the controller works in {', '.join(OPERATION_MODES)}, not {m.name}")
        sp: ForceSplit = as_split(split)
        if sp.method not in CONTROLLER_METHODS:
            raise InputError(f"the controller has no method {sp.method!r}; use one of {', '.join(CONTROLLER_METHODS)}")
        self.split, self.mode, self.params = sp, m, self._mech.params
        self.check_limits = bool(check_limits)
        self.w = np.array(sp.w, dtype=float)
        self.fmin, self.fmax = np.array(sp.lower, dtype=float), np.array(sp.upper, dtype=float)
        name = f"{CONTROLLER_METHODS[sp.method]}_{m.slug}"
        self._fn, self.backend = export_function(self.params, name, self._mech.compiled)
        self.q, self.qd, self.qdd = np.zeros(3), np.zeros(3), np.zeros(3)
        self.f = np.zeros(4)
        self._aux = np.zeros(self._fn.size1_out(1))
        args = [self.q, self.qd, self.qdd]
        if self._fn.n_in() >= 4:
            args.append(self.w)
        if self._fn.n_in() == 6:
            args += [self.fmin, self.fmax]
        self._bound = BoundFunction(self._fn, args, [self.f, self._aux])
        self._run = self._bound.run
        self._fview = self.f.data  # a memoryview: indexing it is faster than indexing the array

    @property
    def method(self) -> str:
        """The split's method name."""
        return self.split.method

    @property
    def mechanism(self) -> Mechanism:
        """The :class:`~rpm_casadi.Mechanism` the controller serves."""
        return self._mech

    def __repr__(self) -> str:
        return f"ForceController(mode={self.mode.name!r}, split={str(self.split)!r}, backend={self.backend!r})"

    # -- one sample ---------------------------------------------------------------------
    def __call__(self, q: Sequence[float] | NDArray[np.float64], qd: Sequence[float] | NDArray[np.float64],
                 qdd: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
        """Forces for one sample: q, qd, qdd (3,) -> F (4,) [N, N, N, N m] (a view of :attr:`f`).

        Raises :class:`~rpm_casadi.errors.WorkspaceError` out of reach (and, with
        ``check_limits``, outside the mechanism's limits), :class:`~rpm_casadi.errors.SingularityError`
        where the forces are not finite and :class:`~rpm_casadi.errors.InputError` for input that is
        not 3 finite real numbers each.
        """
        try:
            if len(q) != 3 or len(qd) != 3 or len(qdd) != 3 or _MASKED in (type(q), type(qd), type(qdd)):
                raise ValueError
            self.q[...] = q
            self.qd[...] = qd
            self.qdd[...] = qdd
        except (TypeError, ValueError):
            _bad_input(q, qd, qdd)
        self._run()
        v = self._fview
        if v[0] - v[0] != 0.0 or v[3] - v[3] != 0.0:  # NaN or inf: out of reach or singular (see step)
            self._diagnose()
        if self.check_limits:
            self._mech.check_reach(self.q)
        return self.f

    def step(self) -> NDArray[np.float64]:
        """Forces from the current contents of :attr:`q`, :attr:`qd`, :attr:`qdd` (no copies)."""
        self._run()
        v = self._fview
        # Out of reach every output is NaN; at a singular pose the solve divides by a zero
        # determinant, which makes the forces inf/NaN: two entries checked cover both.
        if v[0] - v[0] != 0.0 or v[3] - v[3] != 0.0:
            self._diagnose()
        if self.check_limits:
            self._mech.check_reach(self.q)
        return self.f

    def _diagnose(self) -> None:
        for name, a in (("q", self.q), ("qd", self.qd), ("qdd", self.qdd)):
            as_batch(a, 3, name)  # raises on NaN / inf input
        self._mech.check_reach(self.q)  # raises WorkspaceError naming the limb and the shortfall
        J = self._mech.jacobian(self.q)
        cond = float(condition_numbers(weighted_gram(J[None], self.w))[0])
        raise SingularityError(f"the forces at q = {self.q.tolist()} are not finite: J^T W^-1 J has "
                               f"condition number {cond:.3g}", condition_number=cond)

    @property
    def feasible(self) -> bool:
        """Whether the last forces were within the bounds (bounded methods; else always True)."""
        return bool(self._aux[0] > 0.5) if self._fn.size1_out(1) == 1 else True

    @property
    def tau(self) -> NDArray[np.float64] | None:
        """Generalised forces of the last call, (3,), for ``pinv`` and ``zero-reaction``."""
        return self._aux if self._fn.size1_out(1) == 3 else None

    # -- batches ------------------------------------------------------------------------
    def batch(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> ForceDistribution:
        """Forces for N samples: q, qd, qdd (N, 3) -> the :class:`ForceDistribution` of
        :meth:`Mechanism.distribute` with this split (F (N, 4) [N, N, N, N m], feasible, s, margin,
        reaction, condition_number (N,); a single sample (3,) drops the leading N).

        Raises :class:`~rpm_casadi.errors.WorkspaceError` naming the first sample out of reach or
        limits and :class:`~rpm_casadi.errors.SingularityError` the first near-singular one.
        """
        return self._mech.distribute(q, qd, qdd, split=self.split)


def _bad_input(q: Any, qd: Any, qdd: Any) -> None:
    """Raise :class:`InputError` naming the first of q, qd, qdd that is not 3 real numbers."""
    for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
        if isinstance(a, np.ma.MaskedArray):
            raise InputError(f"{name} is a masked array; pass plain values (fill or drop the masked entries)")
        try:
            arr = np.asarray(a)
        except Exception:  # noqa: BLE001 - anything numpy cannot read
            raise InputError(f"{name} must have shape (3,), got {type(a).__name__}") from None
        if arr.shape != (3,):
            raise InputError(f"{name} must have shape (3,), got shape {arr.shape}") from None
        if arr.dtype.kind not in "biuf":
            raise InputError(f"{name} must hold 3 real numbers, got {a!r}") from None
    raise InputError("q, qd, qdd must each hold 3 real numbers")
