"""``rpm-casadi track TRAJ.csv``: closed-loop tracking of a trajectory (or a scenario) on a mismatched plant."""

from __future__ import annotations

import argparse

from .outputs import add_output_options

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "track", help="simulate a tracking controller following a trajectory on a mismatched plant",
        description="Simulate the computed-torque TrackingController following the trajectory of TRAJ.csv "
        "(any motion the toolkit writes; one mode, or the two modes of a scenario, followed through the switch) "
        "on a plant with its own parameters (--plant-params, --payload) and drives (--plant-drives), with noisy "
        "(--noise) and delayed (--delay) measurements at --rate, and the open loop (feedforward only) for "
        "comparison. Writes a CSV (SI units) and a figure, and prints the max and RMS tracking error per "
        "coordinate, the feedback share, the saturated samples and the share of the planning reserve used of both "
        "loops, and the joint's reaction at each switch.")
    p.add_argument("trajectory", metavar="TRAJ.csv", help="the reference (t, the pose, optionally the rates)")
    p.add_argument("--plant-params", metavar="FILE", help="the plant's parameters (TOML; default --params)")
    p.add_argument("--plant-drives", metavar="FILE",
                   help="the plant's drives (TOML, see 'rpm-casadi params --drives'): friction, rotor inertia and "
                        "torque limits the controller's model lacks; adds w1..w4, tm1..tm4 to the CSV")
    p.add_argument("--payload", default="0", metavar="KG", help="mass added to the platform (kg, or e.g. 500g)")
    p.add_argument("--noise", default="0", metavar="SIGMA",
                   help="measurement noise std on q [m, rad] and qd [m/s, rad/s]: one bare SI number for every "
                        "coordinate (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    p.add_argument("--delay", type=int, default=0, metavar="STEPS", help="measurement delay [controller samples]")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="controller rate (default 1000)")
    p.add_argument("--substeps", type=int, default=4, metavar="N",
                   help="RK4 steps of the plant per controller sample (default 4)")
    p.add_argument("--fmin", metavar="V", help="lower force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--fmax", metavar="V", help="upper force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--method", default=None, metavar="NAME",
                   help="the controller's split: pinv (default; exact with --fmin/--fmax), exact, max-margin, "
                        "min-max, zero-reaction")
    p.add_argument("--weights", metavar="W1,W2,W3,W4", help="diagonal of the split's W (positive; default 1,1,1,1)")
    p.add_argument("--wn", metavar="RAD/S", help="natural frequency of the error dynamics, one number or three "
                   "(rad/s; default 2 pi 20 Hz): kp = wn^2, kd = 2 zeta wn")
    p.add_argument("--zeta", metavar="Z", help="damping ratio, one number or three (default 1)")
    p.add_argument("--kp", metavar="KP", help="proportional gains [1/s^2], one number or three (instead of --wn; "
                   "without --kd, kd = 2 zeta sqrt(kp))")
    p.add_argument("--kd", metavar="KD", help="derivative gains [1/s], one number or three")
    p.add_argument("--ki", metavar="KI", help="integral gains [1/s^3], one number or three (default 0)")
    p.add_argument("--reserve", type=float, default=0.0, metavar="R",
                   help="the fraction of the bounds the reference was planned to keep free (for the share used)")
    p.add_argument("--open-loop", action="store_true", help="simulate the feedforward alone (the closed loop "
                   "is then the comparison)")
    add_output_options(p, csv="track.csv", plot="track.png")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``rpm-casadi track`` (:func:`.track_run.run`; this module is the parser only, light to import)."""
    from .track_run import run as track

    return track(args)
