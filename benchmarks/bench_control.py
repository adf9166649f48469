"""The tracking controller's step against ForceController's call, same process, compiled core.

Run: ``python benchmarks/bench_control.py [--calls 20000] [--repeat 7]``

Both on the 1R2T paper pose with the bounded ``exact`` split (bounds not active):

- ForceController.step(): copies nothing, one call of the compiled split;
- TrackingController.step(): the computed-torque command from the buffers (PD, no integral),
  one call of the compiled split, the feasibility check;
- TrackingController.step() on a saturated sample (bounds below the feedback's needs): the
  bisection of the feedback scale (BISECTIONS + 2 calls of the split).

The tracking section (:func:`tracking_c_section`) then times the exported C step of the C package,
``rpm_1r2t_track_step``, called through ctypes on the compiled package (``--lib`` a built
``librpm_casadi_gen.so``; else the package is written and built into ``--package-dir``, reused
when it is there), on the same unsaturated and saturated samples, against the Python step:
the ratio includes ctypes' call overhead (about a microsecond), which a C program does not pay.

Printed: the best (of ``--repeat``) per-call CPU time [us]. Times are the machine's; nothing
here is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
from common import best_cpu, machine  # noqa: E402

from rpm_casadi import ForceController, ForceSplit, TrackingController  # noqa: E402


def per_call(fn, calls: int, repeat: int) -> float:
    def loop() -> None:
        for _ in range(calls):
            fn()
    return best_cpu(loop, repeat) / calls * 1e6


def _c_library(lib: str | None, package_dir: str) -> str:
    """The compiled package's shared library: ``lib``, or built once into ``package_dir``."""
    if lib:
        return lib
    from rpm_casadi.codegen.package import build_package, write_package

    so = os.path.join(package_dir, "librpm_casadi_gen.so")
    if not os.path.exists(so):
        print(f"building the C package in {package_dir} (once; some tens of seconds) ...", flush=True)
        write_package(package_dir)
        build_package(package_dir)
    return so


def tracking_c_section(tc: TrackingController, sat: TrackingController, calls: int, repeat: int, lib: str,
                       t_tc: float, t_sat: float) -> None:
    """rpm_1r2t_track_step through ctypes on the states of ``tc`` (unsaturated) and ``sat`` (saturated)."""
    import ctypes

    from rpm_casadi.codegen.track import TRACK_METHODS

    d3, d4 = ctypes.c_double * 3, ctypes.c_double * 4

    class State(ctypes.Structure):
        _fields_ = [("kp", d3), ("kd", d3), ("ki", d3), ("dt", ctypes.c_double), ("w", d4), ("fmin", d4),
                    ("fmax", d4), ("method", ctypes.c_int), ("integral", d3), ("qdd_cmd", d3),
                    ("scale", ctypes.c_double), ("saturated", ctypes.c_int)]

    so = ctypes.CDLL(lib)
    step = so.rpm_1r2t_track_step
    step.argtypes = [ctypes.POINTER(State)] + [ctypes.POINTER(ctypes.c_double)] * 6
    step.restype = ctypes.c_int
    out = {}
    for name, ctrl in (("unsaturated", tc), ("saturated", sat)):
        s = State()
        so.rpm_track_init(ctypes.byref(s))
        s.kp[:], s.kd[:], s.ki[:], s.dt = ctrl.kp, ctrl.kd, ctrl.ki, ctrl.dt
        s.w[:], s.fmin[:], s.fmax[:] = ctrl.split.w.tolist(), ctrl.split.lower.tolist(), ctrl.split.upper.tolist()
        s.method = TRACK_METHODS[ctrl.split.method]
        args = [ctypes.pointer(s)] + [(ctypes.c_double * 3)(*v) for v in (ctrl.q, ctrl.qd, ctrl.q_ref,
                                                                         ctrl.qd_ref, ctrl.qdd_ref)]
        f = (ctypes.c_double * 4)()
        call = [*args, f]
        assert step(*call) == 0 and bool(s.saturated) == ctrl.saturated
        n = calls if name == "unsaturated" else max(calls // 10, 1)
        out[name] = per_call(lambda call=call: step(*call), n, repeat)
        ref = ctrl.step()
        assert max(abs(f[i] - ref[i]) for i in range(4)) <= 1e-12 * (1 + max(abs(ref)))
    print(f"rpm_1r2t_track_step via ctypes       {out['unsaturated']:7.2f} us  (Python step / C: "
          f"{t_tc / out['unsaturated']:.2f})")
    print(f"rpm_1r2t_track_step via ctypes, sat. {out['saturated']:7.2f} us  (Python step / C: "
          f"{t_sat / out['saturated']:.2f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--lib", help="a built librpm_casadi_gen.so of the C package (default: build one)")
    ap.add_argument("--package-dir", default=os.path.join(os.path.expanduser("~"), ".cache", "rpm_casadi",
                                                          "bench-package"),
                    help="where the C package is written and built when --lib is not given")
    ap.add_argument("--no-c", action="store_true", help="skip the exported C step")
    a = ap.parse_args()
    pose = [0.1, 0.0, 0.25]
    split = ForceSplit("exact", fmin=-3000, fmax=3000)
    fc = ForceController("1R2T", split)
    fc.q[:] = pose
    tc = TrackingController("1R2T", split)
    tc.q[:], tc.q_ref[:] = pose, [0.1, 0.001, 0.25]
    sat = TrackingController("1R2T", ForceSplit("exact", fmin=-3, fmax=3))
    sat.q[:], sat.q_ref[:] = pose, [0.1, 0.02, 0.25]
    sat.step()
    assert sat.saturated and tc.step() is not None and not tc.saturated
    print(machine())
    print(f"backend: {tc.backend}")
    t_fc = per_call(fc.step, a.calls, a.repeat)
    t_tc = per_call(tc.step, a.calls, a.repeat)
    t_sat = per_call(sat.step, a.calls // 10, a.repeat)
    print(f"ForceController.step()               {t_fc:7.2f} us")
    print(f"TrackingController.step()            {t_tc:7.2f} us  ({t_tc / t_fc:.2f} x)")
    print(f"TrackingController.step(), saturated {t_sat:7.2f} us  (scale {sat.scale:.4f})")
    if not a.no_c:
        tracking_c_section(tc, sat, a.calls, a.repeat, _c_library(a.lib, a.package_dir), t_tc, t_sat)


if __name__ == "__main__":
    main()
