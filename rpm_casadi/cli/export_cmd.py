"""``rpm-casadi export``: the mechanism as MJCF (MuJoCo) or URDF (with its loop-closure sidecar)."""

from __future__ import annotations

import argparse
import os

from ..errors import InputError
from .checks import operation_mode
from .names import INTEGRATORS
from .outputs import load_params

__all__ = ["register", "run", "sidecar_path"]

#: --format -> default --out.
_DEFAULT_OUT = {"mjcf": "rpm.xml", "urdf": "rpm.urdf"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export", help="write the mechanism as a MuJoCo (MJCF) or URDF model",
        description="Write the mechanism as a MuJoCo model (MJCF: the kinematic tree, the loop closures as "
        "connect constraints, motors f1..f4 on the joints d1..d4, keyframes at the mode's paper poses) or as "
        "URDF (the spanning tree, the loop closures as <loop_joint> elements and in a YAML sidecar "
        "FILE.loops.yaml). SI units in the files. See docs/export.md.")
    p.add_argument("--format", choices=("mjcf", "urdf"), help="file format (default: from --out's extension, "
                   ".urdf for URDF, else MJCF)")
    p.add_argument("--mode", required=True, help="1R2T or 2R1T (any case): the mode the MJCF is locked in and "
                   "whose paper poses are its keyframes")
    p.add_argument("--params", metavar="FILE", help="mechanism parameters (TOML, see `rpm-casadi params`)")
    p.add_argument("--out", metavar="FILE", help="output file (default rpm.xml or rpm.urdf; - for standard "
                   "output, MJCF only)")
    p.add_argument("--timestep", type=float, metavar="S", help="MJCF: MuJoCo's time step [s] (default 0.0005); "
                   "the equality constraints' time constant follows it (twice the step)")
    p.add_argument("--integrator", choices=INTEGRATORS, help="MJCF: MuJoCo's integrator (default implicitfast)")
    p.set_defaults(func=run)


def sidecar_path(path: str) -> str:
    """The YAML sidecar of a URDF file: ``rpm.urdf`` -> ``rpm.loops.yaml``."""
    root, ext = os.path.splitext(path)
    return (root if ext.lower() == ".urdf" else path) + ".loops.yaml"


def run(args: argparse.Namespace) -> int:
    from ..export import MujocoSettings, to_mjcf, to_urdf, urdf_loops
    from ..io.atomic import atomic_write_files, write_text
    from ..io.targets import check_output_paths, is_stdout
    from ..mechanism import Mechanism

    fmt = args.format or ("urdf" if (args.out or "").lower().endswith(".urdf") else "mjcf")
    out = args.out or _DEFAULT_OUT[fmt]
    mode = operation_mode(args.mode)
    if fmt == "urdf" and (args.timestep is not None or args.integrator is not None):
        raise InputError("--timestep and --integrator are MuJoCo settings: they go with --format mjcf")
    if fmt == "urdf" and is_stdout(out):
        raise InputError("--out -: the URDF comes with a sidecar file; name a file")
    mech = Mechanism(mode.name, load_params(args))
    if fmt == "mjcf":
        settings = MujocoSettings(**{k: v for k, v in (("timestep", args.timestep),
                                                        ("integrator", args.integrator)) if v is not None})
        check_output_paths([("--out", out)])
        text = to_mjcf(mech, settings=settings)
        atomic_write_files([(out, lambda tmp: write_text(tmp, text))])
        print(f"wrote {out} (MJCF, {mode.name}; load with mujoco.MjModel.from_xml_path)")
        return 0
    side = sidecar_path(out)
    check_output_paths([("--out", out), ("--out (its sidecar)", side)])
    urdf = to_urdf(mech, loops_file=os.path.basename(side))
    loops = urdf_loops(mech, urdf_file=os.path.basename(out))
    atomic_write_files([(out, lambda tmp: write_text(tmp, urdf)), (side, lambda tmp: write_text(tmp, loops))])
    print(f"wrote {out} and {side} (URDF and its loop closures)")
    return 0
