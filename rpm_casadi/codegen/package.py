"""The self-contained C package written by ``rpm-casadi codegen``.

:func:`write_package` writes into one folder:

==================  ==================================================================
``rpm_casadi_gen.c``  the generated functions (CasADi CodeGenerator, parameters baked in)
``rpm_casadi_gen.h``  their declarations, under a comment block stating the parameters
``CMakeLists.txt``    static library target ``rpm_casadi_gen``, shared ``rpm_casadi_gen_shared``, ``example``
``Makefile``          ``all`` (``librpm_casadi_gen.a``, ``librpm_casadi_gen.so``, ``example``), ``run``, ``clean``
``example.c``         ``rpm_forces_1r2t`` along the paper's 1R2T motion, with NaN checks; one tracking step
``README.md``         every function, shapes, units, memory layout, calling convention, build
==================  ==================================================================

The build files, the example and the README are templates in ``templates/`` (package
data, :data:`TEMPLATES`), filled by ``string.Template``. The function tables of the
README come from :data:`~rpm_casadi.codegen.functions.EXPORT_SPECS` and the API list
from the generated header, so neither can drift from the code. The tracking step
(:mod:`~rpm_casadi.codegen.track`: ``rpm_<m>_track_step``, ``rpm_track_state``) is appended to the
generated ``.c`` file and declared in the header, so every build of the package has it.
With ``build=True`` the libraries and the example are compiled with the system C
compiler and the example is run once.
"""

from __future__ import annotations

import functools
import os
import re
import secrets
import shutil
import string
import subprocess
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import resources

import casadi as ca

from .._version import __version__
from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..description.parameters import DEFAULT_PARAMETERS, Parameters
from ..errors import BuildError, InputError
from ..io.atomic import atomic_path, atomic_write_files, write_text
from ..trajectories.paper import PAPER_DURATION, PAPER_POSES
from .build import CFLAGS, cflags, compile_object, compile_shared, find_compiler
from .functions import EXPORT_SPECS, ExportSpec
from .source import BASENAME, generate_sources
from .track import with_track_step

__all__ = ["PACKAGE_FILES", "BUILD_PRODUCTS", "TEMPLATES", "PackageResult", "package_texts", "write_package",
           "write_folder", "build_package", "template_text", "fill_template"]

#: Files :func:`write_package` writes, in order.
PACKAGE_FILES = (f"{BASENAME}.c", f"{BASENAME}.h", "CMakeLists.txt", "Makefile", "example.c", "README.md")

#: Package files made from a template (``rpm_casadi/codegen/templates/``, ``string.Template`` syntax).
TEMPLATES = {"CMakeLists.txt": "CMakeLists.txt.in", "Makefile": "Makefile.in", "example.c": "example.c.in",
             "README.md": "README.md.in"}

#: Files ``build=True`` (and the Makefile's ``all``) produce in the folder.
BUILD_PRODUCTS = (f"lib{BASENAME}.a", f"lib{BASENAME}.so", "example")

#: Height above the base at which the example's out-of-reach pose sits, beyond the link length L [m].
OUT_OF_REACH_MARGIN = 0.1


@dataclass(frozen=True)
class PackageResult:
    """What :func:`write_package` did.

    Attributes
    ----------
    out_dir : str
        Absolute path of the package folder.
    files : tuple of str
        Absolute paths of the files written (:data:`PACKAGE_FILES`, in order).
    built : tuple of str
        Absolute paths of the libraries and the example built (empty without ``build``).
    example_output : str or None
        What the example printed on its one run (None without ``build``).
    """

    out_dir: str
    files: tuple
    built: tuple = ()
    example_output: str | None = None


