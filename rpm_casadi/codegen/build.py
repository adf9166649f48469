"""The system C compiler: detection and compilation of the generated code."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
from collections.abc import Sequence

from ..errors import BuildError

__all__ = ["CFLAGS", "find_compiler", "compiler_identity", "compile_shared", "compile_object"]

#: Flags the generated code is compiled with (it must build without warnings under them).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-O2")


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


def compile_shared(source: str, output: str, cc: str | None = None, flags: Sequence[str] = CFLAGS) -> None:
    """Compile one C file into a shared library ``output`` (with -fPIC, linked with libm)."""
    cc = cc or find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    _run([cc, *flags, "-fPIC", "-shared", source, "-o", output, "-lm"])


def compile_object(source: str, output: str, cc: str | None = None, flags: Sequence[str] = CFLAGS) -> None:
    """Compile one C file into an object file ``output``."""
    cc = cc or find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    _run([cc, *flags, "-c", source, "-o", output])
