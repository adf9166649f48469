"""The work of ``rpm-casadi track TRAJ.csv`` (its parser: :mod:`.track_cmd`): closed-loop tracking of a
trajectory (or a scenario) on a mismatched plant."""

from __future__ import annotations

import argparse
import csv
import io
import os
import tempfile

import numpy as np

from ..control import (
    PlantSetup,
    ScenarioTrackResult,
    TrackFigures,
    TrackingController,
    TrackResult,
    sampled_motion,
    track,
)
from ..description.modes import Q4_NAMES
from ..description.parameters import Parameters, load_parameters
from ..distribution.force_split import ForceSplit
from ..drives import load_drives
from ..errors import InputError
from ..io.inputs import MOTION_FILE_LIMIT, read_input_bytes
from ..mechanism import Mechanism
from ..plotting.backend import new_figure, save_figure
from ..trajectories.protocol import Scenario
from ..trajectories.trajectory import Trajectory
from .checks import check_rate
from .motion_files import load_trajectory
from .outputs import check_outputs, load_params, write_outputs
from .units import is_bare_number, parse_floats, parse_quantity, parse_weights

__all__ = ["run", "track_csv_text"]


def _fmt(v: float) -> str:
    return repr(float(v))


def _q4_rates(r: TrackResult, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose and rates in q4 = (theta, phi, x, z) (K, 4), by the mode's map and central differences."""
    def q4(x: np.ndarray) -> np.ndarray:
        return np.stack([np.broadcast_to(np.asarray(v, dtype=float), (len(x),))
                         for v in r.mode.to_q4(x.T, np.tan)], axis=1)

    h = 1e-6
    return q4(q), (q4(q + h * qd) - q4(q - h * qd)) / (2 * h)


def track_csv_text(result: TrackResult | ScenarioTrackResult) -> str:
    """``t,mode``, the reference (``*_ref``), the plant's pose and rates, ``f1..f4`` applied, ``saturated``,
    ``reaction`` and, with plant drives, ``w1..w4``, ``tm1..tm4``. A scenario is written in the four
    coordinates q4 = (theta, phi, x, z) (as ``solve`` writes one); one mode in its own coordinates."""
    phases = result.phases if isinstance(result, ScenarioTrackResult) else (result,)
    four = isinstance(result, ScenarioTrackResult)
    c = Q4_NAMES if four else phases[0].mode.coordinates
    drives = phases[0].tm is not None
    head = (["t", "mode"] + [f"{x}_ref" for x in c] + [f"d{x}_ref" for x in c] + list(c) + [f"d{x}" for x in c]
            + ["f1", "f2", "f3", "f4", "saturated", "reaction"]
            + (["w1", "w2", "w3", "w4", "tm1", "tm2", "tm3", "tm4"] if drives else []))
    lines = [",".join(head)]
    for r in phases:
        ok = np.all(np.isfinite(r.q), axis=1)
        stop = int(np.argmin(ok)) if not ok.all() else len(r.t)
        cols = [(r.q_ref, r.qd_ref, r.q, r.qd)]
        if four:
            cols = [(*_q4_rates(r, r.q_ref[:stop], r.qd_ref[:stop]), *_q4_rates(r, r.q[:stop], r.qd[:stop]))]
        qr, qdr, q, qd = cols[0]
        for k in range(stop):
            nums = [_fmt(v) for v in (*qr[k], *qdr[k], *q[k], *qd[k], *r.F[k])]
            tail = [str(int(r.saturated[k])), _fmt(r.reaction[k])]
            if drives:
                assert r.w is not None and r.tm is not None
                tail += [_fmt(v) for v in (*r.w[k], *r.tm[k])]
            lines.append(",".join([_fmt(r.t[k]), r.mode.name, *nums, *tail]))
    return "\n".join(lines) + "\n"


def _render(result: TrackResult | ScenarioTrackResult, path: str, fmt: str) -> None:
    phases = result.phases if isinstance(result, ScenarioTrackResult) else (result,)
    fig = new_figure(figsize=(8, 7), layout="constrained")  # (matplotlib imported only here: --no-plot runs without)
    axes = fig.subplots(2, 1, sharex=True)
    colours: dict[str, str] = {}
    for r in phases:
        ok = np.all(np.isfinite(r.q), axis=1)
        for j, name in enumerate(r.mode.coordinates):
            angle = name in ("theta", "phi")
            scale, unit = (np.degrees(1.0), "deg") if angle else (1e3, "mm")
            label = f"{name} [{unit}]"
            line, = axes[0].plot(r.t[ok], (r.q[ok, j] - r.q_ref[ok, j]) * scale, color=colours.get(label),
                                 label=None if label in colours else label)
            colours.setdefault(label, line.get_color())
        for i in range(4):
            label = f"f{i + 1}" + (" [N m]" if i == 3 else " [N]")
            line, = axes[1].plot(r.t[ok], r.F[ok, i], color=colours.get(label),
                                 label=None if label in colours else label)
            colours.setdefault(label, line.get_color())
            axes[1].plot(r.t[ok], r.F_ff[ok, i], "--", color=line.get_color(), lw=0.8)
    for r in phases[1:]:
        for ax in axes:
            ax.axvline(r.t[0], color="0.5", lw=0.8, ls=":")
    axes[0].set_ylabel("tracking error")
    axes[0].legend()
    axes[1].set_ylabel("applied (solid) and feedforward (dashed)")
    axes[1].set_xlabel("t [s]")
    axes[1].legend()
    loop = "closed" if phases[0].closed_loop else "open"
    fig.suptitle(f"{' -> '.join(r.mode.name for r in phases)} {loop} loop")
    save_figure(fig, path, fmt)


def _summary(name: str, f: TrackFigures, coords: tuple[str, ...]) -> list[str]:
    out = [f"{name}:" + (f" left the workspace at t = {f.diverged_at:.4g} s" if f.diverged_at is not None else "")]
    for j, c in enumerate(coords):
        angle = c in ("theta", "phi")
        s, u = (np.degrees(1.0), "deg") if angle else (1e3, "mm")
        out.append(f"  {c:<6} error max {f.error_max[j] * s:.4g} {u}, RMS {f.error_rms[j] * s:.4g} {u}")
    res = "no reserve" if f.reserve_used is None else f"{f.reserve_used:.3g} of the reserve used"
    out.append(f"  feedback share {f.feedback_share:.3g}, saturated samples {f.saturated}, {res}")
    return out


def _split_modes(path: str) -> list[tuple[str, str]] | None:
    """A file whose ``mode`` column names several modes: (mode, CSV text of its rows) in order; else None."""
    text = read_input_bytes(path, limit=MOTION_FILE_LIMIT, what="TRAJ.csv").decode("utf-8-sig", errors="replace")
    rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r and any(c.strip() for c in r)]
    if not rows or "mode" not in [c.strip().lower() for c in rows[0]]:
        return None
    k = [c.strip().lower() for c in rows[0]].index("mode")
    groups: list[tuple[str, list[list[str]]]] = []
    for row in rows[1:]:
        name = row[k].strip().upper() if k < len(row) else ""
        if not groups or groups[-1][0] != name:
            groups.append((name, []))
        groups[-1][1].append(row)
    if len(groups) < 2:
        return None
    out = []
    for name, body in groups:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows([rows[0], *body])
        out.append((name, buf.getvalue()))
    return out