def write_package(out_dir: str | os.PathLike, params: Parameters | None = None, *,
                  build: bool = False) -> PackageResult:
    """Write the C package into ``out_dir`` (created if missing; other files there are left alone).

    Parameters
    ----------
    out_dir : path
        The package folder.
    params : Parameters, optional
        Mechanism parameters to bake in (default :data:`DEFAULT_PARAMETERS`).
    build : bool
        Also compile ``librpm_casadi_gen.a``, ``librpm_casadi_gen.so`` and ``example``
        with the system C compiler and run the example once (takes several seconds).

    Raises
    ------
    InputError
        ``out_dir`` exists and is not a folder, or ``params`` is not a :class:`Parameters`.
    BuildError
        With ``build``: no C compiler or archiver, a failed compilation, or an
        example that exits non-zero (its output is in the message).

    Every file is written whole (a temporary file, then a rename); all texts are
    generated before the first one is written.
    """
    params = DEFAULT_PARAMETERS if params is None else params
    if not isinstance(params, Parameters):
        raise InputError(f"params must be a Parameters object (see load_parameters), got {type(params).__name__}")
    out = os.path.abspath(os.fspath(out_dir))
    if os.path.exists(out) and not os.path.isdir(out):
        raise InputError(f"{os.fspath(out_dir)!r} exists and is not a folder")
    texts = package_texts(params)
    files = write_folder(out, [(name, texts[name]) for name in PACKAGE_FILES])
    if not build:
        return PackageResult(out, tuple(files))
    built, output = build_package(out)
    return PackageResult(out, tuple(files), built, output)


def write_folder(out: str, texts: Sequence[tuple[str, str]]) -> tuple[str, ...]:
    """Write the files ``(name, text)`` into the folder ``out``: all of them whole, or none.

    A new folder is filled under a temporary name next to it and renamed into place, so a
    failure (a full file system, say) leaves no folder behind; in an existing folder every
    file goes to a temporary first and all are renamed into place once all are complete
    (:func:`~rpm_casadi.io.atomic.atomic_write_files`), so a failure leaves the old files as
    they were. Returns the paths written, in the order given.
    """
    if os.path.isdir(out):
        atomic_write_files([(os.path.join(out, name), functools.partial(write_text, text=text))
                            for name, text in texts])
        return tuple(os.path.join(out, name) for name, _ in texts)
    parent, base = os.path.split(out)
    tmp = os.path.join(parent, f".{base}.tmp-{secrets.token_hex(4)}")
    os.mkdir(tmp)  # mode 0777 less the umask, as the folder would have had
    try:
        for name, text in texts:
            write_text(os.path.join(tmp, name), text)
        os.rename(tmp, out)  # fails (OSError) if a non-empty folder of that name appeared meanwhile
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tuple(os.path.join(out, name) for name, _ in texts)


def package_texts(params: Parameters) -> dict[str, str]:
    """The text of every file of the package, keyed by file name (:data:`PACKAGE_FILES`)."""
    c_text, h_text = with_track_step(*generate_sources(params), BASENAME)
    return {
        f"{BASENAME}.c": c_text,
        f"{BASENAME}.h": h_text,
        "CMakeLists.txt": _cmake_text(),
        "Makefile": _makefile_text(),
        "example.c": _example_text(params, h_text),
        "README.md": _readme_text(params, h_text),
    }


# -- building ---------------------------------------------------------------------------
def build_package(out_dir: str | os.PathLike, cc: str | None = None) -> tuple[tuple, str]:
    """Compile the package in ``out_dir`` like its Makefile does, then run the example once.

    Returns
    -------
    built : tuple of str
        Absolute paths of :data:`BUILD_PRODUCTS`.
    output : str
        The example's standard output.

    Raises
    ------
    BuildError
        No C compiler (``find_compiler``) or archiver (``$AR`` or ``ar``), a failed
        compilation, or the example exiting non-zero.
    """
    cc = cc or find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc, gcc or clang); the package was "
                          "written, build it later with make or cmake")
    ar = shutil.which(os.environ.get("AR") or "ar")
    if ar is None:
        raise BuildError("no archiver found for the static library (set AR or install binutils' ar)")
    out = os.path.abspath(os.fspath(out_dir))
    src, lib_a, lib_so, exe = (os.path.join(out, n) for n in (f"{BASENAME}.c", *BUILD_PRODUCTS))
    with tempfile.TemporaryDirectory(prefix="rpm_casadi_gen.") as tmpdir:
        obj = os.path.join(tmpdir, f"{BASENAME}.o")
        compile_object(src, obj, cc, (*cflags(), "-fPIC"))
        with atomic_path(lib_a) as tmp:
            os.unlink(tmp)  # ar refuses to add to an empty file that is not an archive
            _run([ar, "rcs", tmp, obj], "creating the static library")
        with atomic_path(lib_so) as tmp:
            compile_shared(obj, tmp, cc)
    with atomic_path(exe) as tmp:
        _run([cc, *cflags(), "-I", out, os.path.join(out, "example.c"), lib_a, "-o", tmp, "-lm"],
             "compiling the example")
        os.chmod(tmp, 0o755)
    r = _run([exe], "the example", cwd=out, check=False)
    if r.returncode != 0:
        last = (r.stderr or r.stdout).strip().splitlines()
        raise BuildError(f"the example exited with status {r.returncode}: {last[-1] if last else '(no output)'}")
    return (lib_a, lib_so, exe), r.stdout


