"""The system C compiler: detection and compilation of the generated code."""

from __future__ import annotations

import functools
import os
import shlex
import shutil
import subprocess
from collections.abc import Sequence

from ..errors import BuildError

__all__ = ["CFLAGS", "CFLAGS_ENV", "cflags", "find_compiler", "compiler_identity", "compile_shared", "compile_object"]

#: Flags the generated code is compiled with by default (it must build without warnings under them).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-O2")
#: The environment variable that replaces :data:`CFLAGS` (split like a shell would), e.g.
#: ``"-std=c99 -O3 -march=native"`` for a deployment machine or ``"-std=c99 -O0"`` for quick builds.
CFLAGS_ENV = "RPM_CASADI_CFLAGS"


def cflags() -> tuple[str, ...]:
    """The flags compilations use: ``$RPM_CASADI_CFLAGS`` when set and not empty, else :data:`CFLAGS`.

    They are part of every cache key, so libraries built with other flags are never mixed up.
    """
    text = os.environ.get(CFLAGS_ENV, "").strip()
    return tuple(shlex.split(text)) if text else CFLAGS


def find_compiler() -> str | None:
    """The C compiler: ``$CC`` if set (None if it does not exist), else cc, gcc or clang on PATH."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


@functools.lru_cache(maxsize=8)
def compiler_identity(cc: str) -> str:
    """The compiler's path and first line of ``--version`` (part of the cache key)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    return f"{os.path.realpath(cc)} {out.splitlines()[0] if out else ''}"


def _run(cmd: list[str]) -> None:
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.SubprocessError) as exc:
        raise BuildError(f"could not run the C compiler ({' '.join(cmd[:1])}): {exc}") from exc
    if r.returncode != 0:
        raise BuildError(f"C compilation failed ({' '.join(cmd)}):\n{r.stderr.strip()[-2000:]}")


def compile_shared(source: str, output: str, cc: str | None = None, flags: Sequence[str] | None = None) -> None:
    """Compile one C file into a shared library ``output`` (with -fPIC, linked with libm); flags default to
    :func:`cflags`."""
    flags = cflags() if flags is None else flags
    cc = cc or find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    _run([cc, *flags, "-fPIC", "-shared", source, "-o", output, "-lm"])


def compile_object(source: str, output: str, cc: str | None = None, flags: Sequence[str] | None = None) -> None:
    """Compile one C file into an object file ``output``; flags default to :func:`cflags`."""
    flags = cflags() if flags is None else flags
    cc = cc or find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    _run([cc, *flags, "-c", source, "-o", output])
