"""``mech``: a Mechanism, or a mode name that builds one; the first argument wherever the mechanism matters."""

from __future__ import annotations

from ..description.modes import Mode
from ..description.parameters import Parameters
from ..errors import InputError
from .mechanism import Mechanism

__all__ = ["MechanismLike", "as_mechanism"]

#: A Mechanism, or a mode ("1R2T", "2R1T", or a Mode) from which one is built with ``params=``.
MechanismLike = Mechanism | str | Mode


def as_mechanism(mech: MechanismLike, *, params: Parameters | None = None, compiled: bool | None = None) -> Mechanism:
    """The Mechanism that ``mech`` means.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        A Mechanism is returned as it is (then ``params`` and ``compiled`` must be left out: the
        Mechanism has its own); a mode builds ``Mechanism(mode, params, compiled=compiled)``.
    params : Parameters, optional
        Geometry and inertia for a mode given by name; default the paper's.
    compiled : bool, optional
        The backend for a mode given by name (see :class:`Mechanism`).
    """
    if isinstance(mech, Mechanism):
        if params is not None and params is not mech.params:
            raise InputError("params= goes with a mode name; a Mechanism has its own parameters")
        if compiled is not None and compiled != mech.compiled:
            raise InputError("compiled= goes with a mode name; a Mechanism has its own backend choice")
        return mech
    if isinstance(mech, (str, Mode)):
        return Mechanism(mech, params, compiled=compiled)
    raise InputError(f"expected a Mechanism or a mode name such as '1R2T', got {type(mech).__name__}")
