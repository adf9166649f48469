"""The compiled fast core: the generated C, compiled once into a user cache, loaded with casadi.external.

Two libraries, each compiled on first use and kept in the cache folder:

- the **model core** of a parameter set: the exported functions (``rpm_forces_1r2t`` ...)
  and the batch kinematics (``rpm_core_kinematics[4]_<m>``) with the parameters baked in;
- the **split core**, independent of the parameters: every closed-form distribution
  method (``split_<method>``) and the assessment of a given F.

The library's file name carries a hash of the generated C source, the CasADi
version, the compiler (path and version) and its flags, and of nothing else: other
parameters give other C and so another library, while an edit of the package that
leaves the C unchanged (a docstring, a refactoring) finds the library already built.

Generating the C takes a second or two, so a start does not do it each time: a small
index file, named by a cheap fingerprint of what the C is made from (the kind, the
parameters, the graph-building sources of the package, the CasADi version, the
compiler and flags), records the hash of the C it gave. A start reads the index and
loads the library. Only when the fingerprint is new (after an edit of those sources,
say) is the C generated again, and its hash finds the library if the C is unchanged;
the index is then written for the next start. A stale index cannot pick a wrong
library, since any change of the sources changes the fingerprint.

The library is compiled in a temporary ``.build-*`` folder and renamed into place (and
the index written whole), with its SHA-256 and size recorded first in
``<library>.sha256``; a library that does not match them (truncated, patched) is
removed and built again, with one line on stderr, instead of being loaded. One
process builds a library at a time (a file lock per library, see :mod:`.cache`): a
second one waits and loads the first one's result. The first use of the cache in a
process sweeps away the stale temporaries of killed runs. Without a C compiler, with
a cache folder that cannot be written, or with a compiler that fails, the package
falls back to CasADi's SX virtual machine with one line on stderr
(:func:`compiled_library` returns None, never raises).

Environment: ``RPM_CASADI_CACHE`` (the cache folder; default
``$XDG_CACHE_HOME/rpm-casadi`` or ``~/.cache/rpm-casadi``). Whether the compiled core
is used at all is decided in :mod:`rpm_casadi.backend`.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import logging
import os
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca

from ..description.modes import OPERATION_MODES, get_mode
from ..description.parameters import Parameters
from ..distribution.methods import CLOSED_FORM_METHODS
from ..distribution.split import assess_function, method_function
from ..errors import BuildError, SolverError
from ..io.atomic import atomic_write_text
from ..io.cache_folder import sources_digest
from ..model.batch import register_batch_loop
from ..model.dynamics import model_functions
from .build import cflags, compile_shared, compiler_identity, find_compiler
from .cache import BUILD_PREFIX, build_lock, cache_dir, digest_ok, lock_held, sweep, write_digest
from .functions import export_function_names
from .loop import LOOP_SOURCE, BatchLoop
from .source import c_source_of, generate_sources

_LOG = logging.getLogger(__name__)
#: About how long a build of a kind takes [s] (said when it starts); others about 5 s.
_BUILD_SECONDS = {"model": 15, "optimal": 15}
#: The text of ``casadi.__version__`` (which casadi's stub does not declare).
_CASADI_VERSION: str = ca.CasadiMeta.version()

__all__ = ["CompiledLibrary", "cache_dir", "compiled_library", "functions_library", "library_ready",
           "library_building", "model_core", "split_core", "loaded_model_core", "loaded_split_core",
           "core_kinematics_name", "warn_once", "model_core_ready", "split_core_ready", "loaded_count",
           "failure_marker"]

_LOCK = threading.Lock()
#: Keys of the warnings given in this process (each is given once).
_warned: set[str] = set()
#: Cache folders already swept by this process.
_swept: set[str] = set()
#: The libraries loaded in this process (what :func:`loaded_model_core` reports).
_LOADED: dict[object, CompiledLibrary | None] = {}


@dataclass
class CompiledLibrary:
    """A loaded library: its path, whether this process compiled it, and its Functions by name."""

    path: str
    compiled_now: bool
    functions: dict

    def __getitem__(self, name: str) -> ca.Function:
        return self.functions[name]


def core_kinematics_name(mode: str, base: bool) -> str:
    """Name of the compiled batch-kinematics Function of a mode."""
    return f"rpm_core_kinematics{'4' if base else ''}_{get_mode(mode).slug}"


@functools.lru_cache(maxsize=1)
def source_fingerprint() -> str:
    """Hash of the package sources the generated C is built from; names the index only, never a library."""
    return sources_digest(_CASADI_VERSION, ("description", "model", "distribution", "codegen"))


def _hash(*parts: str) -> str:
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:24]


def warn_once(key: str, message: str) -> None:
    """Log ``message`` (one line) as a warning of the package's logger once per process and key."""
    if key in _warned:
        return
    _warned.add(key)
    _LOG.warning("%s", " ".join(message.split()))


