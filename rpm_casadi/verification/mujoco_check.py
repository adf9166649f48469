"""The MuJoCo check: the exported model in a simulator that no one here wrote, driven by the toolkit's forces.

Needs the optional extra ``mujoco`` (``pip install 'rpm-casadi[mujoco]'``). For each mode's paper
motion, on the MJCF of :func:`rpm_casadi.export.to_mjcf` (or any MJCF with the same names):

``hold``     at the motion's middle pose, at rest, ``ctrl`` = the toolkit's static forces for
             :data:`HOLD_TIME`: the largest displacement of o' (site ``platform``) must stay below
             :data:`HOLD_TOL`;
``sink``     the same with ``ctrl = 0``: o' must sink by more than :data:`SINK_MIN` (the forces are
             what holds it up, not the model's constraints or its limits);
``PD share`` along the motion, ``ctrl = F_model(t) + F_pd``, a weak PD on d1..d4 towards the
             motion's ``d(t)``: ``F_pd = Lambda0 (wn^2 e + 2 zeta wn de/dt)``, ``e = d(t) - d``, with
             ``Lambda0 = J^+T M J^+`` the toolkit's actuator-space inertia at the start pose and the
             harness's ``wn = 2 pi 5 Hz``, ``zeta = 1`` (:mod:`.harness.simulation`): the same feedback
             as the full-coordinate forward simulation, in actuator space. Under constant forces the
             mechanism is unstable (it is held up like an inverted pendulum, growth rates up to about
             16 /s), so some feedback is needed; the largest PD force per actuator over the largest
             feedforward force must stay below :data:`SHARE_TOL` (a wrong mass in the model makes it
             large);
``tracking`` the largest |d - d(t)| along the motion [m, rad], below :data:`TRACK_TOL`;
``closure``  the largest opening of the two loop closures (distance of the ``connect`` sites) over
             all of the above, below :data:`CLOSURE_TOL` [m].

Without a mode given both paper motions are checked (the paper scenario's phases), each in its own
simulation from its start pose at rest, with the mode's lock (equality ``lock_1R2T`` or
``lock_2R1T``) switched on and the other off.

The settings the tolerances were measured with are :class:`~rpm_casadi.export.MujocoSettings`'
defaults (time step 0.5 ms, ``implicitfast``, closures with ``solref = (1 ms, 1)`` and
``solimp = (0.9999, 0.9999, 1 mm, 0.5, 2)``); see docs/export.md for the figures.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..description.parameters import Parameters
from ..errors import InputError, RpmError
from ..export import ACTUATED, MujocoSettings, mjcf_state, to_mjcf
from ..logs import progress_bar
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..trajectories import PAPER_DURATION, paper_motion
from ..trajectories.protocol import MotionLike
from .harness.simulation import DEFAULT_WN, DEFAULT_ZETA

__all__ = ["MUJOCO_MISSING", "HOLD_TIME", "HOLD_TOL", "SINK_MIN", "SHARE_TOL", "TRACK_TOL", "CLOSURE_TOL",
           "MujocoCheck", "MujocoTrack", "MujocoReport", "mujoco_available", "verify_mujoco"]

LOGGER = logging.getLogger(__name__)

#: Message when the optional extra is not installed.
MUJOCO_MISSING = "MuJoCo is not installed: pip install 'rpm-casadi[mujoco]' (package mujoco)"

#: Duration of the hold and sink tests [s].
HOLD_TIME = 0.2
#: Hold: largest displacement of o' under the static forces [m].
HOLD_TOL = 1e-6
#: Sink: o' must drop by more than this without forces [m].
SINK_MIN = 0.01
#: PD share: largest PD force over largest feedforward force, per actuator.
SHARE_TOL = 0.01
#: Tracking: largest |d - d(t)| [m for d1-d3, rad for d4].
TRACK_TOL = 1e-3
#: Loop closures: largest distance between the sites of a connect [m].
CLOSURE_TOL = 1e-6


def mujoco_available() -> bool:
    """True if ``import mujoco`` works."""
    return _mujoco(required=False) is not None


def _mujoco(required: bool = True) -> Any:
    """The ``mujoco`` module; if it is missing, an RpmError naming the extra (None if not ``required``)."""
    try:
        import mujoco
    except ImportError as exc:
        if required:
            raise RpmError(MUJOCO_MISSING) from exc
        return None
    return mujoco


@dataclass(frozen=True)
class MujocoCheck:
    """One row of the report.

    ``value`` is a scalar or one value per actuator (4,); the check passes when every value is at
    most ``tolerance`` (at least, for ``at_least``).
    """

    mode: str
    name: str
    value: np.ndarray
    tolerance: float
    unit: str
    at_least: bool = False

    @property
    def passed(self) -> bool:
        v = np.atleast_1d(self.value)
        return bool(np.all(v >= self.tolerance) if self.at_least else np.all(v <= self.tolerance))


@dataclass(frozen=True)
class MujocoTrack:
    """One motion in MuJoCo: t (N,) [s]; d, d_ref (N, 4) [m, m, m, rad]; F_ff, F_pd (N, 4) [N, N, N, N m];
    closure (N,) [m]."""

    mode: str
    t: np.ndarray
    d: np.ndarray
    d_ref: np.ndarray
    F_ff: np.ndarray
    F_pd: np.ndarray
    closure: np.ndarray


@dataclass(frozen=True)
class MujocoReport:
    """Every check (:class:`MujocoCheck`), the motions as simulated, and the settings of the model."""

    checks: tuple[MujocoCheck, ...]
    tracks: tuple[MujocoTrack, ...]
    timestep: float
    duration: float

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def format(self) -> str:
        """The printed table."""
        lines = [f"MuJoCo check: time step {self.timestep:g} s, paper motions of td = {self.duration:g} s",
                 f"  {'mode':<5} {'check':<40} {'f1':>9} {'f2':>9} {'f3':>9} {'f4':>9}  {'tol':>9}  ok"]
        for c in self.checks:
            v = np.atleast_1d(c.value)
            vals = " ".join(f"{x:9.2e}" for x in v) if len(v) > 1 else f"{v[0]:9.2e}" + " " * 30
            tol = (">=" if c.at_least else "") + f"{c.tolerance:.2e}"
            lines.append(f"  {c.mode:<5} {c.name + ' [' + c.unit + ']':<40} {vals}  {tol:>9}  "
                         + ("yes" if c.passed else "NO"))
        lines.append("PASS: the model holds, sinks without forces and follows the motions" if self.passed
                     else "FAIL: some MuJoCo check exceeds its tolerance")
        return "\n".join(lines)


class _Sim:
    """A loaded model with the indices the check needs."""

    def __init__(self, xml: str) -> None:
        mj = self.mj = _mujoco()
        try:
            self.model = mj.MjModel.from_xml_string(xml)
        except ValueError as exc:
            raise InputError(f"MuJoCo cannot load the model: {exc}") from exc
        m = self.model
        self.data = mj.MjData(m)
        try:
            self.qadr = np.array([m.joint(j).qposadr[0] for j in ACTUATED])
            self.vadr = np.array([m.joint(j).dofadr[0] for j in ACTUATED])
            self.act = np.array([m.actuator(f"f{i + 1}").id for i in range(4)])
            self.site = m.site("platform").id
        except KeyError as exc:
            raise InputError(f"the model lacks an element the check needs (joints d1..d4, motors f1..f4, "
                             f"site platform): {exc}") from exc
        pairs = [(m.eq_obj1id[k], m.eq_obj2id[k]) for k in range(m.neq)
                 if m.eq_type[k] == mj.mjtEq.mjEQ_CONNECT and m.eq_objtype[k] == mj.mjtObj.mjOBJ_SITE]
        self.closures = np.array(pairs, dtype=int).reshape(-1, 2)
        self.locks = {name: m.equality(name).id for name in ("lock_1R2T", "lock_2R1T")
                      if _has(m, mj.mjtObj.mjOBJ_EQUALITY, name)}

    def reset(self, qpos: np.ndarray) -> None:
        d = self.data
        self.mj.mj_resetData(self.model, d)
        if len(qpos) != self.model.nq:
            raise InputError(f"the model has {self.model.nq} coordinates, the export's tree 9: not an rpm-casadi MJCF")
        d.qpos[:] = qpos
        self.mj.mj_forward(self.model, d)

    def select(self, mode: str) -> None:
        """Switch the mode locks (if the model has them) to ``mode``."""
        for name, k in self.locks.items():
            self.data.eq_active[k] = name == f"lock_{mode}"

    def closure(self) -> float:
        x = self.data.site_xpos
        return float(np.max(np.linalg.norm(x[self.closures[:, 0]] - x[self.closures[:, 1]], axis=1), initial=0.0))

    def run(self, F: np.ndarray, ref: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
            bar: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step len(F) times with ctrl = F[k] (+ PD, ``ref = (d_ref, dd_ref, Lambda0)``); (d, F_pd, closure, o')
        at each step (before it)."""
        mj, m, d = self.mj, self.model, self.data
        n = len(F)
        wn, zeta = DEFAULT_WN, DEFAULT_ZETA
        ds, pd, clo, o = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros(n), np.zeros((n, 3))
        ctrl = np.zeros(m.nu)
        for k in range(n):
            ds[k] = d.qpos[self.qadr]
            if ref is not None:
                e, de = ref[0][k] - ds[k], ref[1][k] - d.qvel[self.vadr]
                pd[k] = ref[2] @ (wn * wn * e + 2 * zeta * wn * de)
            ctrl[self.act] = F[k] + pd[k]
            d.ctrl[:] = ctrl
            clo[k], o[k] = self.closure(), d.site_xpos[self.site]
            mj.mj_step(m, d)
            if k % 500 == 499:
                bar.update(500)
        bar.update(n % 500)
        if not np.all(np.isfinite(d.qpos)):
            raise RpmError("the MuJoCo simulation diverged (non-finite state)")
        return ds, pd, clo, o


