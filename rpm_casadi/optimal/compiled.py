"""The node function and the derivatives IPOPT needs, compiled to C once per (parameters, mode) and cached.

The transcription evaluates the node function (:func:`~.problem.node_function`) at every
node through ``map``; CasADi's automatic differentiation of the NLP then calls its reverse
sweep (``adj1_node``), forward sweep (``fwd1_node``), Jacobian (``jac_node``) and the Jacobian
of the reverse sweep (``jac_adj1_node``, the exact Hessian blocks). The library holds all five
under those names, so the :func:`casadi.external` of ``node`` brings its own exact derivatives,
and the NLP's Hessian runs compiled instead of on the SX virtual machine. It is built and
cached by the package's one compile-and-cache path (:func:`rpm_casadi.backend.compiled_functions`:
build lock, SHA-256 check, recovery, fallback with one logged warning), keyed by the
serialised Functions, the CasADi version and the compiler; later starts load it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import casadi as ca

from ..backend import compiled_functions, wants_compiled
from ..description.parameters import Parameters
from .drive_terms import midpoint_power_function
from .problem import node_function, null_node_function

__all__ = ["compiled_node_function", "optimiser_midpoint_function",
           "optimiser_node_function", "optimiser_null_function"]


def _derivatives(f: ca.Function) -> list[ca.Function]:
    adj = f.reverse(1)
    return [f, adj, f.forward(1), f.jacobian(), adj.jacobian()]


#: The functions the NLP can take compiled: (library kind, the SX graph's builder) by name.
_FUNCTIONS: dict[str, tuple[str, Callable[[Parameters, str], ca.Function]]] = {
    "node": ("optimal", node_function), "power_mid": ("optimal_mid", midpoint_power_function),
    "node_null": ("optimal_null", null_node_function)}


@functools.lru_cache(maxsize=32)
def _compiled(name: str, params: Parameters, mode: str) -> ca.Function | None:
    """The function ``name`` (:data:`_FUNCTIONS`) as a compiled external with its derivatives, or None."""
    kind, build = _FUNCTIONS[name]
    lib = compiled_functions(kind, _derivatives(build(params, mode)), compiled=True)
    return None if lib is None else lib[name]


def _optimiser(name: str, params: Parameters, mode: str, compiled: bool | None) -> ca.Function:
    """The function ``name`` the NLP uses: compiled (cached) when wanted and possible, else the SX graph."""
    if wants_compiled(compiled):
        f = _compiled(name, params, mode)
        if f is not None:
            return f
    return _FUNCTIONS[name][1](params, mode)


def compiled_node_function(params: Parameters, mode: str) -> ca.Function | None:
    """The node function as a compiled external with its derivatives, or None without a C compiler."""
    return _compiled("node", params, mode)


def optimiser_node_function(params: Parameters, mode: str, compiled: bool | None = None) -> ca.Function:
    """The node function the NLP uses: compiled (cached) when wanted and possible, else the SX graph."""
    return _optimiser("node", params, mode, compiled)


def optimiser_midpoint_function(params: Parameters, mode: str, compiled: bool | None = None) -> ca.Function:
    """The midpoint powers the NLP uses: compiled (cached) when wanted and possible, else the SX graph."""
    return _optimiser("power_mid", params, mode, compiled)


def optimiser_null_function(params: Parameters, mode: str, compiled: bool | None = None) -> ca.Function:
    """The null-space form's node function (:func:`~.problem.null_node_function`) the NLP uses: compiled (cached)
    when wanted and possible, else the SX graph."""
    return _optimiser("node_null", params, mode, compiled)
