"""``rpm-casadi codegen``: write the self-contained C package (and optionally build and run it)."""

from __future__ import annotations

import argparse
import os

from ..errors import InputError
from .checks import output_path
from .outputs import load_params


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "codegen", help="write the C code of the kinematics, dynamics and force distribution",
        description="Write a self-contained C package into DIR: rpm_casadi_gen.c and .h (CasADi "
        "CodeGenerator, the mechanism parameters baked in), CMakeLists.txt, Makefile, example.c and "
        "README.md. With --build, also compile the static and shared libraries and the example with "
        "the system C compiler (takes several seconds) and run the example once.")
    p.add_argument("--out", type=output_path, required=True, metavar="DIR",
                   help="package folder (created if missing; its parent must exist)")
    p.add_argument("--params", metavar="FILE", help="mechanism parameters to bake in (TOML; default the paper's)")
    p.add_argument("--build", action="store_true", help="compile the libraries and the example, run the example")
    p.add_argument("--parametric", action="store_true",
                   help="export the parametric functions instead: every function takes the mechanism parameters "
                   "as its last input p (order, names and units in the header); writes rpm_casadi_gen.c and .h, "
                   "with --build also librpm_casadi_gen.so")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even if it is not empty (the package's files are replaced, others kept)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..codegen.package import write_package
    from ..codegen.parametric import write_parametric_package

    _check_folder(args.out, args.force)
    if args.parametric:
        if args.params is not None:
            raise InputError("--parametric takes the parameters at run time (input p); leave out --params")
        result = write_parametric_package(args.out, build=args.build)
        print(f"wrote {result.out_dir} (parametric: p is the last input of every function, see the header):")
        for path in result.files + result.built:
            print(f"  {os.path.basename(path):<22} {os.path.getsize(path):>9} bytes")
        return 0
    params = load_params(args)  # a bad file fails here, before the folder is touched
    result = write_package(args.out, params, build=args.build)
    print(f"wrote {result.out_dir}:")
    for path in result.files:
        print(f"  {os.path.basename(path):<18} {os.path.getsize(path):>9} bytes")
    if args.build:
        print("built: " + ", ".join(os.path.basename(p) for p in result.built))
        print("example output:")
        print((result.example_output or "").rstrip("\n"))
    return 0


def _check_folder(out: str, force: bool) -> None:
    """Refuse a folder that is not empty (unless ``force``), a file, or one that cannot be made or written."""
    if os.path.isdir(out):
        if os.listdir(out) and not force:
            raise InputError(f"--out: the folder {out!r} is not empty; use --force to write the package "
                             "into it (its files of the same names are replaced, others kept)")
        where = out
    elif os.path.exists(out):
        raise InputError(f"--out: {out!r} exists and is not a folder")
    else:
        where = os.path.dirname(os.path.abspath(out))
        if not os.path.isdir(where):
            raise InputError(f"--out: cannot make {out!r}: its folder {where!r} does not exist")
    if not os.access(where, os.W_OK | os.X_OK):
        raise InputError(f"--out: cannot write into the folder {where!r}")
