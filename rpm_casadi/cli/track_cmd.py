"""``rpm-casadi track TRAJ.csv``: closed-loop tracking of a trajectory on a mismatched plant."""

from __future__ import annotations

import argparse

import numpy as np
from matplotlib.figure import Figure

from ..control import PlantSetup, TrackFigures, TrackResult, track
from ..description.parameters import load_parameters
from ..distribution.force_split import ForceSplit
from ..errors import InputError
from ..mechanism import Mechanism
from ..plotting.backend import save_figure
from .checks import check_rate
from .motion_files import load_trajectory
from .outputs import add_output_options, check_outputs, load_params, write_outputs
from .units import parse_floats

__all__ = ["register", "run", "track_csv_text"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "track", help="simulate a tracking controller following a trajectory on a mismatched plant",
        description="Simulate the computed-torque TrackingController following the trajectory of TRAJ.csv "
        "(any motion the toolkit writes; one mode) on a plant with its own parameters (--plant-params, "
        "--payload), with noisy (--noise) and delayed (--delay) measurements at --rate, and the open loop "
        "(feedforward only) for comparison. Writes a CSV (SI units) and a figure, and prints the max and RMS "
        "tracking error per coordinate, the feedback share and the saturated samples of both loops.")
    p.add_argument("trajectory", metavar="TRAJ.csv", help="the reference (t, the pose, optionally the rates)")
    p.add_argument("--plant-params", metavar="FILE", help="the plant's parameters (TOML; default --params)")
    p.add_argument("--payload", type=float, default=0.0, metavar="KG", help="mass added to the platform [kg]")
    p.add_argument("--noise", type=float, default=0.0, metavar="SIGMA",
                   help="measurement noise std on q [m, rad] and qd [m/s, rad/s] (SI; default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    p.add_argument("--delay", type=int, default=0, metavar="STEPS", help="measurement delay [controller samples]")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="controller rate (default 1000)")
    p.add_argument("--substeps", type=int, default=4, metavar="N",
                   help="RK4 steps of the plant per controller sample (default 4)")
    p.add_argument("--fmin", metavar="V", help="lower force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--fmax", metavar="V", help="upper force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--open-loop", action="store_true", help="simulate the feedforward alone (the closed loop "
                   "is then the comparison)")
    add_output_options(p, csv="track.csv", plot="track.png")
    p.set_defaults(func=run)


def track_csv_text(r: TrackResult) -> str:
    """``t,mode``, the reference (``*_ref``), the plant's pose and rates, ``f1..f4`` applied, ``saturated``."""
    c = r.mode.coordinates
    head = (["t", "mode"] + [f"{x}_ref" for x in c] + [f"d{x}_ref" for x in c] + list(c) + [f"d{x}" for x in c]
            + ["f1", "f2", "f3", "f4", "saturated"])
    lines = [",".join(head)]
    for k in range(len(r.t)):
        if not np.all(np.isfinite(r.q[k])):
            break
        vals = [r.t[k], *r.q_ref[k], *r.qd_ref[k], *r.q[k], *r.qd[k], *r.F[k]]
        nums = [repr(float(v)) for v in vals]
        lines.append(",".join([nums[0], r.mode.name, *nums[1:], str(int(r.saturated[k]))]))
    return "\n".join(lines) + "\n"


def _render(r: TrackResult, path: str, fmt: str) -> None:
    fig = Figure(figsize=(8, 7), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    ok = np.all(np.isfinite(r.q), axis=1)
    for j, name in enumerate(r.mode.coordinates):
        angle = name in ("theta", "phi")
        scale, unit = (np.degrees(1.0), "deg") if angle else (1e3, "mm")
        axes[0].plot(r.t[ok], (r.q[ok, j] - r.q_ref[ok, j]) * scale, label=f"{name} [{unit}]")
    axes[0].set_ylabel("tracking error")
    axes[0].legend()
    for i in range(4):
        axes[1].plot(r.t[ok], r.F[ok, i], label=f"f{i + 1}" + (" [N m]" if i == 3 else " [N]"))
        axes[1].plot(r.t[ok], r.F_ff[ok, i], "--", color=axes[1].lines[-1].get_color(), lw=0.8)
    axes[1].set_ylabel("applied (solid) and feedforward (dashed)")
    axes[1].set_xlabel("t [s]")
    axes[1].legend()
    fig.suptitle(f"{r.mode.name} {'closed' if r.closed_loop else 'open'} loop")
    save_figure(fig, path, fmt)


def _summary(name: str, f: TrackFigures, coords: tuple[str, ...]) -> list[str]:
    out = [f"{name}:" + (f" left the workspace at t = {f.diverged_at:.4g} s" if f.diverged_at is not None else "")]
    for j, c in enumerate(coords):
        angle = c in ("theta", "phi")
        s, u = (np.degrees(1.0), "deg") if angle else (1e3, "mm")
        out.append(f"  {c:<6} error max {f.error_max[j] * s:.4g} {u}, RMS {f.error_rms[j] * s:.4g} {u}")
    out.append(f"  feedback share {f.feedback_share:.3g}, saturated samples {f.saturated}")
    return out


def run(args: argparse.Namespace) -> int:
    fmt = check_outputs(args)
    check_rate(args.rate)
    params = load_params(args)
    plant_params = load_parameters(args.plant_params) if args.plant_params else None
    setup = PlantSetup(params=plant_params, payload=args.payload, noise=args.noise, delay=args.delay,
                       substeps=args.substeps, seed=args.seed)
    try:
        motion, _ = load_trajectory(args.trajectory, None, params)
    except InputError as exc:
        if "the mode column names" not in str(exc):
            raise
        raise InputError(f"{args.trajectory} holds two modes; track follows one mode for now (not yet through "
                         "the switch): split the file per mode (the rows of each mode, with the header)") from None
    fmin = parse_floats(args.fmin, 4, "--fmin", allow_single=True, allow_inf=True) if args.fmin else None
    fmax = parse_floats(args.fmax, 4, "--fmax", allow_single=True, allow_inf=True) if args.fmax else None
    split = ForceSplit("exact", fmin=fmin, fmax=fmax) if (fmin or fmax) else ForceSplit("pinv")
    if motion.mode is None:
        raise InputError(f"{args.trajectory}: the trajectory has no mode")
    mech = Mechanism(motion.mode, params)
    r = track(mech, motion, split=split, plant=setup, rate=args.rate, closed_loop=not args.open_loop, progress=True)
    wrote = write_outputs(args, lambda: track_csv_text(r), lambda p, f: _render(r, p, f), fmt)
    loops = ("closed loop", "open loop") if r.closed_loop else ("open loop", "closed loop")
    lines = [f"{r.mode.name}, {len(r.t)} samples at {args.rate:g} Hz, payload {args.payload:g} kg, "
             f"noise {args.noise:g}, delay {args.delay}", *_summary(loops[0], r.figures, r.mode.coordinates)]
    if r.comparison is not None:
        lines += _summary(loops[1], r.comparison, r.mode.coordinates)
    print("\n".join(lines + [wrote]))
    return 0
