"""Where every batch runs: the compiled C core or CasADi's SX virtual machine, chosen here only.

See :mod:`.select`; the one-sample fast path and the reach screen are in :mod:`.single`.
"""

from .bound import BoundFunction
from .fk import fk_batch
from .library import compiled_functions
from .select import (
    compile_enabled,
    compiled_loaded,
    cores_state,
    export_function,
    forward_kinematics_function,
    kinematics_function,
    load_cores,
    one_shot_compiled,
    set_compile,
    single_functions,
    single_functions_key,
    split_function,
    wants_compiled,
)
from .single import MIN_PROJECTION, SingleSample, link3_projection, within_reach

__all__ = ["BoundFunction", "MIN_PROJECTION", "SingleSample", "compile_enabled", "compiled_functions",
           "compiled_loaded", "cores_state", "export_function", "fk_batch", "forward_kinematics_function",
           "kinematics_function", "link3_projection",
           "load_cores", "one_shot_compiled", "set_compile", "single_functions", "single_functions_key",
           "split_function", "wants_compiled", "within_reach"]
