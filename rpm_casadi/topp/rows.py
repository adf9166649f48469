"""The path dynamics and the force rows at every gridpoint in one evaluation: :func:`path_rows`.

:func:`rows_function` is one CasADi Function per mode and parameter set that, given one path
sample ``(q, q', q'')`` and the force bounds, returns everything :func:`~rpm_casadi.topp.time_optimal`
reads of the gridpoints: the path dynamics ``a = M q'``, ``b = M q'' + C(q, q') q'``, ``c = G``
(as :func:`~rpm_casadi.topp.path_dynamics`: ``tau(q, 0, q') - tau(q, 0, 0)`` and
``tau(q, q', q'') - tau(q, 0, 0)``), the actuator Jacobian J, the 12 facet rows of the force zonotope
(:class:`~rpm_casadi.topp.ForceRows`: normals ``n_ij = g_i x g_j / |g_i x g_j|`` of the generators
``g_i = (fmax_i - fmin_i) J[i, :]``, and the normals against a, b, c, the centre and the
generators), the right-hand sides at shrink 0 and the static load's facet margin
(:meth:`ForceRows.gamma`, :meth:`ForceRows.static_margin`) and two flags:

- ``ok``: the acceptance screen of the mechanism's one-sample path
  (:func:`~rpm_casadi.backend.screen.screen_function`: within reach and the range limits, the
  angles in [-pi, pi], everything finite) and ``tau(q, 0, 0)``, ``tau(q, 0, q')`` finite;
- ``regular``: every generator pair spans a facet and the generators span 3-D (the conditions of
  :func:`~rpm_casadi.distribution.zonotope.facet_normals` under which it uses the cross products
  as they are).

:func:`path_rows` maps it over the gridpoints: compiled (:mod:`rpm_casadi.codegen.topp_rows`, one
C call for the batch) where the mechanism is compiled, else on the SX virtual machine. Where a
sample fails ``ok`` the generic path (:func:`~rpm_casadi.topp.path_dynamics` and
:meth:`ForceConstraint.rows`) decides, with its error; samples that are not ``regular``
(degenerate facets) get their rows from :meth:`ForceConstraint.rows`. So the result is the
generic path's (to rounding) with its errors.
"""

from __future__ import annotations

import functools
import hashlib
import time
import weakref
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from ..backend import screen as screen_module
from ..backend.screen import screen_function
from ..backend.select import wants_compiled
from ..codegen.topp_rows import RowsRunner, rows_runner
from ..description.parameters import Parameters
from ..distribution.zonotope import EPS_PARALLEL, PAIRS
from ..mechanism import Mechanism
from ..model.batch import evaluate
from ..model.dynamics import model_functions
from ..trajectories.paths import Path
from .constraints import ForceConstraint, ForceRows
from .dynamics import PathDynamics, path_dynamics

__all__ = ["ROWS_OUTPUTS", "path_rows", "path_rows_and_midpoints", "rows_function"]

#: (name, size) of the rows Function's outputs, in order (matrices row-major: J (4, 3), A (12, 3)).
ROWS_OUTPUTS = (("a", 3), ("b", 3), ("c", 3), ("J", 12), ("alpha", 12), ("beta", 12), ("centre", 12),
                ("half_width", 12), ("static", 12), ("A", 36), ("gamma", 12), ("margin", 1), ("ok", 1),
                ("regular", 1))
#: The inputs every sample shares: fmin, fmax.
_SHARED = (3, 4)
#: Index of the ``ok`` output.
_OK = [name for name, _ in ROWS_OUTPUTS].index("ok")


def _finite(*vs: ca.SX) -> ca.SX:
    return ca.fabs(ca.sum1(ca.vertcat(*vs))) < np.inf


