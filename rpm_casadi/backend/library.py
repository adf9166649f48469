"""Compiled libraries of a caller's own Functions (the optimiser's node function, the sweep's parametric core).

The one compile-and-cache path (:func:`rpm_casadi.codegen.core.functions_library`: build lock,
SHA-256 check, recovery of a damaged library, fallback without a compiler) for the layers above
``backend``, which reach the compiled code only through here.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import casadi as ca

from ..codegen.core import CompiledLibrary, compiled_library, functions_library
from .select import wants_compiled

__all__ = ["compiled_functions", "compiled_source"]


def compiled_functions(kind: str, functions: Sequence[ca.Function], *,
                       compiled: bool | None = None) -> CompiledLibrary | None:
    """``functions`` compiled once into the cache and loaded, by name; None when not wanted or not possible.

    Parameters
    ----------
    kind : str
        Short name of the library (``"optimal"``, ``"sweep"``): its files are ``rpm_<kind>_*``.
    functions : sequence of casadi.Function
        The Functions (with any derivative Functions under CasADi's names, e.g. ``adj1_f``);
        the library is keyed by their serialized graphs.
    compiled : bool, optional
        True or False asks for compiled code or not; None follows ``RPM_CASADI_COMPILE``.

    Returns
    -------
    CompiledLibrary or None
        The loaded library (``lib[name]``, ``lib.path``); None if compiled code is not wanted, or (after one logged
        warning) without a C compiler or a usable cache folder, or when the build fails.
    """
    if not wants_compiled(compiled):
        return None
    return functions_library(kind, functions)


def compiled_source(kind: str, source: str, *, compiled: bool | None = None) -> str | None:
    """The path of a shared library built once into the cache from a plain C ``source``; None when not wanted
    (``compiled`` False, or ``RPM_CASADI_COMPILE=0``) or not possible (no compiler, a failed build: one logged
    warning). The one compile-and-cache path, as :func:`compiled_functions`; the library is keyed by the source.
    Open it with :mod:`ctypes`."""
    if not wants_compiled(compiled):
        return None
    lib = compiled_library(kind, hashlib.sha256(source.encode()).hexdigest(), lambda: source, [])
    return None if lib is None else lib.path
