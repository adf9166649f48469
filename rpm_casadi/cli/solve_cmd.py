"""``rpm-casadi solve``: actuator forces along the paper's motion, a quintic, a path file, a trajectory
file, or the time-optimal motion along one of these paths.

This module is the command's parser only, light to import (``rpm-casadi solve --help`` loads
neither numpy nor CasADi nor matplotlib); the work is in :mod:`.solve_run`, imported when the
command runs. With a figure to draw, :func:`run` first starts the figure helper
(:mod:`rpm_casadi.plotting.helper`) so that matplotlib loads on the other core meanwhile.
"""

from __future__ import annotations

import argparse

from .animate_cmd import add_animate_option
from .names import COMPARE_HEADER, DEFAULT_SMOOTH_GRID
from .outputs import add_motion_options, add_output_options

__all__ = ["FIGURE_MODULES", "add_drive_options", "add_smooth_options", "register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve", help="solve the actuator forces along a motion",
        description="Solve the actuator forces along the paper's reconfiguration scenario "
        "(1R2T on [0, td], then 2R1T on [td, 2 td]), one mode's paper motion (--mode), "
        "a quintic between two poses (--mode with --start and --end), a spline through the "
        "waypoints of --path FILE, or a timed --trajectory FILE; with --time-optimal, the fastest "
        "motion along that path within --fmin/--fmax. Writes a CSV (SI units) and a plot, and "
        "prints the peak forces. Exit status 3: the forces violate the bounds somewhere (the output "
        "is still written), or no time-optimal motion exists (nothing written).")
    add_motion_options(p, rate_help="samples per second, both ends of each motion included (default 1000; "
                                    "a --trajectory file is solved at its own times)")
    p.set_defaults(rate=None, duration=None)
    p.add_argument("--start", metavar="POSE", help="start pose, e.g. theta=10deg,x=-30mm,z=250mm (with --mode)")
    p.add_argument("--end", metavar="POSE", help="end pose, e.g. theta=0,x=0,z=0.23 (with --mode)")
    p.add_argument("--path", metavar="FILE",
                   help="CSV of waypoints, header theta,x,z (1R2T) or theta,phi,z (2R1T), SI: a C2 spline "
                        "through them, timed by the quintic of --duration (or --time-optimal)")
    p.add_argument("--trajectory", metavar="FILE",
                   help="CSV of a timed trajectory: t and the mode's coordinates, optionally their rates "
                        "dtheta,... and ddtheta,... (else from a quintic spline through the samples), SI")
    p.add_argument("--time-optimal", action="store_true",
                   help="retime the selected path: the fastest rest-to-rest motion whose forces can be split "
                        "within --fmin/--fmax (finite); each phase of the paper scenario on its own")
    p.add_argument("--vmax", metavar="V",
                   help="with --time-optimal: actuator speed bounds, one number for all (m/s for d1-d3, rad/s "
                        "for d4) or four, e.g. 0.2,0.2,0.2,90deg/s")
    p.add_argument("--grid", type=int, metavar="N", help="with --time-optimal: gridpoints along each path "
                                                         "(default 1000; 3 to 200000)")
    p.add_argument("--reserve", type=float, metavar="R",
                   help="with --time-optimal: the fraction of every bound kept free for feedback, in [0, 1) "
                        "(the force box shrinks about its centre, drives derate their peak torque; default 0); "
                        "the CSV's forces are split within the full bounds, so 'rpm-casadi track --reserve R' "
                        "reports the share a controller used")
    add_smooth_options(p)
    p.add_argument("--weights", metavar="W1,W2,W3,W4", help="diagonal of W (positive; default 1,1,1,1)")
    p.add_argument("--method", metavar="NAME",
                   help="distribution method: pinv (default; exact with --time-optimal), exact, max-margin, min-max, "
                        "zero-reaction, "
                        "qp:<solver> (see --compare-methods for those installed)")
    p.add_argument("--fmin", metavar="V", help="lower force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--fmax", metavar="V", help="upper force bound: one number or four (N for f1-f3, N m for f4)")
    p.add_argument("--min-duration", action="store_true",
                   help="find the shortest td (to 1 ms) for which the motion stays within the bounds, "
                        "and write the forces at that duration")
    p.add_argument("--no-compile", action="store_true",
                   help="use CasADi's SX virtual machine instead of the compiled C core")
    p.add_argument("--cond-max", type=float, metavar="C",
                   help="largest condition number of J^T W^-1 J accepted before a pose counts as "
                        "singular (default 1e8)")
    p.add_argument("--compare-methods", action="store_true",
                   help="print one table comparing every method on the motion; with --out, also write "
                        "it there as CSV (columns: " + ", ".join(COMPARE_HEADER) + ")")
    add_drive_options(p)
    add_output_options(p, csv="forces.csv", plot="forces.png")
    add_animate_option(p)
    p.set_defaults(func=run)


def add_smooth_options(p: argparse.ArgumentParser) -> None:
    """``--force-rate`` and ``--jerk`` of ``solve --time-optimal``."""
    p.add_argument("--force-rate", metavar="R",
                   help="with --time-optimal: the smooth law, |dF_i/dt| <= R (one number or four; N/s for f1-f3, "
                        "N m/s for f4) and zero acceleration at both ends; the figure shows it beside the bang-bang "
                        f"law (--grid default {DEFAULT_SMOOTH_GRID} there)")
    p.add_argument("--jerk", metavar="J",
                   help="with --time-optimal: the smooth law with |d_i'''| <= J (one number or four; m/s^3 for "
                        "d1-d3, rad/s^3 for d4, e.g. 5,5,5,90deg/s^3), alone or with --force-rate")


def add_drive_options(p: argparse.ArgumentParser) -> None:
    """Add ``--drives FILE`` to a command's parser (see :mod:`.drives_opts`)."""
    p.add_argument("--drives", metavar="FILE",
                   help="drives file (TOML, see 'rpm-casadi params --drives'): append motor speeds w1..w4 and torques "
                        "tm1..tm4 (and i1..i4, pe) to the CSV, print the sizing table; allows --weights drives; "
                        "with --time-optimal the drives bound the motion (--fmin/--fmax optional)")


#: What the figure helper imports ahead: the force figure's module (its data unpickle with numpy alone).
FIGURE_MODULES = ("rpm_casadi.plotting.forces",)


def run(args: argparse.Namespace) -> int:
    """Run ``rpm-casadi solve`` (:func:`.solve_run.run`), with the figure helper started first when a
    figure is drawn (``args.figure_helper``: the helper, or None)."""
    from ..plotting.helper import figure_helper

    # One figure, the forces: --time-optimal draws its phase plane here as well, which imports matplotlib anyway.
    drawn = not (args.no_plot or args.compare_methods or args.time_optimal)
    with figure_helper(FIGURE_MODULES, enabled=drawn) as helper:
        args.figure_helper = helper
        from .solve_run import run as solve

        return solve(args)
