"""The one place that chooses between the compiled C core and the SX virtual machine.

Every Function a batch or a controller evaluates comes from here:
:func:`kinematics_function` (the batch kinematics of :class:`~rpm_casadi.mechanism.Mechanism`),
:func:`split_function` (the closed-form distribution methods) and :func:`export_function`
(the exported per-sample functions the controller binds). Each takes ``compiled``: True
or False asks for one backend, None follows :func:`compile_enabled`. The compiled
libraries (:mod:`rpm_casadi.codegen.core`) are built on first use; without a C compiler
the SX graphs are used and a warning is given once.

A one-shot command (a CLI run) asks :func:`one_shot_compiled` instead: the compiled
core when it is already built, else the SX virtual machine while the core is built in
a detached process for the next run (see :mod:`rpm_casadi.codegen.background`), unless
the run is large enough for compiling now to pay for itself.

Environment: ``RPM_CASADI_COMPILE=0`` (never compile; always the SX virtual machine);
``RPM_CASADI_BACKGROUND_BUILD=0`` (no detached build: a one-shot command that finds no
compiled core compiles it in the foreground and waits, as a batch of the API does).
"""

from __future__ import annotations

import functools
import logging
import os

import casadi as ca
import numpy as np

from ..codegen.background import background_failure, start_background_build
from ..codegen.core import (
    core_kinematics_name,
    loaded_count,
    loaded_model_core,
    loaded_split_core,
    model_core,
    model_core_ready,
    split_core,
    split_core_ready,
)
from ..codegen.functions import export_functions, fk_function
from ..description.modes import OPERATION_MODES, get_mode
from ..description.parameters import Parameters
from ..distribution.split import assess_function, method_function
from ..model.dynamics import model_functions, symbolic_model
from ..model.forward_kinematics import fk_guess_function
from .bound import BoundFunction
from .screen import fk_screen_function, screen_function

__all__ = ["compile_enabled", "set_compile", "wants_compiled", "compiled_loaded", "kinematics_function",
           "split_function", "export_function", "forward_kinematics_function",
           "single_functions", "single_functions_key", "SingleSet", "FkSet", "one_shot_compiled",
           "FOREGROUND_SAMPLES"]

#: Samples from which a one-shot command compiles in the foreground: compiling both cores takes
#: about 20 s and saves some 10 us a sample (SX virtual machine against compiled C), so only
#: runs of a couple of million samples or more get back the wait.
FOREGROUND_SAMPLES = 2_000_000
_announced: list[bool] = []
_LOG = logging.getLogger(__name__)

_override: bool | None = None
#: How often :func:`set_compile` was called (part of :func:`single_functions_key`).
_settings: list[int] = [0]


def set_compile(enabled: bool | None) -> None:
    """Force the compiled core on (True) or off (False); None returns to the environment's choice."""
    global _override
    _override = enabled
    _settings[0] += 1


def compile_enabled() -> bool:
    """Whether the compiled core is used by default: :func:`set_compile`, else ``RPM_CASADI_COMPILE`` (default on)."""
    if _override is not None:
        return _override
    return os.environ.get("RPM_CASADI_COMPILE", "1").strip().lower() not in ("0", "false", "no", "off")


def wants_compiled(compiled: bool | None) -> bool:
    """``compiled`` if given, else :func:`compile_enabled`."""
    return compile_enabled() if compiled is None else bool(compiled)


def compiled_loaded(params: Parameters, mode: str, compiled: bool | None = None) -> bool:
    """Whether batches of ``mode`` run on compiled code now: wanted, and the library already loaded here.

    Never compiles or loads anything (see :func:`kinematics_function` for that).
    """
    return (get_mode(mode).name in OPERATION_MODES and wants_compiled(compiled)
            and loaded_model_core(params) is not None)


def kinematics_function(params: Parameters, mode: str, base: bool, compiled: bool | None = None) -> ca.Function:
    """The batch kinematics ``(q, qd, qdd) -> (radicands, q4, d, J, tau[, J4, tau4, grad_g])`` of a mode.

    Compiled (built on first use) when wanted and a C compiler exists; for 4DOF always SX.
    """
    name = get_mode(mode).name
    sx = model_functions(params, name)["kinematics4" if base else "kinematics"]
    if name not in OPERATION_MODES or not wants_compiled(compiled):
        return sx
    core = model_core(params)
    return sx if core is None else core[core_kinematics_name(name, base)]


def forward_kinematics_function(params: Parameters, mode: str, compiled: bool | None = None) -> ca.Function:
    """The exported forward kinematics ``rpm_fk_<m>`` of an operation mode, ``(d, q0) -> (q, residual)``.

    Compiled (built on first use) when wanted and a C compiler exists; else its SX graph, alone
    (not the whole exported set, which takes far longer to build).
    """
    name = get_mode(mode).name
    if wants_compiled(compiled):
        core = model_core(params)
        if core is not None:
            return core[f"rpm_fk_{get_mode(name).slug}"]
    return _fk_sx(params, name)


@functools.lru_cache(maxsize=32)
def _fk_sx(params: Parameters, mode: str) -> ca.Function:
    return fk_function(symbolic_model(params, mode))


