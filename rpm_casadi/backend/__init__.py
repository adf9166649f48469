"""Where every batch runs: the compiled C core or CasADi's SX virtual machine, chosen here only.

See :mod:`.select`.
"""

from .bound import BoundFunction
from .library import compiled_functions
from .select import (
                     compile_enabled,
                     compiled_loaded,
                     cores_state,
                     export_function,
                     kinematics_function,
                     load_cores,
                     one_shot_compiled,
                     set_compile,
                     single_functions,
                     single_functions_key,
                     split_function,
                     wants_compiled,
)

__all__ = ["BoundFunction", "compile_enabled", "compiled_functions", "compiled_loaded", "cores_state",
           "export_function", "kinematics_function", "load_cores", "one_shot_compiled", "set_compile",
           "single_functions", "single_functions_key", "split_function", "wants_compiled"]