def _has(m: Any, objtype: Any, name: str) -> bool:
    mj = _mujoco()
    return bool(mj.mj_name2id(m, objtype, name) >= 0)


def _motions(mech: MechanismLike | None, params: Parameters | None, duration: float) -> list[Mechanism | MotionLike]:
    """[mechanism, motion, mechanism, motion, ...] for the checks."""
    if mech is None:
        return [x for mode in ("1R2T", "2R1T") for x in (Mechanism(mode, params), paper_motion(mode, duration))]
    m = as_mechanism(mech, params=params)
    if m.mode.name not in ("1R2T", "2R1T"):
        raise InputError(f"the MuJoCo check runs the paper's motions, of 1R2T or 2R1T, not {m.mode.name}")
    return [m, paper_motion(m.mode.name, duration)]


def _hold(sim: _Sim, mech: Mechanism, motion: MotionLike, bar: Any) -> list[MujocoCheck]:
    """The hold and sink rows at the motion's middle pose."""
    q = motion.evaluate(np.array([motion.t0 + motion.duration / 2]))[0][0]
    F = mech.forces(q, np.zeros_like(q), np.zeros_like(q))
    n = int(round(HOLD_TIME / sim.model.opt.timestep))
    mode = mech.mode.name
    out, clo = [], 0.0
    for name, ctrl in (("hold", F), ("sink", np.zeros(4))):
        sim.reset(mjcf_state(mech, q))
        sim.select(mode)
        _, _, c, o = sim.run(np.repeat(ctrl[None], n + 1, axis=0), None, bar)
        if name == "hold":
            out.append(MujocoCheck(mode, f"hold {HOLD_TIME:g} s, static F: drift of o'",
                                   np.array(np.max(np.linalg.norm(o - o[0], axis=1))), HOLD_TOL, "m"))
            clo = float(c.max())
        else:
            out.append(MujocoCheck(mode, f"sink {HOLD_TIME:g} s, F = 0: drop of o'", np.array(o[0, 2] - o[-1, 2]),
                                   SINK_MIN, "m", at_least=True))
    return out + [MujocoCheck(mode, "hold: loop closure error", np.array(clo), CLOSURE_TOL, "m")]


