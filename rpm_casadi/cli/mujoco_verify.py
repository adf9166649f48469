"""``rpm-casadi verify --mujoco``: the MuJoCo check (:func:`rpm_casadi.verify_mujoco`) after the other checks."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING

from .checks import operation_mode

if TYPE_CHECKING:
    from ..description.parameters import Parameters

__all__ = ["add_mujoco_option", "run_mujoco"]


def add_mujoco_option(p: argparse.ArgumentParser) -> None:
    """``--mujoco``."""
    p.add_argument("--mujoco", action="store_true",
                   help="also run the MuJoCo check: the exported MJCF driven by the model's forces (holds still, "
                        "sinks without them, follows the paper motions with a weak PD); needs the mujoco extra")


def run_mujoco(args: argparse.Namespace, params: Parameters) -> bool:
    """Run the check on the mode (or both) and duration of ``args``; print its table; whether it passed."""
    from ..verification.mujoco_check import verify_mujoco

    t0 = time.perf_counter()
    mode = None if args.mode is None else operation_mode(args.mode).name
    report = verify_mujoco(mode, params=params, duration=args.duration, progress=getattr(args, "progress", False))
    print(report.format() + f"  ({time.perf_counter() - t0:.1f} s)")
    return report.passed