def _indexed_library(index: str, folder: str, kind: str) -> str | None:
    """The library an index file names, if both exist; else None."""
    try:
        with open(index, encoding="utf-8") as fh:
            name = fh.read().strip()
    except OSError:
        return None
    path = os.path.join(folder, name)
    ok = name.startswith(f"rpm_{kind}_") and name.endswith(".so") and os.sep not in name
    return path if ok and os.path.exists(path) else None


def _folder() -> str:
    """The cache folder, swept of stale temporaries on its first use in this process."""
    folder = cache_dir()
    if folder not in _swept:
        _swept.add(folder)
        sweep(folder)
    return folder


def _toolchain(cc: str) -> list[str]:
    return [_CASADI_VERSION, compiler_identity(cc), " ".join(cflags())]


def _index_name(kind: str, key_text: str, cc: str) -> str:
    return f"rpm_{kind}_{_hash(kind, key_text, source_fingerprint(), *_toolchain(cc))}"


def library_ready(kind: str, key_text: str) -> bool:
    """Whether the library of ``(kind, key_text)`` is in the cache, whole, for this toolchain.

    Cheap (no C is generated, nothing is compiled, nothing is written): reads the index
    and checks the library's recorded digest. False without a compiler or a cache folder.
    """
    cc = find_compiler()
    if cc is None:
        return False
    try:
        folder = cache_dir(create=False)
        path = _indexed_library(os.path.join(folder, _index_name(kind, key_text, cc) + ".index"), folder, kind)
    except OSError:
        return False
    return path is not None and digest_ok(path)[0]


def library_building(kind: str, key_text: str) -> bool:
    """Whether another process is building the library of ``(kind, key_text)`` now (holds its lock)."""
    cc = find_compiler()
    if cc is None:
        return False
    try:
        return lock_held(cache_dir(create=False), _index_name(kind, key_text, cc))
    except OSError:
        return False


def compiled_library(kind: str, key_text: str, make_source: Callable[[], str],
                     names: list[str]) -> CompiledLibrary | None:
    """Load the library of ``(kind, key_text)`` from the cache, or generate, compile and load it.

    Parameters
    ----------
    kind : str
        A short name (``"model"``, ``"split"``): the file names start with ``rpm_<kind>_``.
    key_text : str
        Everything besides the package's sources and the toolchain that the C depends on
        (the parameters, say): names the index, so that a start need not generate the C.
    make_source : callable
        Returns the C source (called only when the index does not name a whole library).
    names : list of str
        The Functions to load from the library.

    Returns
    -------
    CompiledLibrary or None
        None, after one line on stderr, when it cannot be had: no C compiler, a cache
        folder that cannot be created or written, a compiler that fails or writes no
        (or no valid) library. Never raises OSError or the compiler's errors.
    """
    cc = find_compiler()
    if cc is None:
        warn_once("no-cc", "no C compiler found (set CC or install cc); using CasADi's SX virtual machine, "
                           "which is much slower")
        return None
    try:
        lib = _load_or_build(kind, key_text, make_source, names, cc)
    except (OSError, BuildError, SolverError) as exc:
        _mark_failure(kind, key_text, cc, _reason(exc))
        warn_once(f"fail-{kind}", f"the compiled {kind} core is not available ({_reason(exc)}); "
                                  "using CasADi's SX virtual machine")
        return None
    if lib.compiled_now:
        with contextlib.suppress(OSError):
            os.unlink(os.path.join(os.path.dirname(lib.path), _index_name(kind, key_text, cc) + ".failed"))
    return lib