@functools.lru_cache(maxsize=16)
def rows_function(params: Parameters, mode: str) -> ca.Function:
    """The rows Function of an operation mode: ``(q, dq, ddq (3,), fmin, fmax (4,)) -> ROWS_OUTPUTS`` (SX)."""
    kin = model_functions(params, mode)["kinematics"]
    q, dq, ddq = (ca.SX.sym(n, 3) for n in ("q", "dq", "ddq"))
    lo, hi = ca.SX.sym("fmin", 4), ca.SX.sym("fmax", 4)
    zero = ca.SX.zeros(3)
    rad, q4, _, J, tau_c, lim = kin(q, zero, zero)
    tau_ac = kin(q, zero, dq)[4]
    tau_bc = kin(q, dq, ddq)[4]
    screen = screen_function(params, mode)(q, dq, ddq, rad, q4, ca.vec(J), tau_bc, lim)
    ok = screen[2] * _finite(tau_c, tau_ac)
    a, b, c = tau_ac - tau_c, tau_bc - tau_c, tau_c
    # The zonotope as zonotope.facet_normals (shrink 0): generators, centre, cross products, the regular case.
    mid, rng = 0.5 * (lo + hi), hi - lo
    g = [rng[i] * J[i, :].T for i in range(4)]
    cz = J.T @ mid
    X = [ca.cross(g[i], g[j]) for i, j in PAIRS]
    gn = [ca.sqrt(ca.sumsqr(v)) for v in g]
    xn = [ca.sqrt(ca.sumsqr(v)) for v in X]
    valid = [xn[k] > EPS_PARALLEL * gn[i] * gn[j] for k, (i, j) in enumerate(PAIRS)]
    tri = [ca.dot(X[p], g[r]) for p, r in ((0, 2), (0, 3), (1, 3), (3, 3))]
    tref = [gn[i] * gn[j] * gn[m] for i, j, m in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))]
    full = ca.SX(0)
    for t, r in zip(tri, tref, strict=True):
        full = ca.fmax(full, ca.fabs(t) > 1e-10 * r)
    regular: ca.SX = full
    for v in valid:
        regular = regular * v
    nrm = [X[k] / xn[k] for k in range(6)]
    P = [[ca.dot(n, v) for v in (a, b, c, cz)] for n in nrm]
    # h = sum_i |n . g_i| / 2 over the two generators off the pair: n is normal to its own two (numpy adds their
    # products too, zero but for rounding, which changes h by rounding only).
    h = [0.5 * (ca.fabs(ca.dot(n, g[i])) + ca.fabs(ca.dot(n, g[j])))
         for n, (i, j) in zip(nrm, [tuple(i for i in range(4) if i not in p) for p in PAIRS], strict=True)]

    def both(k: int) -> ca.SX:
        v = ca.vertcat(*(p[k] for p in P))
        return ca.vertcat(v, -v)

    hv = ca.vertcat(*h)
    centre, half_width, static = both(3), ca.vertcat(hv, hv), both(2)
    gamma = centre + half_width - static  # ForceRows.gamma(0), in its order of operations
    margin = ca.mmin(gamma) / ca.fmax(ca.mmax(hv), 1e-300)  # ForceRows.static_margin(0)
    A = ca.vertcat(*nrm, *(-n for n in nrm))
    outs = [a, b, c, ca.vec(J.T), both(0), both(1), centre, half_width, static, A, gamma, margin, ok, regular]
    return ca.Function(f"rpm_topp_rows_{mode.lower()}", [q, dq, ddq, lo, hi], outs,
                       ["q", "dq", "ddq", "fmin", "fmax"], [n for n, _ in ROWS_OUTPUTS], {"cse": True})


