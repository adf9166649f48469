"""C code export of the kinematics, dynamics and force distribution (CasADi CodeGenerator)."""

from .build import CFLAGS, CFLAGS_ENV, cflags, compile_shared, find_compiler
from .functions import EXPORT_SPECS, export_function_names, export_functions
from .source import BASENAME, generate_sources

__all__ = [
    "BASENAME", "CFLAGS", "CFLAGS_ENV", "EXPORT_SPECS", "cflags", "compile_shared", "export_function_names",
    "export_functions", "find_compiler", "generate_sources",
]