def _run(cmd: list, what: str, cwd: str | None = None, check: bool = True) -> subprocess.CompletedProcess:
    """Run one build step; a step that cannot start (or fails, with ``check``) is a BuildError."""
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=cwd)
    except (OSError, subprocess.SubprocessError) as exc:
        raise BuildError(f"{what} failed: could not run {cmd[0]}: {exc}") from exc
    if check and r.returncode != 0:
        raise BuildError(f"{what} failed ({' '.join(cmd)}): {r.stderr.strip()[-2000:]}")
    return r


# -- templates --------------------------------------------------------------------------
def template_text(name: str) -> str:
    """The template of a package file (``TEMPLATES[name]``), read from the installed package data."""
    return resources.files(__package__).joinpath("templates").joinpath(TEMPLATES[name]).read_text(encoding="utf-8")


def fill_template(name: str, **values: object) -> str:
    """The template of ``name`` with every ``${key}`` replaced (``$$`` is a literal ``$``).

    Raises KeyError if a value is missing, so no placeholder is ever left in a file.
    """
    return string.Template(template_text(name)).substitute({k: str(v) for k, v in values.items()})


def _cmake_text() -> str:
    return fill_template("CMakeLists.txt", basename=BASENAME)


def _makefile_text() -> str:
    return fill_template("Makefile", basename=BASENAME, cflags=" ".join(CFLAGS))


# -- example.c --------------------------------------------------------------------------
def _api(h_text: str, name: str) -> list[str]:
    """Suffixes of the functions the header declares for ``name`` (``""`` is the function itself)."""
    found = re.findall(rf"\b{re.escape(name)}(_[a-z_]+)?\(", h_text)
    return list(dict.fromkeys(found))


def _c_vec(values: Iterable[float]) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def _example_text(params: Parameters, h_text: str) -> str:
    start, end = PAPER_POSES["1R2T"]
    z_out = params.L + OUT_OF_REACH_MARGIN
    calls = {name: _api(h_text, name) for name in ("rpm_forces_1r2t", "rpm_jacobian_1r2t")}

    def hook(name: str, suffix: str, code: str) -> str:
        return code if suffix in calls[name] else ""

    opens, closes = [], []
    for name, buf in (("rpm_forces_1r2t", "fw"), ("rpm_jacobian_1r2t", "jw")):
        opens.append(hook(name, "_incref", f"  {name}_incref();\n")
                     + f"  if (work_alloc(&{buf}, {name}_work) != 0) {{\n"
                     f"    fprintf(stderr, \"example: cannot allocate the work of {name}\\n\");\n"
                     "    return 2;\n  }\n"
                     + hook(name, "_checkout", f"  {buf}.mem = {name}_checkout();\n"))
        closes.append(hook(name, "_release", f"  {name}_release({buf}.mem);\n")
                      + f"  work_free(&{buf});\n" + hook(name, "_decref", f"  {name}_decref();\n"))
    return fill_template("example.c", basename=BASENAME, duration=f"{PAPER_DURATION:g}",
                         duration_c=repr(float(PAPER_DURATION)), q_start=_c_vec(start), q_end=_c_vec(end),
                         z_out=repr(z_out), link_length=repr(params.L), open_work="".join(opens),
                         close_work="".join(closes))


# -- README.md --------------------------------------------------------------------------
def _shape(shape: tuple[int, int]) -> str:
    return f"{shape[0]}x{shape[1]}" if shape[1] > 1 else f"{shape[0]}"


