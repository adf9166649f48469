"""An independent numpy reference of the 2PRU-PUU, written from the formulas of docs/model.md.

It shares no code with ``rpm_casadi.model``: positions are the closed forms of the
reading notes, velocities are central finite differences of positions, energies
are summed body by body. Tests compare the CasADi model against it.
"""

from __future__ import annotations

import numpy as np

H_VEL = 1e-6  # step of the directional finite differences (in units of qd * s)


def q4_of(mode: str, q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if mode == "1R2T":
        theta, x, z = q
        return np.array([theta, 0.0, x, z])
    if mode == "2R1T":
        theta, phi, z = q
        return np.array([theta, phi, z * np.tan(theta), z])
    return q.copy()


def rotation(theta: float, phi: float) -> np.ndarray:
    """Eq. (4), written out: R = Ry(theta) Rx(phi)."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    return np.array([[ct, sp * st, st * cp], [0, cp, -sp], [-st, ct * sp, ct * cp]])


def actuators(q4, a: float, L: float) -> np.ndarray:
    """Eq. (6)-(7) as read in docs/model.md, "+" assembly mode."""
    theta, phi, x, z = q4
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    d1 = a * ct - x + np.sqrt(L**2 - (z + a * st) ** 2)
    d2 = a * ct + x + np.sqrt(L**2 - (z - a * st) ** 2)
    d3 = a * cp + np.sqrt(L**2 - (x + a * st * sp) ** 2 - (z + a * ct * sp) ** 2)
    d4 = np.arctan2(x + a * st * sp, z + a * ct * sp)
    return np.array([d1, d2, d3, d4])


def bodies(q4, a: float, L: float) -> dict:
    """Every body point: o', R, B_i (Eq. 5), P_i (Eq. 1), link centres and unit vectors."""
    theta, phi, x, z = q4
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    d = actuators(q4, a, L)
    B = np.array([[x - a * ct, 0, z + a * st], [x + a * ct, 0, z - a * st],
                  [x + a * st * sp, a * cp, z + a * ct * sp]])
    P = np.array([[-d[0], 0, 0], [d[1], 0, 0], [0, d[2], 0]])
    return {"o": np.array([x, 0, z]), "R": rotation(theta, phi), "B": B, "P": P,
            "c": 0.5 * (B + P), "n": (B - P) / L, "d": d}


def _flat(b: dict) -> np.ndarray:
    return np.concatenate([b["o"], b["R"].ravel(), b["c"].ravel(), b["n"].ravel(), b["P"].ravel(), b["d"]])


def energies(mode: str, q, qd, p) -> tuple[float, float]:
    """Kinetic and potential energy from finite-difference velocities of every body."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    b = bodies(q4_of(mode, q), p.a, p.L)
    fp = _flat(bodies(q4_of(mode, q + H_VEL * qd), p.a, p.L))
    fm = _flat(bodies(q4_of(mode, q - H_VEL * qd), p.a, p.L))
    v = (fp - fm) / (2 * H_VEL)
    v_o, Rdot = v[0:3], v[3:12].reshape(3, 3)
    v_c, n_dot, v_P, d_dot = v[12:21].reshape(3, 3), v[21:30].reshape(3, 3), v[30:39].reshape(3, 3), v[39:43]
    S = Rdot @ b["R"].T
    omega = np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2
    omega_b = b["R"].T @ omega
    I_p = np.array(p.I_platform)
    T = 0.5 * p.m_platform * v_o @ v_o + 0.5 * omega_b @ I_p @ omega_b
    for i in range(3):
        T += 0.5 * p.m_links[i] * v_c[i] @ v_c[i] + 0.5 * p.I_links[i] * n_dot[i] @ n_dot[i]
        T += 0.5 * p.m_sliders[i] * v_P[i] @ v_P[i]
    T += 0.5 * p.I_rotor * d_dot[3] ** 2
    U = p.g * (p.m_platform * b["o"][2] + sum(p.m_links[i] * b["c"][i][2] for i in range(3)))
    return float(T), float(U)


def platform_twist(mode: str, q, qd, p) -> np.ndarray:
    """(omega, v) of the platform [rad/s, m/s], finite differences of R and o'."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    bp = bodies(q4_of(mode, q + H_VEL * qd), p.a, p.L)
    bm = bodies(q4_of(mode, q - H_VEL * qd), p.a, p.L)
    R = bodies(q4_of(mode, q), p.a, p.L)["R"]
    S = (bp["R"] - bm["R"]) / (2 * H_VEL) @ R.T
    omega = np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2
    return np.concatenate([omega, (bp["o"] - bm["o"]) / (2 * H_VEL)])


def mass_matrix(mode: str, q, p) -> np.ndarray:
    """M from the reference kinetic energy by polarisation (T is quadratic in qd)."""
    n = len(q)
    E = np.eye(n)
    M = np.zeros((n, n))
    for i in range(n):
        M[i, i] = 2 * energies(mode, q, E[i], p)[0]
    for i in range(n):
        for j in range(i + 1, n):
            Tij = energies(mode, q, E[i] + E[j], p)[0]
            M[i, j] = M[j, i] = Tij - 0.5 * (M[i, i] + M[j, j])
    return M


def grad_potential(mode: str, q, p, h: float = 1e-6) -> np.ndarray:
    """dU/dq by central differences of the reference potential."""
    q = np.asarray(q, float)
    g = np.zeros(len(q))
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = h
        g[i] = (energies(mode, q + e, 0 * q, p)[1] - energies(mode, q - e, 0 * q, p)[1]) / (2 * h)
    return g


def random_poses(mode: str, rng: np.random.Generator, n: int) -> np.ndarray:
    """Seeded random poses well inside the workspace (|theta|, |phi| <= 15 deg, |x| <= 50 mm)."""
    deg = np.pi / 180
    if mode == "1R2T":
        lo, hi = [-15 * deg, -0.05, 0.20], [15 * deg, 0.05, 0.27]
    elif mode == "2R1T":
        lo, hi = [-15 * deg, -15 * deg, 0.20], [15 * deg, 15 * deg, 0.27]
    else:
        lo, hi = [-15 * deg, -15 * deg, -0.05, 0.20], [15 * deg, 15 * deg, 0.05, 0.27]
    return rng.uniform(lo, hi, size=(n, len(lo)))


def splittable(J: np.ndarray, tau: np.ndarray, lo, hi, tol: float = 1e-9) -> np.ndarray:
    """Per sample: whether some F with J^T F = tau lies in [lo, hi]. J (N, 4, 3), tau (N, 3) -> (N,) bool.

    Numpy alone: F = F0 + n lam with F0 the least-squares solution and n spanning the null space of J^T;
    each bound leaves an interval of lam, and they must overlap (to ``tol``).
    """
    ok = np.zeros(len(tau), dtype=bool)
    for k, (Jk, tk) in enumerate(zip(J, tau, strict=True)):
        F0 = np.linalg.lstsq(Jk.T, tk, rcond=None)[0]
        n = np.linalg.svd(Jk.T)[2][-1]
        with np.errstate(divide="ignore"):
            a, b = (lo - F0) / n, (hi - F0) / n
        ok[k] = np.max(np.minimum(a, b)) <= np.min(np.maximum(a, b)) + tol
    return ok
