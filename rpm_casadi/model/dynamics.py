"""Lagrangian dynamics as CasADi SX graphs, built once per (parameters, mode).

The kinetic energy is assembled from body positions; every velocity is the
directional derivative of a position along ``qd`` (``jtimes``), never a
hand-written velocity formula. Then

- ``M(q) = d^2 T / d qd^2`` (Hessian of T in qd),
- ``C(q, qd) qd = d/dq (dT/dqd) qd - dT/dq`` (the velocity terms of the
  Euler-Lagrange equation),
- ``G(q) = dU/dq``,
- ``tau = M qdd + C qd + G``, formed as ``d/dt(dT/dqd) - dT/dq + G`` in one
  forward sweep (the tests check it against ``M qdd + C qd + G``).

Bodies (assumptions of docs/model.md): platform (mass at o', inertia tensor in the platform
frame), three links (mass at mid-length, transverse inertia ``I_link``, so the
rotational energy is ``1/2 I_link |d(n_i)/dt|^2``), three sliders (translation
only), the rotor of actuator 4 (rotation about y only). Gravity ``g`` along -z,
zero potential at o.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca

from ..description.modes import Mode, get_mode
from ..description.parameters import Parameters
from .kinematics import geometry, limit_quantities
from .stored import stored_functions

__all__ = ["Symbolic", "build_symbolic", "functions_of", "symbolic_model", "model_functions"]


@dataclass
class Symbolic:
    """The SX expressions of one (parameters, mode) pair.

    Shapes: ``q``, ``qd``, ``qdd`` (n,), ``q4`` (4,), ``d`` (4,), ``J`` (4, n),
    ``K`` (6, n), ``M`` (n, n), ``Cqd`` (n,), ``G`` (n,), ``tau`` (n,), ``T`` and ``U``
    scalars, ``radicands`` (3,), ``reach`` (3,), ``limits`` (11,) (the quantities the mechanism's
    range limits bound, :func:`~rpm_casadi.model.kinematics.limit_quantities`), ``dq4`` (4, n) = dq4/dq.

    The same motion seen in the four base coordinates, as expressions of the
    mode's (q, qd, qdd): ``J4`` (4, 4) = dd/dq4, ``tau4`` (4,) = M4 qdd4 + C4 qd4 + G4
    (the forces the unconstrained 4-DOF mechanism would need), and ``grad_g`` (4,),
    the gradient in q4 of the reconfigurable joint's constraint
    ``g(q4) = sin(phi) sin(theta - d4) = 0`` (docs/model.md, limb 3).
    """

    mode: Mode
    params: Parameters
    q: ca.SX
    qd: ca.SX
    qdd: ca.SX
    q4: ca.SX
    d: ca.SX
    J: ca.SX
    K: ca.SX
    M: ca.SX
    Cqd: ca.SX
    G: ca.SX
    tau: ca.SX
    T: ca.SX
    U: ca.SX
    radicands: ca.SX
    reach: ca.SX
    limits: ca.SX
    dq4: ca.SX
    J4: ca.SX
    tau4: ca.SX
    grad_g: ca.SX
    p: ca.SX


def _vee(S: ca.SX) -> ca.SX:
    """Axial vector of the skew-symmetric part of a 3x3 matrix."""
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


@functools.lru_cache(maxsize=32)
def symbolic_model(params: Parameters, mode: str) -> Symbolic:
    """Build (once, then cached) the SX expressions for ``mode`` and ``params``."""
    return build_symbolic(params, mode, ca.SX.sym("p", 0), lambda: symbolic_model(params, "4DOF"))


def build_symbolic(params: Any, mode: str, p: ca.SX, base_model: Callable[[], Symbolic]) -> Symbolic:
    """The SX expressions of ``mode`` for ``params``, whose values are numbers or SX symbols.

    ``params`` is a :class:`Parameters` or an object with the same fields holding SX
    scalars (:func:`rpm_casadi.model.parametric.symbolic_parameters`); ``p`` is the
    vector of those symbols (empty for numbers), an input of every inner Function.
    ``base_model()`` gives the 4DOF model of the same parameters (the operation modes
    take their base-coordinate quantities from it). Not cached: see :func:`symbolic_model`.
    """
    m = get_mode(mode)
    n = m.dof
    q = ca.SX.sym("q", n)
    qd = ca.SX.sym("qd", n)
    qdd = ca.SX.sym("qdd", n)
    q4 = ca.vertcat(*m.to_q4(q, ca.tan))
    geo = geometry(q4, params)

    def vel(expr: ca.SX) -> ca.SX:
        return ca.jtimes(expr, q, qd)

    # Platform: translation of o', rotation from dR/dt.
    v_o = vel(geo.origin)
    Rdot = ca.reshape(vel(ca.reshape(geo.R, 9, 1)), 3, 3)
    omega_world = _vee(ca.mtimes(Rdot, geo.R.T))
    omega_body = ca.mtimes(geo.R.T, omega_world)
    I_p = ca.vertcat(*[ca.horzcat(*row) for row in params.I_platform])  # numbers or SX
    T = 0.5 * params.m_platform * ca.dot(v_o, v_o) + 0.5 * ca.dot(omega_body, ca.mtimes(I_p, omega_body))
    U = params.m_platform * params.g * geo.origin[2]

    # Links: centre of mass at mid-length, slender-rod rotation.
    I_links = params.I_links  # numbers or SX symbols (never converted to float here)
    assert I_links is not None  # derived on construction
    for i in range(3):
        centre = 0.5 * (geo.P[i] + geo.B[i])
        n_i = (geo.B[i] - geo.P[i]) / params.L
        v_c = vel(centre)
        n_dot = vel(n_i)
        T += 0.5 * params.m_links[i] * ca.dot(v_c, v_c) + 0.5 * I_links[i] * ca.dot(n_dot, n_dot)
        U += params.m_links[i] * params.g * centre[2]
        # Sliders translate along their axes (their z is 0, kept for generality).
        v_s = vel(geo.P[i])
        T += 0.5 * params.m_sliders[i] * ca.dot(v_s, v_s)
        U += params.m_sliders[i] * params.g * geo.P[i][2]
    # Rotor of actuator 4: rotation about y at rate d(d4)/dt.
    d4_dot = vel(geo.d[3])
    T += 0.5 * params.I_rotor * d4_dot**2

    J = ca.jacobian(geo.d, q)
    K = ca.jacobian(ca.vertcat(omega_world, v_o), qd)
    dTdqd = ca.gradient(T, qd)
    M = ca.jacobian(dTdqd, qd)
    M = 0.5 * (M + M.T)
    Cqd = ca.jtimes(dTdqd, q, qd) - ca.gradient(T, q)
    G = ca.gradient(U, q)
    # tau = d/dt(dT/dqd) - dT/dq + G in one forward sweep along (qd, qdd): the same
    # quantity as M qdd + C qd + G (tested), with fewer operations.
    tau = ca.jtimes(dTdqd, ca.vertcat(q, qd), ca.vertcat(qd, qdd)) - ca.gradient(T, q) + G

    # The motion in base coordinates: q4 = map(q), qd4 = dq4/dq qd, qdd4 = dq4/dq qdd + d/dt(dq4/dq) qd.
    dq4 = ca.jacobian(q4, q)
    qd4 = ca.mtimes(dq4, qd)
    qdd4 = ca.mtimes(dq4, qdd) + ca.jtimes(qd4, q, qd)
    if m.name == "4DOF":
        J4, tau4, g4 = J, tau, ca.sin(q[1]) * ca.sin(q[0] - geo.d[3])
        grad_g = ca.gradient(g4, q)
    else:
        base = base_model()
        f4 = ca.Function("base4", [base.q, base.qd, base.qdd, p], [base.J, base.tau, base.grad_g])
        J4, tau4, grad_g = f4(q4, qd4, qdd4, p)
    return Symbolic(
        mode=m, params=params, q=q, qd=qd, qdd=qdd, q4=q4, d=geo.d, J=J, K=K, M=M,
        Cqd=Cqd, G=G, tau=tau, T=T, U=U, radicands=geo.radicands, reach=geo.reach,
        limits=limit_quantities(q4, geo, params), dq4=dq4, J4=J4, tau4=tau4, grad_g=grad_g, p=p,
    )


@functools.lru_cache(maxsize=32)
def model_functions(params: Parameters, mode: str) -> dict[str, ca.Function]:
    """CasADi Functions of one (parameters, mode), built once and cached.

    Keys and signatures (n = number of coordinates of the mode):

    ``ik``        q -> d (4,)
    ``reach``     q -> radicands (3,), reach (3,)
    ``limits``    q -> the quantities of the range limits (11,), order of ``description.workspace.LIMIT_NAMES``
    ``jacobian``  q -> J (4, n)
    ``twist``     q -> K (6, n)       angular rows first, then linear
    ``q4``        q -> q4 (4,)
    ``mass``      q -> M (n, n)
    ``coriolis``  q, qd -> C qd (n,)
    ``gravity``   q -> G (n,)
    ``inverse_dynamics`` q, qd, qdd -> tau (n,)
    ``energy``    q, qd -> T, U
    ``kinematics`` q, qd, qdd -> radicands (3,), q4 (4,), d (4,), J (4, n), tau (n,)
    ``kinematics4`` q, qd, qdd -> the same, then J4 (4, 4), tau4 (4,), grad_g (4,)

    A process loads them from the user cache when an earlier one stored them
    (:mod:`~rpm_casadi.model.stored`), instead of building the graphs.
    """
    name = get_mode(mode).name
    return stored_functions(params, name, lambda: functions_of(symbolic_model(params, name)))


def functions_of(s: Symbolic) -> dict[str, ca.Function]:
    """The Functions of :func:`model_functions` from a model; with a parametric model (``s.p`` not
    empty) each takes ``p`` as its last input."""
    q, qd, qdd = s.q, s.qd, s.qdd
    extra = [s.p] if s.p.numel() else []

    def f(name: str, inputs: list[ca.SX], outputs: list[ca.SX], in_names: list[str],
          out_names: list[str]) -> ca.Function:
        # Common-subexpression elimination shrinks the graphs by about a third.
        return ca.Function(name, inputs + extra, [ca.densify(o) for o in ca.cse(outputs)],
                           in_names + ["p"] * len(extra), out_names)

    return {
        "ik": f("ik", [q], [s.d], ["q"], ["d"]),
        "reach": f("reach", [q], [s.radicands, s.reach], ["q"], ["radicands", "reach"]),
        "limits": f("limits", [q], [s.limits], ["q"], ["limits"]),
        "jacobian": f("jacobian", [q], [s.J], ["q"], ["J"]),
        "twist": f("twist", [q], [s.K], ["q"], ["K"]),
        "q4": f("q4", [q], [s.q4], ["q"], ["q4"]),
        "mass": f("mass", [q], [s.M], ["q"], ["M"]),
        "coriolis": f("coriolis", [q, qd], [s.Cqd], ["q", "qd"], ["Cqd"]),
        "gravity": f("gravity", [q], [s.G], ["q"], ["G"]),
        "inverse_dynamics": f("inverse_dynamics", [q, qd, qdd], [s.tau], ["q", "qd", "qdd"], ["tau"]),
        "energy": f("energy", [q, qd], [s.T, s.U], ["q", "qd"], ["T", "U"]),
        "kinematics": f(
            "kinematics", [q, qd, qdd], [s.radicands, s.q4, s.d, s.J, s.tau, s.limits],
            ["q", "qd", "qdd"], ["radicands", "q4", "d", "J", "tau", "limits"],
        ),
        "kinematics4": f(
            "kinematics4", [q, qd, qdd], [s.radicands, s.q4, s.d, s.J, s.tau, s.J4, s.tau4, s.grad_g, s.limits],
            ["q", "qd", "qdd"], ["radicands", "q4", "d", "J", "tau", "J4", "tau4", "grad_g", "limits"],
        ),
    }