@functools.lru_cache(maxsize=1)
def _graph_digest() -> str:
    """SHA-256 of the sources of the graph beyond those :mod:`rpm_casadi.codegen.core` fingerprints: this module
    and the screen's (a key part of the compiled library: any edit of them builds it again)."""
    h = hashlib.sha256()
    for f in (__file__, screen_module.__file__):
        with open(f, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


@functools.lru_cache(maxsize=16)
def _runner(params: Parameters, mode: str) -> RowsRunner | None:
    """The compiled rows Function of a mode (built once into the cache; loaded without building the graph)."""
    key = f"{mode}\0{params!r}\0{_graph_digest()}"
    return rows_runner(f"rpm_topp_rows_{mode.lower()}", key, lambda: rows_function(params, mode), shared=_SHARED)


#: Mechanism -> [its rows Function, its compiled runner] once wanted: no hashing of parameters per call.
_BY_MECHANISM: weakref.WeakKeyDictionary[Mechanism, list[Any]] = weakref.WeakKeyDictionary()
_UNSET = object()


def _evaluate(mech: Mechanism, q: NDArray, dq: NDArray, ddq: NDArray, lo: NDArray,
              hi: NDArray) -> list[NDArray] | None:
    """The rows Function at the n samples: outputs (n, size) each (None if the compiled code fails)."""
    entry = _BY_MECHANISM.get(mech)
    if entry is None:
        entry = _BY_MECHANISM[mech] = [_UNSET, _UNSET]
    n = len(q)
    if wants_compiled(mech.compiled):
        if entry[1] is _UNSET:
            entry[1] = _runner(mech.params, mech.mode.name)
        run = entry[1]
        if run is not None:
            return run.run(n, [np.ascontiguousarray(v, dtype=float) for v in (q, dq, ddq, lo, hi)])
    if entry[0] is _UNSET:
        entry[0] = rows_function(mech.params, mech.mode.name)
    out = evaluate(entry[0], n, q, dq, ddq, lo, hi, shared=_SHARED)
    return [v.reshape(n, -1) for v in out]


def path_rows(path: Path, mech: Mechanism, s: NDArray, *, force: ForceConstraint) -> tuple[PathDynamics, ForceRows]:
    """The path dynamics at the gridpoints ``s`` (K + 1,) and the force rows of ``force`` there, in one evaluation.

    Equal to ``(path_dynamics(path, mech, s), force.rows(that))`` to rounding, with the same errors
    (a pose out of reach or limits: :class:`~rpm_casadi.errors.WorkspaceError` naming the path position).
    ``mech`` a 3-DOF Mechanism (see :func:`~rpm_casadi.topp.path_mechanism`).
    """
    t0 = time.perf_counter()
    q, dq, ddq = path.derivatives(s)
    out = None if mech.dof != 3 else _evaluate(mech, q, dq, ddq, force.fmin, force.fmax)
    if out is None or not out[_OK].all():
        dyn = path_dynamics(path, mech, s)  # the generic path decides (and raises its error)
        return dyn, force.rows(dyn)
    return _assemble(s, (q, dq, ddq), out, force, t0)


def path_rows_and_midpoints(path: Path, mech: Mechanism, s: NDArray, *,
                            force: ForceConstraint) -> tuple[PathDynamics, ForceRows, ForceRows | None]:
    """:func:`path_rows` at the gridpoints ``s`` (K + 1,) and the force rows at the K midpoints of their intervals
    (for the verification), in one evaluation. Where the screen fails anywhere the gridpoints are done alone (with
    :func:`path_rows`'s errors) and the midpoints' rows are None (to be made when needed)."""
    t0 = time.perf_counter()
    n = len(s)
    sa = np.concatenate([s, 0.5 * (s[:-1] + s[1:])])
    qa = path.derivatives(sa)
    out = None if mech.dof != 3 else _evaluate(mech, *qa, force.fmin, force.fmax)
    if out is None or not out[_OK].all():
        return (*path_rows(path, mech, s, force=force), None)
    dyn, rows = _assemble(s, tuple(v[:n] for v in qa), [v[:n] for v in out], force, t0)
    return dyn, rows, _assemble(sa[n:], tuple(v[n:] for v in qa), [v[n:] for v in out], force, t0)[1]


def _assemble(s: NDArray, path_samples: tuple[NDArray, ...], out: list[NDArray], force: ForceConstraint,
              t0: float) -> tuple[PathDynamics, ForceRows]:
    """PathDynamics and ForceRows from the rows Function's outputs at the path positions ``s`` (N,); the samples
    with degenerate facets get the numpy rows."""
    q, dq, ddq = path_samples
    a, b, c, J, alpha, beta, centre, h, static, A, gamma, margin, _, regular = out
    n = len(s)
    dyn = PathDynamics(s=s, q=q, dq=dq, ddq=ddq, a=a, b=b, c=c, J=J.reshape(n, 4, 3),
                       eval_time=time.perf_counter() - t0)
    rows = ForceRows(A=A.reshape(n, 12, 3), alpha=alpha, beta=beta, centre=centre, half_width=h, static=static,
                     gamma0=gamma, margin0=margin[:, 0])
    odd = np.flatnonzero(regular[:, 0] == 0)
    if odd.size:  # degenerate facets: the numpy rows of those samples
        sub = force.rows(PathDynamics(s=s[odd], q=q[odd], dq=dq[odd], ddq=ddq[odd], a=a[odd], b=b[odd], c=c[odd],
                                      J=dyn.J[odd], eval_time=0.0))
        for f in ("A", "alpha", "beta", "centre", "half_width", "static"):
            getattr(rows, f)[odd] = getattr(sub, f)
        gamma[odd], margin[odd, 0] = sub.gamma(0.0), sub.static_margin(0.0)
    return dyn, rows