def split_function(method: str, n: int, compiled: bool | None = None) -> ca.Function:
    """The graph of a closed-form method (or ``"assess"``) for n coordinates; compiled for n = 3 when wanted."""
    sx = method_function(method, n) if method != "assess" else assess_function(n)
    if n != 3 or not wants_compiled(compiled):
        return sx
    core = split_core()
    return sx if core is None else core[sx.name()]


def export_function(params: Parameters, name: str, compiled: bool | None = None) -> tuple[ca.Function, str]:
    """An exported function by its C name (e.g. ``rpm_forces_1r2t``) and the backend's name.

    Returns
    -------
    fn : casadi.Function
    backend : str
        ``"compiled C"`` or ``"SX virtual machine"``.
    """
    if wants_compiled(compiled):
        core = model_core(params)
        if core is not None:
            return core[name], "compiled C"
    return next(f for f in export_functions(params) if f.name() == name), "SX virtual machine"


def cores_state(params: Parameters) -> str:
    """Where the two compiled cores of ``params`` are: ``"loaded"`` in this process, ``"cached"``
    whole in the cache (loading them would not compile), or ``"missing"``. Never loads anything."""
    if loaded_model_core(params) is not None and loaded_split_core() is not None:
        return "loaded"
    return "cached" if (model_core_ready(params) and split_core_ready()) else "missing"


def load_cores(params: Parameters) -> None:
    """Load both compiled cores of ``params`` now, compiling what the cache lacks (a core that
    cannot be built falls back to SX later, as usual)."""
    model_core(params)
    split_core()


#: Parameter sets whose model core was found neither loaded nor in the cache (single calls then use SX).
_NOT_READY: set = set()


def _ready_without_compiling(params: Parameters) -> bool:
    """Whether both compiled cores can be had for ``params`` without compiling (loading them if needed)."""
    if loaded_model_core(params) is not None and loaded_split_core() is not None:
        return True
    if params in _NOT_READY:
        return False
    if model_core_ready(params) and split_core_ready():
        return model_core(params) is not None and split_core() is not None
    _NOT_READY.add(params)
    return False


def single_functions_key() -> tuple[int, int]:
    """What :func:`single_functions` depends on besides its arguments: changes when its answer may.

    The number of compiled libraries loaded in this process and of :func:`set_compile` calls:
    two integers, no environment read (``RPM_CASADI_COMPILE`` is read again when the key changes).
    """
    return loaded_count(), _settings[0]


def single_functions(params: Parameters, mode: str, compiled: bool | None = None) -> SingleSet:
    """The bound one-sample Functions of an operation mode: kinematics, pinv split and screen.

    Compiled when wanted and the compiled cores are loaded or whole in the cache; never
    compiles (the SX graphs until a batch, :meth:`Mechanism.load_compiled` or an earlier run
    has built them). The set of one mode and backend is shared and has one lock
    (:attr:`SingleSet.lock`): hold it from writing the inputs to reading the outputs.
    """
    return _bound_set(params, get_mode(mode).name, wants_compiled(compiled) and _ready_without_compiling(params))


class SingleSet:
    """The bound Functions of the one-sample path of one mode and backend, and their shared buffers.

    ``kin`` (q, qd, qdd) -> (radicands, q4, d, J, tau, limits); ``split`` the pinv split, whose
    J and tau inputs are the kinematics' J and tau outputs (run the kinematics first), w
    ones, fmin and fmax unbounded; ``screen`` (:func:`~rpm_casadi.backend.screen.screen_function`)
    reads the kinematics' inputs and outputs and writes :attr:`ok`; ``screen_forces`` (the
    same with the condition test) also reads the split's w and :attr:`threshold` and writes
    :attr:`ok_forces`. No buffer is copied between them.

    Attributes
    ----------
    q, qd, qdd : array, shape (3,)
        The kinematics' input buffers.
    d, tau : array, shape (4,), (3,)
        Output buffers of the kinematics; ``J_rows`` the (4, 3) view of J.
    w, threshold : array, shape (4,), (1,)
        The split's normalised weights and the screen's condition-number threshold, last
        written for :attr:`split_of` (a ForceSplit, or None).
    ok, ok_forces : memoryview
        The screens' flags (ik, jacobian, inverse_dynamics[, forces]; 1.0 = accepted).
    F, F_view : array, shape (4,), and its memoryview
        The split's forces.
    """

    def __init__(self, params: Parameters, mode: str, compiled: bool) -> None:
        kin = BoundFunction(kinematics_function(params, mode, False, compiled))
        fn = split_function("pinv", 3, compiled)
        ins = [kin.outputs[3], kin.outputs[4]] + [np.zeros(fn.nnz_in(i)) for i in range(2, fn.n_in())]
        split = BoundFunction(fn, ins)
        split.inputs[2][:] = 1.0  # w
        split.inputs[3][:] = -np.inf  # fmin, fmax: unbounded
        split.inputs[4][:] = np.inf
        self.threshold = np.zeros(1)
        screen = BoundFunction(screen_function(params, mode), [*kin.inputs, *kin.outputs[:2], *kin.outputs[3:6]])
        forces = BoundFunction(screen_function(params, mode, condition=True),
                               [*screen.inputs, split.inputs[2], self.threshold])
        self.kin, self.split, self.screen, self.screen_forces = kin, split, screen, forces
        self.run_kin, self.run_split = kin.run, split.run
        self.run_screen, self.run_screen_forces = screen.run, forces.run
        self.q: np.ndarray = kin.inputs[0]
        self.qd: np.ndarray = kin.inputs[1]
        self.qdd: np.ndarray = kin.inputs[2]
        self.d, self.tau = kin.outputs[2], kin.outputs[4]
        self.J_rows = kin.outputs[3].reshape(3, 4).T  # a view: J (4, 3) of the column-major buffer
        self.w = split.inputs[2]
        self.F = split.outputs[0]
        self.F_view = self.F.data
        self.ok = screen.outputs[0].data  # indexing a memoryview gives a float, cheaper than the array's
        self.ok_forces = forces.outputs[0].data
        self.split_of: object = None
        self.lock = kin.lock
        split.lock = screen.lock = forces.lock = kin.lock  # one lock for the set
        self.params, self.mode, self.compiled = params, mode, compiled
        self._fk: FkSet | None = None

    @property
    def fk(self) -> FkSet:
        """The forward kinematics on this set's kinematics buffers (built on first use; hold :attr:`lock`)."""
        if self._fk is None:
            self._fk = FkSet(self)
        return self._fk


