"""Optimal motions (rc.optimize, CasADi Opti + IPOPT): iterations and time per objective, against the paper's quintic.

Run: ``python benchmarks/bench_optimize.py [--intervals 100 400] [--bound F] [--sx-intervals 100] [--jit]
[--reconfiguration] [--no-baseline] [--quick]``, or ``python benchmarks/bench_optimize.py --targets`` for issue 19's
target 4 alone (a free-switch reconfiguration at 100 intervals per phase under 3 s; ``effort`` and ``energy``
under 1.5 s per phase at 100 intervals; compiled derivatives).

Every row is run twice in the same process: with the defaults, and with the settings before issue 19
(``BASELINE``: IPOPT's own ``mu_init`` 0.1, no tightening before the first solve, no coarse start, and for
``energy`` the formulation then: two slacks per power and the trapezoidal rule; the energy rows also print both
motions' energy resampled at 20 kHz, ``energy_check``); the
``base`` columns and the ratio (baseline time / new time, CPU) are the baseline's. Both run the same NLP
(the constraints of the node poses once per node). ``--energy-forms`` measures the energy's alternatives at 100
intervals against the reference (the defaults) and the baseline: the null-space form (``problem.ENERGY_FORM["null"]``)
and a warm start from the effort optimum (the effort solve included).

For each case (the paper's two poses of Eq. 37 in 1R2T and of Eq. 38 in 2R1T; with
``--reconfiguration`` also Eq. 37's start to Eq. 38's end through a free switch
configuration) and each objective (``time``; ``effort`` and ``energy`` over the paper's
5 s) it prints IPOPT's iterations, the number of solves, the wall and process CPU time
of the whole call (warm start, NLP set-up, solves, the check between the nodes; CPU time
is steadier when other work shares the machine), the objective, and for the motion
sampled at 1 kHz with the forces split by ``exact``: the duration, the peak |f_i| and the
integral of F^T F and of the power sum |f_i d_i'|. The same numbers for the paper's quintic over 5 s, and its shortest
duration within the same bounds (bisection, to 0.1 ms), close the table.

The node function and its derivatives run compiled (built once into the cache; the
first run compiles them) unless the row says ``sx`` (CasADi's SX virtual machine, for
``--sx-intervals``); ``--jit`` adds one effort row per case at the first interval count
with CasADi compiling the whole NLP just in time (``jit`` with ``-O1``: the compile time
is in the row).

Besides the human table, one ``BENCH`` row (:func:`common.report`) per run with a baseline: the
optimize() call's CPU time against the ``BASELINE`` settings' (the printed ratio is the inverse).
``--quick``: 50 compiled intervals (``energy``, whose IPOPT runs take hundreds of iterations, 25),
no ``sx`` rows, the three objectives on the two paper cases (the rows' notes say the interval
count); with ``--targets``, the targets at 100 intervals as always.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from common import add_quick, machine, report  # noqa: E402

import rpm_casadi as rc  # noqa: E402
import rpm_casadi.optimal.options as options  # noqa: E402
import rpm_casadi.optimal.problem as problem  # noqa: E402
from rpm_casadi.distribution import ForceSplit  # noqa: E402
from rpm_casadi.optimal import IpoptOptions, Refinement, optimize  # noqa: E402
from rpm_casadi.optimal.compiled import optimiser_null_function  # noqa: E402
from rpm_casadi.trajectories import PAPER_DURATION, PAPER_POSES, QuinticMotion  # noqa: E402

OBJECTIVES = (("time", None), ("effort", PAPER_DURATION), ("energy", PAPER_DURATION))
#: The mechanical energy's formulation before issue 19 (two slacks per power, the trapezoidal rule on the force
#: columns), set through the transcription's internal switch ``problem.ENERGY_FORM``.
OLD_ENERGY_FORM = {"slacks": 2, "simpson": False}
#: The settings before issue 19's target 4, as optimize() keywords (the baseline of every row), and the energy's
#: formulation then (``energy_form``, not a keyword: :func:`_timed` sets it around the call, and drops the energy's
#: ``options.OBJECTIVE_OPTIONS`` then).
BASELINE = {"ipopt": IpoptOptions(mu_init=0.1), "refine": Refinement(start_shrink=0.0), "coarse": 0,
            "energy_form": OLD_ENERGY_FORM}
#: Issue 19 target 4: seconds per phase at 100 intervals (the reconfiguration: in all, two phases).
TARGETS = {"time": 3.0, "effort": 1.5, "energy": 1.5}
#: Intervals of the energy rows in ``--quick`` mode (the other objectives: 50).
QUICK_ENERGY_INTERVALS = 25


def _forces(trajs, bound):
    """Peak |f_i|, integral of F^T F [N^2 s], integral of sum |f_i d_i'| [J] (exact split), all samples feasible."""
    sols = rc.solve_trajectories(trajs, split=rc.ForceSplit("exact", fmin=-bound, fmax=bound))
    effort = energy = 0.0
    for s in sols:
        effort += float(np.trapezoid(np.sum(s.F**2, axis=1), s.t))
        v = np.einsum("nij,nj->ni", rc.Mechanism(s.mode).jacobian(s.trajectory.q), s.trajectory.qd)
        energy += float(np.trapezoid(np.sum(np.abs(s.F * v), axis=1), s.t))
    feasible = all(s.all_feasible for s in sols)
    return float(np.max(np.abs(np.vstack([s.F for s in sols])))), effort, energy, feasible


