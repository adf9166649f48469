"""Every check on a motion, with its tolerance: what ``rpm-casadi verify`` prints and plots.

Checks (per mode motion, against the project model's forces of the chosen method):

``full-coordinate``  :mod:`.multibody` at every sample. Where its constraints leave 4
                     DOF (the switch configuration) the only forces that drive it are the
                     zero-reaction ones, so there it is compared with zero-reaction
                     (row ``... at switch``); tolerance ``FORCE_TOL`` x peak |F|.
``pinocchio``        :mod:`.pinocchio_check`, if installed; tolerance
                     ``max(FORCE_TOL, error_bound)`` x peak |F| (its double-precision bound
                     near the switch).
``protocol``         :mod:`.protocol` (impose d1-d3 and f4, recover f1-f3) on every
                     ``PROTOCOL_STRIDE``-th sample (more on a coarsely sampled motion, so that
                     it has at least ``PROTOCOL_MIN_SAMPLES``); compared where its 3-actuator
                     system has a condition number below ``PROTOCOL_COND_MAX`` (the protocol is
                     ill-posed as a 1R2T motion nears the switch); tolerance as above. Where no
                     sample is well posed the row says so ("not applicable") instead of a number.
``power balance``    ``F_model . dd/dt`` against ``d(T + U)/dt`` of the full-coordinate bodies,
                     relative to the peak power; tolerance ``POWER_TOL``.
``forward sim``      :mod:`.simulation`, full-coordinate plant, feedforward + weak PD:
                     tracking error (tolerance ``TRACK_TOL`` rad or m) and feedback share
                     (tolerance ``SHARE_TOL``); and the same motion open loop (drift, reported).

A check that cannot run (Pinocchio not installed, no well-posed protocol sample) is a
row marked ``skipped`` with no error value: it neither passes nor fails the run, and the
last line names it.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...description.parameters import Parameters
from ...distribution.closed_form import DEFAULT_COND_MAX
from ...errors import InputError, RpmError
from ...logs import Progress, progress_bar
from ...trajectories import QuinticMotion
from ..independent.multibody import FullCoordinateModel, reconfigurable_reaction
from ..independent.pinocchio_check import PinocchioModel, available
from .model_forces import model_forces, zero_reaction_forces
from .protocol import adams_protocol
from .simulation import simulate

__all__ = ["FORCE_TOL", "POWER_TOL", "TRACK_TOL", "SHARE_TOL", "PROTOCOL_COND_MAX", "PROTOCOL_STRIDE",
           "PROTOCOL_MIN_SAMPLES", "SIM_STEP_BYTES", "check_sim_steps", "MAX_SIM_BYTES", "STAGES",
           "Check", "MotionReport", "verify_motion", "verify_motions", "format_report"]

_LOG = logging.getLogger(__name__)

#: Memory a forward-simulation step holds [bytes]: the feedforward forces of its two RK4 stage times
#: (a model-force sample each, as ``solve``'s 2 kB) and the states, forces and look-up kept per step.
SIM_STEP_BYTES = 5_000
#: Largest memory the forward simulation of :func:`verify_motion` may take [bytes] (1 GiB).
MAX_SIM_BYTES = 1 << 30

#: Force checks: max |F_model - F_check| / peak |F_model|.
FORCE_TOL = 1e-6
#: Power balance: max |F . dd - dE/dt| / peak |F . dd|.
POWER_TOL = 1e-6
#: Forward simulation: RK4 at 200 steps a motion puts the discretisation error at ~1e-7
#: (rad, m) and the feedback it calls for at ~1e-5 of the feedforward; a 20 % platform
#: mass error gives 1e-3 rad and 8 %. The tolerances sit between, with margin.
TRACK_TOL = 1e-5
SHARE_TOL = 1e-3
#: The protocol is compared where its 3 x 3 force system is better conditioned than this.
PROTOCOL_COND_MAX = 1e4
#: The protocol runs on every PROTOCOL_STRIDE-th sample (plus the last) ...
PROTOCOL_STRIDE = 10
#: ... or on more, so that at least this many samples are used (all if the motion has fewer).
PROTOCOL_MIN_SAMPLES = 10


@dataclass
class Check:
    """One row: name, max |error| per actuator (4,) or a scalar, tolerance, pass.

    A ``skipped`` check did not run (``error`` is then meaningless, ``note`` says why): it
    is shown as skipped and does not count as a failure (:attr:`passed` is True).
    """

    name: str
    error: np.ndarray
    tolerance: float
    unit: str
    note: str = ""
    skipped: bool = False

    @property
    def passed(self) -> bool:
        return self.skipped or bool(np.all(np.asarray(self.error) <= self.tolerance))


@dataclass
class MotionReport:
    """All checks on one mode motion, and the series the figure needs."""

    mode: str
    t: np.ndarray
    F_model: np.ndarray
    F_full: np.ndarray
    checks: list = field(default_factory=list)
    F_pin: np.ndarray | None = None
    protocol_t: np.ndarray | None = None
    F_protocol: np.ndarray | None = None
    switch: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)


#: Steps of the progress bar a motion advances (one a stage of :func:`verify_motion`).
STAGES = 6


def verify_motion(motion: QuinticMotion, *, params: Parameters | None = None, method: str = "pinv",
                  weights: ArrayLike | None = None, rate: float = 1000.0, sim_steps: int = 200,
                  pinocchio: bool = True, simulate_open_loop: bool = True, cond_max: float = DEFAULT_COND_MAX,
                  progress: bool = False) -> MotionReport:
    """Run every check on one QuinticMotion (see the module docstring).

    ``cond_max`` is passed to the model's forces (the largest accepted condition number of
    ``J^T W^-1 J``). ``progress`` draws a bar of the checks on a terminal (:mod:`rpm_casadi.logs`).
    """
    with progress_bar(STAGES, desc=f"verify {motion.mode.name}", progress=progress, unit="check") as bar:
        return _verify_motion(motion, bar, params=params, method=method, weights=weights, rate=rate,
                              sim_steps=sim_steps, pinocchio=pinocchio, simulate_open_loop=simulate_open_loop,
                              cond_max=cond_max)


def verify_motions(motions: Sequence[QuinticMotion], *, progress: bool = False, **options: Any) -> list[MotionReport]:
    """:func:`verify_motion` of each motion (same keyword options), with one progress bar over all."""
    with progress_bar(STAGES * len(motions), desc="verify", progress=progress, unit="check") as bar:
        return [_verify_motion(m, bar, **options) for m in motions]


def check_sim_steps(steps: object, option: str = "sim_steps") -> None:
    """Raise :class:`InputError` unless ``steps`` is a whole number >= 1 whose simulation fits :data:`MAX_SIM_BYTES`."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise InputError(f"{option} must be a positive integer, got {steps!r}")
    need = int(steps) * SIM_STEP_BYTES
    if need > MAX_SIM_BYTES:
        raise InputError(f"{option} = {steps} RK4 steps would need about {need / 1e9:.3g} GB "
                         f"({SIM_STEP_BYTES} bytes a step); the limit is {MAX_SIM_BYTES / 2**30:g} GiB, "
                         f"about {MAX_SIM_BYTES // SIM_STEP_BYTES} steps")