class FkSet:
    """The bound Functions of one-sample forward kinematics, on the buffers of a :class:`SingleSet`.

    In the order they run: ``guess`` (:func:`~rpm_casadi.model.forward_kinematics.fk_guess_function`)
    writes the start :attr:`q0` from :attr:`d` (unless the caller's guess is written there); ``fk``
    (:func:`forward_kinematics_function`, compiled when the set is) writes its result into the set's
    kinematics input ``q``; then the set's kinematics at q; ``screen``
    (:func:`~rpm_casadi.backend.screen.fk_screen_function`) writes :attr:`ok`. Each has its ``run_<name>``.

    Attributes
    ----------
    d, q0, tol : array, shape (4,), (3,), (1,)
        The measured actuator values, the start pose and the accepted residual.
    ok : memoryview
        The screen's flag (1.0 = the result in the set's ``q`` is accepted).
    """

    def __init__(self, s: SingleSet) -> None:
        guess = BoundFunction(fk_guess_function(s.params, s.mode))
        self.d, self.q0 = guess.inputs[0], guess.outputs[0]
        fk = BoundFunction(forward_kinematics_function(s.params, s.mode, s.compiled), [self.d, self.q0],
                           [s.q, np.zeros(1)])
        self.tol = np.zeros(1)
        k = s.kin.outputs  # radicands, q4, d, J, tau, limits
        screen = BoundFunction(fk_screen_function(s.params, s.mode),
                               [self.d, self.q0, s.q, fk.outputs[1], self.tol, k[0], k[1], k[2], k[3], k[5]])
        self.bound = (guess, fk, screen)  # kept: they own the buffers' bindings
        self.fk = fk
        self.run_guess, self.run_fk, self.run_screen = guess.run, fk.run, screen.run
        self.ok = screen.outputs[0].data


@functools.lru_cache(maxsize=64)
def _bound_set(params: Parameters, mode: str, compiled: bool) -> SingleSet:
    return SingleSet(params, mode, compiled)


def background_build_enabled() -> bool:
    """Whether a one-shot command may build the compiled core in a detached process.

    ``RPM_CASADI_BACKGROUND_BUILD`` (default on).
    """
    return os.environ.get("RPM_CASADI_BACKGROUND_BUILD", "1").strip().lower() not in ("0", "false", "no", "off")


def one_shot_compiled(params: Parameters, samples: int, compiled: bool | None = None) -> bool:
    """The ``compiled`` choice for a one-shot command of about ``samples`` samples.

    True when the compiled core is wanted and either built already (it is loaded now),
    or the run has :data:`FOREGROUND_SAMPLES` or more, or the background build is off
    (then it compiles now). Otherwise False: the run uses the SX virtual machine, a
    detached process builds the cores for the next run, and one line on stderr says so.
    """
    if not wants_compiled(compiled):
        return False
    if _ready_without_compiling(params) or samples >= FOREGROUND_SAMPLES or not background_build_enabled():
        return True
    if not _announced:
        _announced.append(True)
        failed = background_failure(params)
        if failed is not None:
            msg = (f"the compiled core could not be built ({failed}); using CasADi's SX virtual machine "
                   "(--no-compile or RPM_CASADI_COMPILE=0 skips the attempt)")
        elif (why := start_background_build(params)) is None:
            msg = ("running on CasADi's SX virtual machine; the compiled C core is being built in the background "
                   "for later runs (RPM_CASADI_BACKGROUND_BUILD=0: compile now and wait instead)")
        else:
            msg = f"{why}; using CasADi's SX virtual machine"
        _LOG.warning("%s", msg)
    return False