def _track(sim: _Sim, mech: Mechanism, motion: MotionLike, bar: Any) -> MujocoTrack:
    dt = sim.model.opt.timestep
    n = int(round(motion.duration / dt))
    t = np.minimum(motion.t0 + dt * np.arange(n), motion.t_end)
    q, qd, qdd = motion.evaluate(t)
    F = mech.forces(q, qd, qdd)
    d_ref = mech.ik(q)
    J = mech.jacobian(q)
    dd_ref = np.einsum("nij,nj->ni", J, qd)
    Jp = np.linalg.pinv(J[0])                                   # (n, 4)
    lam = Jp.T @ mech.mass_matrix(q[0]) @ Jp                    # actuator-space inertia at the start
    sim.select(mech.mode.name)
    ds, pd, clo, _ = sim.run(F, (d_ref, dd_ref, lam), bar)
    return MujocoTrack(mode=mech.mode.name, t=t, d=ds, d_ref=d_ref, F_ff=F, F_pd=pd, closure=clo)


def verify_mujoco(mech: MechanismLike | None = None, *, params: Parameters | None = None,
                  duration: float = PAPER_DURATION, xml: str | None = None, settings: MujocoSettings | None = None,
                  progress: bool = False) -> MujocoReport:
    """Run the MuJoCo check (see the module docstring) and return its report.

    Parameters
    ----------
    mech : Mechanism or mode name, optional
        The mode whose paper motion to check (a mode builds a Mechanism with ``params``); None: the
        paper scenario, 1R2T then 2R1T through the switch.
    duration : float [s]
        td of each paper motion (default 5 s; the tests use 0.5 s).
    xml : str, optional
        The MJCF to check (names as :func:`rpm_casadi.export.to_mjcf` writes them); default the export of
        the mechanism with ``settings``. The forces always come from the toolkit's model (``params``).
    progress : bool
        Draw a progress bar over the simulation steps on a terminal.

    Returns
    -------
    MujocoReport
        ``.passed``, ``.format()`` (the table ``rpm-casadi verify --mujoco`` prints), the rows and the
        simulated motions.
    """
    if not (isinstance(duration, (int, float)) and np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be a positive number of seconds, got {duration!r}")
    seq = _motions(mech, params, float(duration))
    pairs: Sequence[tuple[Any, Any]] = list(zip(seq[::2], seq[1::2], strict=True))
    first: Mechanism = pairs[0][0]
    sim = _Sim(to_mjcf(first, settings=settings) if xml is None else xml)
    dt = sim.model.opt.timestep
    hold_steps = 2 * (int(round(HOLD_TIME / dt)) + 1)
    total = sum(hold_steps + int(round(m.duration / dt)) for _, m in pairs)
    checks: list[MujocoCheck] = []
    tracks: list[MujocoTrack] = []
    with progress_bar(total, desc="mujoco", progress=progress, unit="step") as bar:
        for mech_k, motion in pairs:
            checks += _hold(sim, mech_k, motion, bar)
        for mech_k, motion in pairs:
            sim.reset(mjcf_state(mech_k, motion.evaluate(np.array([motion.t0]))[0][0]))
            tracks.append(_track(sim, mech_k, motion, bar))
    for tr in tracks:
        share = np.abs(tr.F_pd).max(axis=0) / np.maximum(np.abs(tr.F_ff).max(axis=0), 1e-300)
        checks += [
            MujocoCheck(tr.mode, "paper motion: PD force / feedforward", share, SHARE_TOL, "-"),
            MujocoCheck(tr.mode, "paper motion: tracking error |d - d(t)|", np.abs(tr.d - tr.d_ref).max(axis=0),
                        TRACK_TOL, "m, rad"),
            MujocoCheck(tr.mode, "paper motion: loop closure error", np.array(tr.closure.max()), CLOSURE_TOL, "m"),
        ]
    report = MujocoReport(checks=tuple(checks), tracks=tuple(tracks), timestep=dt, duration=float(duration))
    LOGGER.info("MuJoCo check: %s", "pass" if report.passed else "FAIL")
    return report