def _signature(spec: ExportSpec) -> str:
    ins = ", ".join(f"{n}[{_shape(s)}]" for n, s, *_ in spec.inputs)
    outs = ", ".join(f"{n}[{_shape(s)}]" for n, s, *_ in spec.outputs)
    return f"({ins}) -> {outs}"


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|")


def _unit(name: str, default: str, modes: Iterable[Mode]) -> str:
    """The unit of a mode-dependent input or output, per mode; else ``default``."""
    suffix = {"q": "", "qd": "/s", "qdd": "/s^2"}
    if name in suffix:
        per = {m.name: ", ".join(u + suffix[name] for u in m.units) for m in modes}
    elif name == "tau":
        per = {m.name: ", ".join(_TAU_UNIT[u] for u in m.units) for m in modes}
    else:
        return default
    return "; ".join(f"{k}: {v}" for k, v in per.items())


def _io_table(rows: Iterable[tuple[str, tuple[int, int], str, str]], kind: str, modes: Sequence[Mode]) -> list[str]:
    """Markdown table of a function's inputs (``arg``) or outputs (``res``)."""
    title, ptr = ("input", "arg") if kind == "input" else ("output", "res")
    lines = [f"| {title} | name | shape | entries | unit | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for i, (name, shape, unit, meaning) in enumerate(rows):
        lines.append(f"| `{ptr}[{i}]` | `{name}` | {_shape(shape)} | {shape[0] * shape[1]} | "
                     f"{_cell(_unit(name, unit, modes))} | {_cell(meaning)} |")
    return lines


_TAU_UNIT = {"rad": "N m", "m": "N"}


def _readme_text(params: Parameters, h_text: str) -> str:
    modes = [get_mode(m) for m in OPERATION_MODES]
    api = _api(h_text, EXPORT_SPECS[0].name(modes[0].name))
    functions = [f"| `{spec.base}_<m>` | `{_signature(spec)}` | {_cell(spec.summary)} |" for spec in EXPORT_SPECS]
    mode_rows = [f"| {m.name} | `_{m.slug}` | ({', '.join(m.coordinates)}) | {', '.join(m.units)} | "
                 f"{', '.join(_TAU_UNIT[u] for u in m.units)} |" for m in modes]
    sections: list[str] = []
    for spec in EXPORT_SPECS:
        sections += [f"### `{spec.base}_<m>`", "", f"What: {spec.summary}. "
                     f"C names: {', '.join(f'`{spec.name(m.name)}`' for m in modes)}.", ""]
        sections += _io_table(spec.inputs, "input", modes) + [""] + _io_table(spec.outputs, "output", modes) + [""]
    notes = []
    lifecycle = [s for s in ("_incref", "_checkout", "_release", "_decref") if s in api]
    if lifecycle:
        notes.append("- " + ", ".join(f"`<name>{s}`" for s in lifecycle) + ": call `_incref()` once before the "
                     "first use, `mem = _checkout()` to get a memory slot for `mem`, `_release(mem)` and "
                     "`_decref()` when done. For this code they do nothing (every function is pure), but calling "
                     "them keeps a program correct for CasADi functions that hold memory.")
    meta = [s for s in api if s and s not in ("_incref", "_checkout", "_release", "_decref", "_work")]
    notes.append(f"- Also declared for every function: {', '.join(f'`<name>{s}`' for s in meta)} (the number, "
                 "names and sparsity of the inputs and outputs: every pattern here is dense, in CasADi's compact "
                 "form `{nrow, ncol, 1}`).")
    file_functions = re.findall(rf"\b({BASENAME}_\w+)\(", h_text)
    if file_functions:
        notes.append(f"- For the whole file: {', '.join(f'`{g}`' for g in dict.fromkeys(file_functions))}.")
    return fill_template(
        "README.md", basename=BASENAME, version=__version__, casadi_version=ca.CasadiMeta.version(),
        cflags=" ".join(CFLAGS), mode_suffixes=", ".join(f"`{m.slug}`" for m in modes),
        function_table="\n".join(functions), mode_table="\n".join(mode_rows), function_sections="\n".join(sections),
        api_notes="\n".join(notes), duration=f"{PAPER_DURATION:g}", parameters_toml=params.to_toml().rstrip("\n"))