def _quintic_min_duration(mode, start, end, bound) -> float:
    def ok(T):
        return _forces([QuinticMotion(mode, start, end, duration=T).sample(2000 / T)], bound)[3]
    lo, hi = 0.0, 1.0
    while not ok(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def _timed(mode, start, end, obj, duration, split, n, kw):
    """(motion, wall [s], process CPU [s]) of one optimize() call."""
    kw = dict(kw)
    form = kw.pop("energy_form", None)
    saved, saved_opts = dict(problem.ENERGY_FORM), options.OBJECTIVE_OPTIONS.get("energy")
    if form is not None:
        problem.ENERGY_FORM.update(form)
        if form is OLD_ENERGY_FORM:  # (the baseline: IPOPT's own alpha_for_y too)
            options.OBJECTIVE_OPTIONS.pop("energy", None)
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        m = optimize(mode, start, end, objective=obj, duration=duration, split=split, intervals=n, **kw)
        return m, time.perf_counter() - t0, time.process_time() - c0
    finally:
        problem.ENERGY_FORM.update(saved)
        if saved_opts is not None:
            options.OBJECTIVE_OPTIONS["energy"] = saved_opts


def _checks(m, base) -> str:
    """The energy rows' 20 kHz checks (the motion's true energy, :attr:`OptimalMotion.energy_check`)."""
    if m.energy_check is None:
        return ""
    text = f"  check {m.energy_check:.5g} J"
    if base is not None and base[0].energy_check is not None:
        text += f", baseline's {base[0].energy_check:.5g} J"
    return text


def _row(label, obj, n, backend, m, wall, cpu, bound, base=None, note=""):
    peak, effort, energy, feasible = _forces(m.sample(1000.0 if m.duration > 1 else 1000 / m.duration), bound)
    if base is None:
        cmp = ""
    else:
        bm, bwall, bcpu = base
        cmp = (f" {bm.iterations:>6} {bm.solves:>3} {bwall:>8.3f} {bcpu:>8.3f} {bcpu / cpu:>6.2f}x "
               f"{bm.objective_value:>11.5g}")
    print(f"{label:<16} {obj:<7} {n:>5} {backend:<8} {m.iterations:>6} {m.solves:>3} {wall:>8.3f} {cpu:>8.3f} "
          f"{m.objective_value:>11.5g} {m.duration:>9.5f} {peak:>7.4f} {effort:>10.5g} {energy:>8.4f} "
          f"{m.max_violation:>8.1e}{cmp}"
          f"{'' if feasible else '  (infeasible samples!)'}{_checks(m, base)}", flush=True)
    if base is not None:
        report(f"optimize {label}, {obj}, {n} intervals, {backend}, per call (CPU)", cpu,
               baseline="the same with the settings before issue 19 (BASELINE)", baseline_s=base[2],
               note=f"{n} intervals{note}; iterations {m.iterations} vs {base[0].iterations}; wall {wall:.2f} s vs "
                    f"{base[1]:.2f} s")


def targets(split, bound) -> None:
    """Issue 19 target 4, compiled derivatives, 100 intervals per phase: new against baseline, met or not."""
    cases = [("reconfiguration", None, PAPER_POSES["1R2T"][0], PAPER_POSES["2R1T"][1], "time", None)]
    cases += [(f"{m} Eq. {eq}", m, *PAPER_POSES[m], obj, PAPER_DURATION)
              for obj in ("effort", "energy") for m, eq in (("1R2T", 37), ("2R1T", 38))]
    print(f"{'case':<16} {'obj':<7} {'target':>7} {'iters':>6} {'wall':>8} {'cpu':>8} {'base it':>7} {'base wall':>9} "
          f"{'base cpu':>8} {'ratio':>6}  met (wall, cpu)")
    for label, mode, start, end, obj, duration in cases:
        target = TARGETS[obj]
        bm, bwall, bcpu = _timed(mode, start, end, obj, duration, split, 100, BASELINE)
        m, wall, cpu = _timed(mode, start, end, obj, duration, split, 100, {})
        assert m.max_violation <= 1e-9 and bm.max_violation <= 1e-9
        energies = "" if m.energy_check is None or bm.energy_check is None else (
            f"  E {m.objective_value:.5g} J (20 kHz check {m.energy_check:.5g}), baseline {bm.objective_value:.5g} J "
            f"(check {bm.energy_check:.5g})")
        print(f"{label:<16} {obj:<7} {target:>6.1f}s {m.iterations:>6} {wall:>8.3f} {cpu:>8.3f} {bm.iterations:>7} "
              f"{bwall:>9.3f} {bcpu:>8.3f} {bcpu / cpu:>5.2f}x  {'yes' if wall < target else 'no'}, "
              f"{'yes' if cpu < target else 'no'}{energies}", flush=True)
        report(f"optimize {label}, {obj}, 100 intervals, compiled, per call (CPU)", cpu,
               baseline="the same with the settings before issue 19 (BASELINE)", baseline_s=bcpu,
               note=f"target < {target:g} s: {'met' if cpu < target else 'missed'}; wall {wall:.2f} s")


#: The energy's formulations ``--energy-forms`` measures against the reference (the defaults) and the baseline: the
#: null-space form (``problem.ENERGY_FORM["null"]``) and the reference started from the effort optimum.
NULL_FORM = {"null": True}


def _effort_warm(mode, split, n):
    """(motion, wall, CPU) of the energy started from the effort optimum of the same phase (its motion and forces;
    the slacks at max(0, -p) by ``set_initial``), the effort solve included."""
    t0, c0 = time.perf_counter(), time.process_time()
    e = optimize(mode, *PAPER_POSES[mode], objective="effort", duration=PAPER_DURATION, split=split, intervals=n)
    prob = rc.OptimalProblem(mode, *PAPER_POSES[mode], objective="energy", duration=PAPER_DURATION, split=split,
                             intervals=n, coarse=0)
    ph = e[0]
    prob._tr.set_initial([problem.WarmStart(q=ph.q, qd=ph.qd, qdd=ph.qdd, F=ph.F, duration=ph.duration)])
    m = prob.solve()
    return m, time.perf_counter() - t0, time.process_time() - c0


def energy_forms(split) -> None:
    """The energy at 100 intervals per mode: baseline, reference (the defaults), the null-space form, the effort warm
    start; iterations, CPU, ratios against the reference and the baseline, the 20 kHz energies, target met."""
    n, target = 100, TARGETS["energy"]
    print(f"{'case':<12} {'form':<12} {'iters':>6} {'sol':>3} {'wall':>8} {'cpu':>8} {'ref/cpu':>7} {'base/cpu':>8} "
          f"{'E [J]':>9} {'check [J]':>9} {'vs ref':>8}  target")
    for mode, eq in (("1R2T", 37), ("2R1T", 38)):
        label = f"{mode} Eq. {eq}"
        base = _timed(mode, *PAPER_POSES[mode], "energy", PAPER_DURATION, split, n, BASELINE)
        ref = _timed(mode, *PAPER_POSES[mode], "energy", PAPER_DURATION, split, n, {})
        null = _timed(mode, *PAPER_POSES[mode], "energy", PAPER_DURATION, split, n, {"energy_form": NULL_FORM})
        warm = _effort_warm(mode, split, n)
        for form, (m, wall, cpu) in (("baseline", base), ("reference", ref), ("null space", null),
                                     ("effort warm", warm)):
            rel = m.energy_check / ref[0].energy_check - 1
            print(f"{label:<12} {form:<12} {m.iterations:>6} {m.solves:>3} {wall:>8.3f} {cpu:>8.3f} "
                  f"{ref[2] / cpu:>6.2f}x {base[2] / cpu:>7.2f}x {m.objective_value:>9.6f} {m.energy_check:>9.6f} "
                  f"{rel:>+8.2%}  {'met' if cpu < target else 'missed'}", flush=True)
            if form in ("null space", "effort warm"):
                report(f"optimize {label}, energy, {form}, 100 intervals, compiled, per call (CPU)", cpu,
                       baseline="the reference energy formulation (the defaults)", baseline_s=ref[2],
                       note=f"iterations {m.iterations} vs {ref[0].iterations}; 20 kHz energy {rel:+.2%} vs the "
                            f"reference; baseline {base[2]:.2f} s; target < {target:g} s "
                            f"{'met' if cpu < target else 'missed'}")


def _baseline_ipopt(kw) -> IpoptOptions:
    """The baseline's IPOPT options, with the row's jit."""
    ip = kw.get("ipopt", IpoptOptions())
    return IpoptOptions(tol=ip.tol, max_iter=ip.max_iter, print_level=ip.print_level, mu_strategy=ip.mu_strategy,
                        mu_init=0.1, jit=ip.jit, extra=ip.extra)


def _case(args, label, mode, start, end, split, objectives) -> None:
    """Every row of one case (each objective, interval count and backend), then the quintic's."""
    bound = args.bound
    runs = [(n, "compiled", {"compiled": True}) for n in args.intervals]
    runs += [(n, "sx", {"compiled": False}) for n in args.sx_intervals]
    for obj, duration in objectives:
        jit = [(args.intervals[0], "jit", {"compiled": False, "ipopt": IpoptOptions(jit=True)})] \
            if args.jit and obj == "effort" else []
        for n, backend, kw in runs + jit:
            if args.quick and obj == "energy":
                n = min(n, QUICK_ENERGY_INTERVALS)
            base = None if args.no_baseline else _timed(mode, start, end, obj, duration, split, n,
                                                        {**kw, **BASELINE, "ipopt": _baseline_ipopt(kw)})
            m, wall, cpu = _timed(mode, start, end, obj, duration, split, n, kw)
            quick = (f" (quick mode: energy at {QUICK_ENERGY_INTERVALS}, the others at {args.intervals[0]}; "
                     "default 100 and 400)") if args.quick else ""
            _row(label, obj, n, backend, m, wall, cpu, bound, base, quick)
    if mode is None:
        return
    q = QuinticMotion(mode, start, end, duration=PAPER_DURATION)
    peak, effort, energy, _ = _forces([q.sample(1000.0)], bound)
    tmin = _quintic_min_duration(mode, start, end, bound)
    print(f"{label:<16} quintic over {PAPER_DURATION:g} s: |f|max {peak:.4f}, int FtF {effort:.5g}, "
          f"E {energy:.4f} J; shortest quintic within the bounds {tmin:.5f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--intervals", type=int, nargs="+", default=[100, 400])
    ap.add_argument("--sx-intervals", type=int, nargs="*", default=[100])
    ap.add_argument("--bound", type=float, default=5.0, help="force bounds -F..F on all four actuators (default 5)")
    ap.add_argument("--jit", action="store_true", help="add rows with CasADi's jit of the whole NLP")
    ap.add_argument("--reconfiguration", action="store_true", help="add the reconfiguration through a free switch")
    ap.add_argument("--objectives", nargs="+", default=[o for o, _ in OBJECTIVES])
    ap.add_argument("--no-baseline", action="store_true", help="leave out the baseline run of every row")
    ap.add_argument("--targets", action="store_true", help="only issue 19's target 4 (new against baseline)")
    ap.add_argument("--energy-forms", action="store_true",
                    help="only the energy at 100 intervals: baseline, reference, null-space form, effort warm start")
    add_quick(ap)
    args = ap.parse_args()
    if args.quick:
        args.intervals, args.sx_intervals = [min(args.intervals[0], 50)], []
    bound = args.bound
    print(machine())
    split = ForceSplit("exact", fmin=-bound, fmax=bound)
    for m in ("1R2T", "2R1T"):  # build (or load) the compiled derivatives once, outside the timings
        optimize(m, *PAPER_POSES[m], objective="time", split=split, intervals=4)
        if args.energy_forms:  # (and the null-space form's)
            optimiser_null_function(rc.Mechanism(m).params, m)
    if args.targets:
        targets(split, bound)
        return
    if args.energy_forms:
        energy_forms(split)
        return
    print(f"bounds -{bound:g}..{bound:g} on f1-f4; effort and energy over {PAPER_DURATION:g} s per phase; "
          "wall and CPU times of the whole optimize() call [s]")
    cases = [(f"{m} Eq. {eq}", m, *PAPER_POSES[m]) for m, eq in (("1R2T", 37), ("2R1T", 38))]
    if args.reconfiguration:
        cases.append(("reconfiguration", None, PAPER_POSES["1R2T"][0], PAPER_POSES["2R1T"][1]))
    head = (f"{'case':<16} {'obj':<7} {'N':>5} {'backend':<8} {'iters':>6} {'sol':>3} {'wall':>8} {'cpu':>8} "
            f"{'objective':>11} {'T [s]':>9} {'|f|max':>7} {'int FtF':>10} {'E [J]':>8} {'viol':>8}")
    if not args.no_baseline:
        head += f" {'b.iter':>6} {'sol':>3} {'b.wall':>8} {'b.cpu':>8} {'ratio':>7} {'b.objective':>11}"
    print(head)
    print("-" * len(head))
    objectives = [(o, d) for o, d in OBJECTIVES if o in args.objectives]
    for label, mode, start, end in cases:
        _case(args, label, mode, start, end, split, objectives)


if __name__ == "__main__":
    main()