def _reference(path: str, params: Parameters) -> Trajectory | Scenario:
    """The reference of TRAJ.csv: one Trajectory, or a Scenario of one phase per run of rows of one mode."""
    parts = _split_modes(path)
    if parts is None:
        motion, _ = load_trajectory(path, None, params)
        return motion
    phases = []
    with tempfile.TemporaryDirectory(prefix="rpm_track.") as tmp:
        for i, (name, text) in enumerate(parts):
            part = os.path.join(tmp, f"{os.path.basename(path)}.phase{i + 1}-{name}.csv")
            with open(part, "w", encoding="utf-8") as fh:
                fh.write(text)
            traj, _ = load_trajectory(part, None, params)
            phases.append(sampled_motion(traj))
    return Scenario(phases)


def run(args: argparse.Namespace) -> int:
    fmt = check_outputs(args)
    check_rate(args.rate)
    params = load_params(args)
    plant_params = load_parameters(args.plant_params) if args.plant_params else None
    drives = load_drives(args.plant_drives) if args.plant_drives else None
    payload = parse_quantity(args.payload, "kg", "--payload")
    if not is_bare_number(args.noise):
        raise InputError(f"--noise is one bare SI number for every coordinate (m and rad alike, m/s and rad/s for "
                         f"the rates), got {args.noise!r}")
    noise = float(args.noise)
    setup = PlantSetup(params=plant_params, payload=payload, drives=drives, noise=noise,
                       delay=args.delay, substeps=args.substeps, seed=args.seed)
    motion = _reference(args.trajectory, params)
    fmin = parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True) if args.fmin else None
    fmax = parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True) if args.fmax else None
    method = args.method or ("exact" if (fmin or fmax) else "pinv")
    weights = parse_weights(args.weights) if args.weights else None
    split = ForceSplit(method, weights=weights, fmin=fmin, fmax=fmax)
    first = motion[0] if isinstance(motion, Scenario) else motion
    if first.mode is None:
        raise InputError(f"{args.trajectory}: the trajectory has no mode")
    mech = Mechanism(first.mode, params)
    gains = {k: parse_floats(getattr(args, k), 3, f"--{k}", allow_single=True)
             for k in ("wn", "zeta", "kp", "kd", "ki") if getattr(args, k) is not None}
    controller = TrackingController(mech, split, dt=1.0 / args.rate, **gains) if gains else None
    r = track(mech, motion, split=split, controller=controller, plant=setup, rate=args.rate,
              closed_loop=not args.open_loop, reserve=args.reserve, progress=True)
    wrote = write_outputs(args, lambda: track_csv_text(r), lambda p, f: _render(r, p, f), fmt)
    phases = r.phases if isinstance(r, ScenarioTrackResult) else (r,)
    loops = ("closed loop", "open loop") if phases[0].closed_loop else ("open loop", "closed loop")
    lines = [f"{' -> '.join(p.mode.name for p in phases)}, {sum(len(p.t) for p in phases)} samples at "
             f"{args.rate:g} Hz, payload {payload:g} kg, noise {noise:g}, delay {args.delay}, "
             f"split {split.method}" + (", plant drives" if drives is not None else "")]
    for p in phases:
        pre = f"{p.mode.name} " if len(phases) > 1 else ""
        lines += _summary(pre + loops[0], p.figures, p.mode.coordinates)
        if p.comparison is not None:
            lines += _summary(pre + loops[1], p.comparison, p.mode.coordinates)
    if isinstance(r, ScenarioTrackResult):
        for s in r.switches:
            lines.append(f"switch {s.modes[0]} -> {s.modes[1]} at t = {s.t:g} s: joint reaction {s.reaction_before:.4g}"
                         f" N m before, {s.reaction_at:.4g} N m at the switch; pose off the new branch by "
                         f"{s.gap:.3g}, rates by {s.rate_gap:.3g} (SI)")
    print("\n".join(lines + [wrote]))
    return 0
