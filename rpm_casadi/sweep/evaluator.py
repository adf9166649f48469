"""One design at a time on the parametric core: a Mechanism whose graphs take the parameters as input.

:class:`SweepCore` holds the parametric Functions of a process (compiled once into the
cache and loaded, or the SX graphs when the compiled core is not wanted or there is
no C compiler; the fallback is announced once). :class:`ParametricMechanism` is a
:class:`~rpm_casadi.mechanism.Mechanism` of one parameter set on those Functions, so
everything that takes a Mechanism (:func:`~rpm_casadi.time_optimal`,
:func:`~rpm_casadi.distribute_state` on its :meth:`state`) runs unchanged, and a new
design costs no graph building, no compilation and no new mapped Function.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from ..analysis.indices import dme_function_of
from ..backend import compiled_functions, wants_compiled
from ..codegen.parametric import parametric_kinematics_functions, pcore_name
from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..description.parameters import Parameters
from ..errors import InputError
from ..mechanism import Mechanism
from ..model.batch import FixedInputFunction
from ..model.parametric import parameter_vector, parametric_functions, parametric_model

__all__ = ["ParametricMechanism", "SweepCore", "sweep_core", "sweep_functions"]


@functools.lru_cache(maxsize=1)
def sweep_functions() -> tuple[ca.Function, ...]:
    """The parametric Functions a sweep evaluates: batch kinematics and manipulability graphs per mode."""
    dme = []
    for mode in OPERATION_MODES:
        f = dme_function_of(parametric_model(mode), ("R", "T"))
        dme.append(ca.Function(pcore_name("dme", mode), f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out()))
    return parametric_kinematics_functions() + tuple(dme)


@dataclass
class SweepCore:
    """The parametric Functions of this process by name, and whether they are compiled C."""

    functions: dict[str, ca.Function]
    compiled: bool
    path: str | None = None

    def kinematics(self, mode: str, base: bool) -> ca.Function:
        return self.functions[pcore_name("kinematics4" if base else "kinematics", mode)]

    def dme(self, mode: str) -> ca.Function:
        return self.functions[pcore_name("dme", mode)]


@functools.lru_cache(maxsize=2)
def sweep_core(compiled: bool) -> SweepCore:
    """The sweep core of this process (built, compiled or loaded once): compiled if asked and possible."""
    fns = sweep_functions()
    if compiled:
        lib = compiled_functions("sweep", fns, compiled=True)
        if lib is not None:
            return SweepCore(dict(lib.functions), True, lib.path)
    return SweepCore({f.name(): f for f in fns}, False)


class ParametricMechanism(Mechanism):
    """A :class:`Mechanism` of ``params`` evaluated on the parametric core (same methods, same results).

    Parameters
    ----------
    mode : str or Mode
        ``1R2T`` or ``2R1T``.
    params : Parameters
    compiled : bool, optional
        Use the compiled parametric core (and the compiled split core); default as
        :class:`Mechanism` (on unless ``RPM_CASADI_COMPILE=0``).
    """

    def __init__(self, mode: str | Mode, params: Parameters, *, compiled: bool | None = None) -> None:
        self.mode = get_mode(mode)
        if self.mode.name not in OPERATION_MODES:
            raise InputError(f"the parametric core has the operation modes {', '.join(OPERATION_MODES)}, "
                             f"not {self.mode.name}")
        if not isinstance(params, Parameters):
            raise InputError(f"params must be a Parameters object, got {type(params).__name__}")
        self.compiled = compiled
        self.params = params
        self.core = sweep_core(wants_compiled(compiled))
        self.p = parameter_vector(params)
        # FixedInputFunction stands in for a Function wherever Mechanism evaluates one (model.batch.evaluate).
        self._fn = {k: FixedInputFunction(f, self.p)  # type: ignore[misc]
                    for k, f in parametric_functions(self.mode.name).items()}
        # No one-sample fast path: its bound buffers belong to the baked core of one parameter set.
        self._fast = None

    def __repr__(self) -> str:
        return f"ParametricMechanism(mode={self.mode.name!r})"

    def uses_compiled(self) -> bool:
        return self.core.compiled

    def load_compiled(self) -> bool:
        return self.core.compiled

    def _batch_function(self, base: bool) -> FixedInputFunction:
        return FixedInputFunction(self.core.kinematics(self.mode.name, base), self.p)

    def dme_function(self) -> FixedInputFunction:
        """The manipulability graphs of :func:`~rpm_casadi.analysis.dme_function` (parts R, T) for these parameters."""
        return FixedInputFunction(self.core.dme(self.mode.name), self.p)