def functions_library(kind: str, functions: Sequence[ca.Function]) -> CompiledLibrary | None:
    """Compile ``functions`` into one library of the cache (once; later calls load it), None without one.

    The cache path of :func:`compiled_library` (lock, digest, recovery, fallback): the library
    is keyed by the serialized Functions, so any change of their graphs gives another library,
    and holds them under their names (``lib[f.name()]``, with whatever derivative Functions the
    list includes, which :func:`casadi.external` then finds by CasADi's naming).
    """
    h = hashlib.sha256()
    for f in functions:
        h.update(f.serialize().encode())
    return compiled_library(kind, h.hexdigest(), lambda: c_source_of(functions)[0], [f.name() for f in functions])


def _mark_failure(kind: str, key_text: str, cc: str, reason: str) -> None:
    """Record why a build failed (``<lock>.failed``, best effort), for :func:`failure_marker`."""
    with contextlib.suppress(OSError):
        atomic_write_text(os.path.join(cache_dir(create=False), _index_name(kind, key_text, cc) + ".failed"),
                          reason + "\n")


def failure_marker(kind: str, key_text: str) -> str | None:
    """The path of the failure record of ``(kind, key_text)`` if one exists, else None."""
    cc = find_compiler()
    if cc is None:
        return None
    try:
        path = os.path.join(cache_dir(create=False), _index_name(kind, key_text, cc) + ".failed")
    except OSError:
        return None
    return path if os.path.exists(path) else None


def _reason(exc: Exception) -> str:
    """One line saying why a build or load failed."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}: {exc.filename}" if exc.filename else exc.strerror
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def _whole_library(index: str, folder: str, kind: str) -> str | None:
    """The library the index names if it matches its digest; a damaged one is removed with one line."""
    path = _indexed_library(index, folder, kind)
    if path is None:
        return None
    ok, why = digest_ok(path)
    if ok:
        return path
    _LOG.warning("the cached library %s is damaged (%s); removing it and building it again", path, why)
    for p in (path, path + ".sha256"):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(p)
    return None


def _load_or_build(kind: str, key_text: str, make_source: Callable[[], str], names: list[str],
                   cc: str) -> CompiledLibrary:
    folder = _folder()
    lock = _index_name(kind, key_text, cc)
    index = os.path.join(folder, lock + ".index")
    compiled_now = False
    path = _indexed_library(index, folder, kind)
    if path is None or not digest_ok(path)[0]:
        with build_lock(folder, lock):  # one build per library: a second process waits here
            path = _whole_library(index, folder, kind)
            if path is None:
                c_text = make_source()
                path = os.path.join(folder, f"rpm_{kind}_{_hash(c_text, *_toolchain(cc))}.so")
                if not os.path.exists(path) or not digest_ok(path)[0]:
                    _compile(kind, c_text, path, folder, cc, lock)
                    compiled_now = True
                atomic_write_text(index, os.path.basename(path) + "\n")
    try:
        funcs = {n: ca.external(n, path) for n in names}
    except RuntimeError as exc:
        with contextlib.suppress(OSError):
            os.unlink(path)  # not a loadable library: remove it so the next start rebuilds
        raise SolverError(f"could not load the compiled core {path}: {exc}") from exc
    _register_loops(path, funcs)
    return CompiledLibrary(path=path, compiled_now=compiled_now, functions=funcs)


def _register_loops(path: str, funcs: dict) -> None:
    """Batches of the library's Functions through its C loop, where the library has one."""
    try:
        ctypes.CDLL(path).rpm_batch_loop  # noqa: B018 - a library built before the loop existed has none
    except (OSError, AttributeError):
        return
    for name, fn in funcs.items():
        with contextlib.suppress(OSError, AttributeError, ValueError):
            register_batch_loop(fn, BatchLoop(path, name, fn))