def _stage(bar: Progress, what: str) -> None:
    bar.update(1)
    _LOG.debug("verify: %s done", what)


def _verify_motion(motion: QuinticMotion, bar: Progress, *, params: Parameters | None = None, method: str = "pinv",
                   weights: ArrayLike | None = None, rate: float = 1000.0, sim_steps: int = 200,
                   pinocchio: bool = True, simulate_open_loop: bool = True,
                   cond_max: float = DEFAULT_COND_MAX) -> MotionReport:
    check_sim_steps(sim_steps)
    traj = motion.sample(rate)
    mode, t, q, qd, qdd = motion.mode.name, traj.t, traj.q, traj.qd, traj.qdd
    Fm = model_forces(mode, q, qd, qdd, method=method, weights=weights, params=params, cond_max=cond_max)
    peak = float(np.max(np.abs(Fm)))
    tol = FORCE_TOL * peak
    fc = FullCoordinateModel(params)
    res = fc.solve(mode, q, qd, qdd, method=method, weights=weights)
    rep = MotionReport(mode=mode, t=t, F_model=Fm, F_full=res.F)
    four = res.dof == 4
    three = ~four
    if three.any():
        rep.checks.append(Check("full-coordinate", np.max(np.abs(res.F - Fm)[three], axis=0), tol, "N"))
    if four.any():
        Fz = zero_reaction_forces(mode, q[four], qd[four], qdd[four], params=params)
        rep.checks.append(Check("full-coordinate at switch vs zero-reaction",
                                np.max(np.abs(res.F[four] - Fz), axis=0), tol, "N",
                                note=f"{int(four.sum())} sample(s) with 4 DOF"))
        rep.switch = {"t": t[four], "F_full": res.F[four], "F_model": Fm[four], "F_zero_reaction": Fz,
                      "mu_model": _model_reaction(fc, mode, q, qd, qdd, Fm)}
    else:
        rep.switch = {"mu_model": _model_reaction(fc, mode, q, qd, qdd, Fm)}
    rep.switch["t_all"] = t
    _stage(bar, "full-coordinate model")
    if pinocchio and available():
        pm = PinocchioModel(params, zero_reaction=(method == "zero-reaction"))
        pr = pm.solve(mode, q, qd, qdd, method=method, weights=weights)
        rep.F_pin = pr.F
        ref = np.where(four[:, None], res.F, Fm)     # at the switch: the 4-DOF forces
        err = np.abs(pr.F - ref) / peak
        bound = np.maximum(FORCE_TOL, pr.error_bound)
        worst = np.max(err / bound[:, None], axis=0)
        rep.checks.append(Check("pinocchio (error / own bound)", worst, 1.0, "",
                                note=f"max |dF| {np.max(err) * peak:.2e} N; bound max(1e-6, eps/sigma4)"))
    elif pinocchio:
        rep.checks.append(Check("pinocchio", np.full(4, np.nan), 1.0, "", note="pin not installed", skipped=True))
    _stage(bar, "pinocchio")
    stride = max(1, min(PROTOCOL_STRIDE, len(t) // PROTOCOL_MIN_SAMPLES))
    idx = np.unique(np.append(np.arange(0, len(t), stride), len(t) - 1))
    prot = adams_protocol(fc, mode, q[idx], qd[idx], qdd[idx], Fm[idx], params)
    ok = (prot.condition_number <= PROTOCOL_COND_MAX) & (res.dof[idx] == 3)
    rep.protocol_t, rep.F_protocol = t[idx][ok], prot.F[ok]  # only the well-posed samples are shown
    if ok.any():
        skipped = t[idx][~ok]
        if len(skipped) == 0:
            note = f"{len(idx)} samples"
        else:
            lo, hi = skipped.min(), skipped.max()
            when = f"at t = {lo:.4g} s" if f"{lo:.4g}" == f"{hi:.4g}" else f"for t in [{lo:.4g}, {hi:.4g}] s"
            note = f"{int(ok.sum())}/{len(idx)} samples; ill-posed (cond > {PROTOCOL_COND_MAX:.0e}) {when}"
        rep.checks.append(Check("protocol (f1-f3 from d1-d3, f4)", np.max(np.abs(prot.F - Fm[idx])[ok], axis=0)[:3],
                                tol, "N", note=note))
    else:  # e.g. a 1R2T motion sampled only near the switch: d1-d3 do not fix the pose there
        rep.checks.append(Check("protocol (f1-f3 from d1-d3, f4)", np.full(3, np.nan), tol, "N", skipped=True,
                                note=f"not applicable: none of the {len(idx)} samples is well posed "
                                     f"(cond <= {PROTOCOL_COND_MAX:.0e}, 3 DOF)"))
    _stage(bar, "protocol")
    dd = np.einsum("nak,nk->na", fc.actuator_map(len(t)), res.kinematics.V)
    power = np.einsum("na,na->n", Fm, dd)
    scale = max(float(np.max(np.abs(power))), 1e-300)
    rep.checks.append(Check("power balance (F_model . dd vs dE/dt)",
                            np.array([np.max(np.abs(power - res.energy_rate)) / scale]), POWER_TOL, "rel"))
    _stage(bar, "power balance")
    sim = simulate(motion, params=params, method=method, weights=weights, steps=sim_steps, cond_max=cond_max)
    rep.checks.append(Check("forward sim: tracking error", np.array([np.max(sim.tracking_error)]), TRACK_TOL,
                            "rad|m"))
    rep.checks.append(Check("forward sim: feedback share", np.array([sim.feedback_share]), SHARE_TOL, ""))
    _stage(bar, "closed-loop simulation")
    if simulate_open_loop:  # the fast (td = 0.5 s) version of the motion, feedforward only
        fast = QuinticMotion(motion.mode, motion.start, motion.end, duration=min(motion.duration, 0.5), t0=motion.t0)
        try:
            ol = simulate(fast, params=params, method=method, weights=weights, steps=sim_steps, feedback=False,
                          cond_max=cond_max)
            drift, note = float(np.max(ol.tracking_error)), f"td = {fast.duration:g} s"
        except RpmError as exc:
            drift, note = np.inf, f"diverged: {exc}"
        rep.checks.append(Check("open loop: drift (reported)", np.array([drift]), np.inf, "rad|m", note=note))
    _stage(bar, "open-loop simulation")
    return rep


def _model_reaction(fc: FullCoordinateModel, mode: str, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                    Fm: np.ndarray) -> np.ndarray:
    """mu [N m] the rigid mechanism's reconfigurable joint must carry under the model's forces."""
    km = fc.kinematics(mode, q, qd, qdd)
    _, tau4, J4, c = fc.generalised(km)
    return reconfigurable_reaction(J4, tau4, c, Fm)


def format_report(reports: Sequence[MotionReport], header: str) -> str:
    """The printed table."""
    lines = [header, f"  {'mode':<5} {'check':<44} {'f1':>9} {'f2':>9} {'f3':>9} {'f4':>9}  {'tol':>9}  ok"]
    for rep in reports:
        for c in rep.checks:
            e = np.atleast_1d(c.error)
            if c.skipped:
                lines.append(f"  {rep.mode:<5} {c.name:<44} {'-':>9}{' ' * 30}  {'-':>9}  skipped  ({c.note})")
                continue
            vals = " ".join(f"{v:9.2e}" for v in e) if len(e) > 1 else f"{e[0]:9.2e}"
            if len(e) == 3:
                vals += " " * 10
            if len(e) == 1:
                vals = vals + " " * 30
            tol = "-" if not np.isfinite(c.tolerance) else f"{c.tolerance:9.2e}"
            mark = "" if not np.isfinite(c.tolerance) else ("yes" if c.passed else "NO")
            lines.append(f"  {rep.mode:<5} {c.name:<44} {vals}  {tol:>9}  {mark}" + (f"  ({c.note})" if c.note else ""))
    sw = [r for r in reports if "F_full" in r.switch]
    for rep in sw:
        s = rep.switch
        d_model = np.max(np.abs(s["F_model"] - s["F_zero_reaction"]))
        lines.append(f"  switch ({rep.mode}, t = {s['t'][0]:g} s): model "
                     f"F - zero-reaction = {d_model:.3e} N (max over actuators); "
                     f"full-coordinate F - zero-reaction = {np.max(np.abs(s['F_full'] - s['F_zero_reaction'])):.1e} N")
    for rep in reports:
        mu, t = rep.switch["mu_model"], rep.switch["t_all"]
        near = [k for k in (1, 2, 10, 100) if k < len(t)]
        pick = [len(t) - 1 - k for k in near] if rep.mode == "1R2T" else near
        parts = ", ".join(f"t={t[k]:.4g}s: {mu[k]:.3g}" for k in pick)
        lines.append(f"  {rep.mode} reaction of U3 under the model's forces near the switch [N m]: {parts}")
    skipped = sorted({f"{r.mode} {c.name}" for r in reports for c in r.checks if c.skipped})
    tail = f" (skipped: {', '.join(skipped)})" if skipped else ""
    lines.append(("PASS: every check run is within its tolerance" if all(r.passed for r in reports)
                  else "FAIL: some check exceeds its tolerance") + tail)
    return "\n".join(lines)