def _compile(kind: str, c_text: str, path: str, folder: str, cc: str, lock: str) -> None:
    """Compile ``c_text`` into ``path``: in a temporary folder, digest first, then an atomic rename."""
    _LOG.info("compiling the %s core once into %s (about %d s; later starts reuse it)", kind, folder,
              _BUILD_SECONDS.get(kind, 5))
    with tempfile.TemporaryDirectory(dir=folder, prefix=f"{BUILD_PREFIX}{lock}-") as tmp:
        src = os.path.join(tmp, f"rpm_{kind}.c")
        with open(src, "w") as fh:
            fh.write(c_text)
        out = os.path.join(tmp, os.path.basename(path))
        compile_shared(src, out, cc)
        try:
            with open(out, "rb") as fh:
                magic = fh.read(4)
        except FileNotFoundError:
            raise BuildError(f"the C compiler {cc} reported success but wrote no library") from None
        if magic != b"\x7fELF" and sys.platform.startswith("linux"):
            raise BuildError(f"the C compiler {cc} wrote {out!r}, which is not a shared library")
        # The digest is in place before the library: a reader never meets a library without one.
        write_digest(path, digest_of=out)
        os.replace(out, path)  # atomic: another process sees the old state or the whole file


@functools.lru_cache(maxsize=16)
def _model_core(params: Parameters) -> CompiledLibrary | None:
    names = [core_kinematics_name(m, b) for m in OPERATION_MODES for b in (False, True)]

    def source() -> str:
        extra = []
        for mode in OPERATION_MODES:
            fns = model_functions(params, mode)
            for base in (False, True):
                f = fns["kinematics4" if base else "kinematics"]
                extra.append(ca.Function(core_kinematics_name(mode, base), f.sx_in(), f.call(f.sx_in()),
                                         f.name_in(), f.name_out()))
        return generate_sources(params, OPERATION_MODES, extra=extra)[0] + LOOP_SOURCE

    return compiled_library("model", repr(params), source, export_function_names() + names)


def model_core(params: Parameters) -> CompiledLibrary | None:
    """The compiled model core of ``params`` (compiling it on first use), or None without a compiler."""
    with _LOCK:
        lib = _model_core(params)
        if lib is not None:
            _LOADED[params] = lib
        return lib


def model_core_ready(params: Parameters) -> bool:
    """Whether the model core of ``params`` is loaded here or whole in the cache (loading it would not compile)."""
    return params in _LOADED or library_ready("model", repr(params))


def loaded_count() -> int:
    """How many libraries this process has loaded (changes when one more is loaded; cheap)."""
    return len(_LOADED)


def loaded_model_core(params: Parameters) -> CompiledLibrary | None:
    """The model core of ``params`` if this process has already loaded it, else None (never compiles)."""
    return _LOADED.get(params)


@functools.lru_cache(maxsize=1)
def _split_core() -> CompiledLibrary | None:
    names = [m.graph_name for m in CLOSED_FORM_METHODS] + ["assess"]

    def source() -> str:
        fns = [method_function(m.name, 3) for m in CLOSED_FORM_METHODS] + [assess_function(3)]
        return c_source_of(fns)[0] + LOOP_SOURCE

    return compiled_library("split", "", source, names)


def split_core() -> CompiledLibrary | None:
    """The compiled split core (compiling it on first use), or None without a compiler."""
    with _LOCK:
        lib = _split_core()
        if lib is not None:
            _LOADED["split"] = lib
        return lib


def split_core_ready() -> bool:
    """Whether the split core is loaded here or whole in the cache (loading it would not compile)."""
    return "split" in _LOADED or library_ready("split", "")


def loaded_split_core() -> CompiledLibrary | None:
    """The split core if this process has already loaded it, else None (never compiles)."""
    return _LOADED.get("split")
