"""The C package: the generated code against the SX Functions, build files, example, CLI.

Compiling the generated file takes several seconds, so every compilation starts at once in a
thread pool when the module's first test asks for it (``rpm-casadi codegen --build`` with the
shipped flags and -Werror, whose shared library the numerical tests load; the cmake and make
builds of the package; the parametric library); each test waits only for the job it checks.
"""

import concurrent.futures
import os
import re
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from reference import actuators, grad_potential, q4_of, random_poses
from rpm_casadi import BuildError
from rpm_casadi.codegen import CFLAGS, EXPORT_SPECS, export_function_names, export_functions, find_compiler
from rpm_casadi.codegen.package import BUILD_PRODUCTS, OUT_OF_REACH_MARGIN, PACKAGE_FILES, write_package
from rpm_casadi.description import DEFAULT_PARAMETERS as P
from rpm_casadi.description import OPERATION_MODES
from rpm_casadi.trajectories import paper_motion

N = 1000
TOL = 1e-12
#: The flags of the builds that check build files rather than the code (tests/conftest.py sets them).
QUICK_CFLAGS = os.environ.get("RPM_CASADI_CFLAGS") or "-std=c99 -Wall -Wextra -O0"
CC = find_compiler()
# Slow: the module compiles the generated C file several times (shared library, cmake, make, CLI).
# One xdist worker runs the whole module (pyproject's --dist loadgroup): its module fixtures compile
# the package, and a second worker would compile it all again.
pytestmark = [pytest.mark.skipif(CC is None, reason="no C compiler (cc, gcc or clang) installed"), pytest.mark.slow,
              pytest.mark.xdist_group("codegen")]

SPEC_OF = {spec.name(m): spec for m in OPERATION_MODES for spec in EXPORT_SPECS}
FUNCS = dict(zip(export_function_names(), export_functions(P), strict=True))


# -- helpers --------------------------------------------------------------------------------
def _steps(cmds, cwd, env=None):
    """Run commands in order until one fails; returns [(cmd, CompletedProcess)]."""
    done = []
    for cmd in cmds:
        r = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=300, env=env)
        done.append((cmd, r))
        if r.returncode != 0:
            break
    return done


def _assert_steps_ok(done):
    for cmd, r in done:
        assert r.returncode == 0, (f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n"
                                   f"{r.stdout[-2000:]}\n{r.stderr[-2000:]}")


def _parametric_lib(out):
    """The parametric package's source (``codegen --parametric``), 1R2T only (half the compile), compiled at -O0
    with -Werror; the library's path."""
    from rpm_casadi.codegen.parametric import generate_parametric_sources

    out.mkdir()
    for name, text in zip(("rpm_casadi_gen.c", "rpm_casadi_gen.h"), generate_parametric_sources(("1R2T",)),
                          strict=True):
        (out / name).write_text(text)
    so = out / "librpm_casadi_gen_p.so"
    r = subprocess.run([CC, *QUICK_CFLAGS.split(), "-Werror", "-fPIC", "-shared", str(out / "rpm_casadi_gen.c"),
                        "-o", str(so), "-lm"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return str(so)


def _per_sample(dm, shape):
    """Map output (nrow, ncol * N) -> (N, nrow * ncol), each row the sample's matrix column-major."""
    a = np.asarray(dm, dtype=float)
    nrow, ncol = shape
    return a.reshape(nrow, -1, ncol).transpose(1, 2, 0).reshape(-1, nrow * ncol)


def _evaluate(f, inputs):
    """Evaluate Function ``f`` on N samples: inputs (N, k) each -> list of (N, nnz) outputs."""
    n = inputs[0].shape[0]
    outs = f.map(n)(*[x.T for x in inputs])
    outs = outs if isinstance(outs, tuple) else (outs,)
    return [_per_sample(o, f.size_out(i)) for i, o in enumerate(outs)]


def _assert_close(got, ref, what):
    """|got - ref| <= 1e-12 |ref| + 1e-12 max(1, max |ref| of the sample's output)."""
    assert got.shape == ref.shape, what
    scale = np.maximum(1.0, np.max(np.abs(ref), axis=1, keepdims=True))
    err = np.abs(got - ref)
    bad = ~(err <= TOL * np.abs(ref) + TOL * scale)
    if bad.any():
        k = np.argwhere(bad)[0]
        raise AssertionError(f"{what}: {bad.sum()} entries differ, e.g. sample {k[0]}: {got[tuple(k)]!r} vs "
                             f"{ref[tuple(k)]!r} (scale {scale[k[0], 0]:.3g})")


# -- inputs ---------------------------------------------------------------------------------
def _inputs(mode, rng):
    """Seeded random in-reach inputs of every kind; bounds make about half the bounded problems feasible."""
    q = random_poses(mode, rng, N)
    qd = rng.normal(scale=0.5, size=(N, 3))
    qdd = rng.normal(scale=3.0, size=(N, 3))
    w = rng.uniform(0.2, 5.0, size=(N, 4))
    f0 = _evaluate(FUNCS[f"rpm_forces_{mode.lower()}"], [q, qd, qdd, w])[0]
    scale = 1 + np.abs(f0)
    centre = f0 + rng.normal(scale=0.6, size=(N, 4)) * scale
    half = rng.uniform(0.3, 1.5, size=(N, 4)) * scale
    fmin, fmax = centre - half, centre + half
    # Some bounds absent (infinite), for the methods that allow that.
    fmin_inf = np.where(rng.random((N, 4)) < 0.15, -np.inf, fmin)
    fmax_inf = np.where(rng.random((N, 4)) < 0.15, np.inf, fmax)
    d = _evaluate(FUNCS[f"rpm_ik_{mode.lower()}"], [q])[0]
    q0 = q + rng.normal(scale=3e-3, size=q.shape)  # the forward kinematics' start: a nearby pose
    return {"q": q, "qd": qd, "qdd": qdd, "w": w, "fmin": fmin, "fmax": fmax,
            "fmin_inf": fmin_inf, "fmax_inf": fmax_inf, "d": d, "q0": q0}


def _args(name, data):
    """The inputs of function ``name``, (N, k) each, in order (max-margin gets finite bounds only)."""
    infinite_ok = "max_margin" not in name
    return [data[f"{n}_inf" if infinite_ok and n in ("fmin", "fmax") else n] for n, *_ in SPEC_OF[name].inputs]


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(4004)
    data = {m: _inputs(m, rng) for m in OPERATION_MODES}
    args = {name: _args(name, data[name[-4:].upper()]) for name in FUNCS}
    ref = {name: _evaluate(FUNCS[name], args[name]) for name in FUNCS}
    for name, outs in ref.items():
        for o in outs:
            assert np.all(np.isfinite(o)), f"{name}: the SX reference is not finite in reach"
    return args, ref


# -- the background builds ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """Futures of every compilation, started together."""
    root = tmp_path_factory.mktemp("codegen")
    pkg = root / "pkg"
    write_package(pkg, P)
    make_dir, cmake_dir, cli_dir = root / "make", root / "cmake", root / "cli"
    shutil.copytree(pkg, make_dir)
    shutil.copytree(pkg, cmake_dir)
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=4)
    jobs = {"pkg": pkg, "cli_dir": cli_dir, "make_dir": make_dir, "cmake_dir": cmake_dir}
    # The command line's build compiles with the shipped flags and -Werror (RPM_CASADI_CFLAGS): the one
    # optimised compilation of the module, whose shared library the numerical tests load.
    strict = dict(os.environ, RPM_CASADI_CFLAGS=" ".join([*CFLAGS, "-Werror"]))
    jobs["cli"] = pool.submit(_steps, [[sys.executable, "-m", "rpm_casadi", "codegen", "--out", cli_dir, "--build"]],
                              root, strict)
    if shutil.which("cmake"):
        # The build files are checked at -O0 (a build type without flags): the shipped flags are
        # checked once, with -Werror, by the "cli" job; every optimised build costs about 4x as long.
        jobs["cmake"] = pool.submit(_steps, [["cmake", "-S", ".", "-B", "build", f"-DCMAKE_C_COMPILER={CC}",
                                              "-DCMAKE_BUILD_TYPE=Check"],
                                             ["cmake", "--build", "build"], ["./build/example"]], cmake_dir)
    if shutil.which("make"):
        jobs["make"] = pool.submit(_steps, [["make", f"CC={CC}", f"CFLAGS={QUICK_CFLAGS}"], ["./example"]], make_dir)
    jobs["plib"] = pool.submit(_parametric_lib, root / "pgen")
    yield jobs
    pool.shutdown(wait=True)


@pytest.fixture(scope="module")
def lib(builds):
    """The shared library of ``rpm-casadi codegen --build`` (shipped flags, -Werror)."""
    (_, r), = builds["cli"].result()
    assert r.returncode == 0, f"codegen --build failed:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return str(builds["cli_dir"] / "librpm_casadi_gen.so")


# -- (1a) through casadi.external ------------------------------------------------------------
@pytest.mark.parametrize("name", export_function_names())
def test_external_matches_sx(samples, lib, name):
    args, ref = samples
    got = _evaluate(ca.external(name, lib), args[name])
    for i, (g, r) in enumerate(zip(got, ref[name], strict=True)):
        _assert_close(g, r, f"{name} output {SPEC_OF[name].outputs[i][0]}")


def test_bounded_samples_are_mixed(samples):
    """The bounded problems are sometimes feasible, sometimes not, in both modes."""
    _, ref = samples
    for name in FUNCS:
        if SPEC_OF[name].outputs[-1][0] == "feasible":
            share = ref[name][1].mean()
            assert set(np.unique(ref[name][1])) == {0.0, 1.0} and 0.1 < share < 0.9, (name, share)


# -- (1b) from a C program -------------------------------------------------------------------
def _driver_source():
    rows = ",\n".join(
        f'  {{"{n}", {n}, {n}_n_in, {n}_n_out, {n}_name_in, {n}_name_out, {n}_sparsity_in, {n}_sparsity_out, '
        f"{n}_work, {n}_checkout, {n}_release}}" for n in export_function_names())
    return f"""\
/* driver N IN OUT: for every function of the table in order, read N samples of its inputs
   (doubles, one sample after the other, inputs in order) from IN, write the outputs to OUT,
   and print one line of metadata: name n_in n_out sz_arg sz_res sz_iw sz_w in: name:nnz... out: ... */
#include <stdio.h>
#include <stdlib.h>
#include "rpm_casadi_gen.h"

typedef struct {{
  const char *name;
  int (*eval)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);
  casadi_int (*n_in)(void);
  casadi_int (*n_out)(void);
  const char *(*name_in)(casadi_int);
  const char *(*name_out)(casadi_int);
  const casadi_int *(*sp_in)(casadi_int);
  const casadi_int *(*sp_out)(casadi_int);
  int (*work)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);
  int (*checkout)(void);
  void (*release)(int);
}} fun_t;

static const fun_t FUNS[] = {{
{rows}
}};

static casadi_int nnz(const casadi_int *sp) {{
  /* CasADi's compact dense form {{nrow, ncol, 1}}, else compressed columns {{nrow, ncol, colind..., row...}} */
  return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]];
}}

int main(int argc, char **argv) {{
  long n, k;
  size_t f;
  FILE *in, *out;
  if (argc != 4) return 2;
  n = atol(argv[1]);
  in = fopen(argv[2], "rb");
  out = fopen(argv[3], "wb");
  if (!in || !out) return 2;
  for (f = 0; f < sizeof FUNS / sizeof FUNS[0]; ++f) {{
    const fun_t *F = &FUNS[f];
    casadi_int n_in = F->n_in(), n_out = F->n_out(), sz_arg, sz_res, sz_iw, sz_w, i, tot_in = 0, tot_out = 0;
    const casadi_real **arg;
    casadi_real **res, *w, *x, *y;
    casadi_int *iw;
    int mem;
    if (F->work(&sz_arg, &sz_res, &sz_iw, &sz_w) != 0) return 3;
    printf("%s %lld %lld %lld %lld %lld %lld in:", F->name, (long long)n_in, (long long)n_out, (long long)sz_arg,
           (long long)sz_res, (long long)sz_iw, (long long)sz_w);
    for (i = 0; i < n_in; ++i) {{
      printf(" %s:%lld", F->name_in(i), (long long)nnz(F->sp_in(i)));
      tot_in += nnz(F->sp_in(i));
    }}
    printf(" out:");
    for (i = 0; i < n_out; ++i) {{
      printf(" %s:%lld", F->name_out(i), (long long)nnz(F->sp_out(i)));
      tot_out += nnz(F->sp_out(i));
    }}
    printf("\\n");
    arg = malloc((size_t)(sz_arg + 1) * sizeof *arg);
    res = malloc((size_t)(sz_res + 1) * sizeof *res);
    iw = malloc((size_t)(sz_iw + 1) * sizeof *iw);
    w = malloc((size_t)(sz_w + 1) * sizeof *w);
    x = malloc((size_t)tot_in * sizeof *x);
    y = malloc((size_t)tot_out * sizeof *y);
    if (!arg || !res || !iw || !w || !x || !y) return 4;
    mem = F->checkout();
    for (k = 0; k < n; ++k) {{
      casadi_int off = 0;
      if (fread(x, sizeof *x, (size_t)tot_in, in) != (size_t)tot_in) return 5;
      for (i = 0; i < n_in; ++i) {{
        arg[i] = x + off;
        off += nnz(F->sp_in(i));
      }}
      for (off = 0, i = 0; i < n_out; ++i) {{
        res[i] = y + off;
        off += nnz(F->sp_out(i));
      }}
      if (F->eval(arg, res, iw, w, mem) != 0) return 6;
      if (fwrite(y, sizeof *y, (size_t)tot_out, out) != (size_t)tot_out) return 7;
    }}
    F->release(mem);
    free((void *)arg); free(res); free(iw); free(w); free(x); free(y);
  }}
  return fclose(out) != 0;
}}
"""


@pytest.fixture(scope="module")
def driver_run(samples, lib, builds, tmp_path_factory):
    args, _ = samples
    d = tmp_path_factory.mktemp("driver")
    (d / "driver.c").write_text(_driver_source())
    exe = d / "driver"
    r = subprocess.run([CC, *CFLAGS, "-Werror", "-I", str(builds["pkg"]), str(d / "driver.c"), lib,
                        f"-Wl,-rpath,{os.path.dirname(lib)}", "-o", str(exe), "-lm"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    np.concatenate([np.hstack(args[name]).ravel() for name in FUNCS]).astype(np.float64).tofile(d / "in.bin")
    r = subprocess.run([str(exe), str(N), str(d / "in.bin"), str(d / "out.bin")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, f"driver exited {r.returncode}: {r.stderr}"
    meta = {line.split()[0]: line for line in r.stdout.splitlines()}
    flat = np.fromfile(d / "out.bin", dtype=np.float64)
    outs, at = {}, 0
    for name in FUNCS:
        sizes = [s[0] * s[1] for _, s, *_ in SPEC_OF[name].outputs]
        block = flat[at:at + N * sum(sizes)].reshape(N, sum(sizes))
        at += N * sum(sizes)
        outs[name] = np.split(block, np.cumsum(sizes)[:-1], axis=1)
    assert at == flat.size
    return meta, outs


@pytest.mark.parametrize("name", export_function_names())
def test_c_program_matches_sx(samples, driver_run, name):
    _, ref = samples
    meta, outs = driver_run
    spec = SPEC_OF[name]
    # The generated metadata agrees with the spec: counts, names, sizes (dense), work sizes.
    words = meta[name].split()
    n_in, n_out, sz_arg, sz_res = map(int, words[1:5])
    assert (n_in, n_out) == (len(spec.inputs), len(spec.outputs)) and sz_arg >= n_in and sz_res >= n_out
    expect = ["in:"] + [f"{n}:{s[0] * s[1]}" for n, s, *_ in spec.inputs] + \
             ["out:"] + [f"{n}:{s[0] * s[1]}" for n, s, *_ in spec.outputs]
    assert words[7:] == expect
    # Outputs in raw memory equal the SX matrices flattened column-major.
    for i, (g, r) in enumerate(zip(outs[name], ref[name], strict=True)):
        _assert_close(g, r, f"{name} output {spec.outputs[i][0]} (C program)")


# -- (2) warnings -----------------------------------------------------------------------------
def test_generated_file_compiles_with_werror(builds):
    """The generated file and the example compile with the shipped flags and -Werror (the CLI's build)."""
    (_, r), = builds["cli"].result()
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr[-3000:]


# -- (5) out of reach -------------------------------------------------------------------------
@pytest.mark.parametrize("mode", OPERATION_MODES)
def test_out_of_reach_gives_nan_everywhere(lib, mode):
    rng = np.random.default_rng(55)
    lo, hi = ([-0.5, -0.4, 0.1], [0.5, 0.4, 0.6]) if mode == "1R2T" else ([-0.6, -0.9, 0.1], [0.6, 0.9, 0.6])
    cand = rng.uniform(lo, hi, size=(4000, 3))
    with np.errstate(invalid="ignore"):
        unreachable = np.array([np.isnan(actuators(q4_of(mode, q), P.a, P.L)).any() for q in cand])
    q = cand[unreachable][:100]
    assert len(q) == 100
    n = len(q)
    data = {"q": q, "qd": rng.normal(size=(n, 3)), "qdd": rng.normal(size=(n, 3)), "w": np.ones((n, 4)),
            "fmin": -np.full((n, 4), 50.0), "fmax": np.full((n, 4), 50.0),
            "q0": q, "d": np.tile(actuators(q4_of(mode, [0.0, 0.0, 0.25]), P.a, P.L), (n, 1))}  # fk from q
    for spec in EXPORT_SPECS:
        name = spec.name(mode)
        for i, o in enumerate(_evaluate(ca.external(name, lib), [data[k] for k, *_ in spec.inputs])):
            assert np.all(np.isnan(o)), f"{name} output {spec.outputs[i][0]} is not all NaN out of reach"


# -- (3) cmake and make ------------------------------------------------------------------------
def _check_example_output(text):
    """The example's rows: t = 0 and td at rest against the independent reference, the rest against SX."""
    rows = [list(map(float, line.split())) for line in text.splitlines() if re.match(r"^\s*\d+\.\d{3}\s", line)]
    assert [r[0] for r in rows] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    motion = paper_motion("1R2T")
    forces = FUNCS["rpm_forces_1r2t"]
    for t, *f in rows:
        q, qd, qdd = (x[0] for x in motion.evaluate(t))
        if t in (0.0, 5.0):  # at rest: tau = G(q); F = J (J^T J)^-1 tau with J by central differences
            h = 1e-6
            J = np.column_stack([(actuators(q4_of("1R2T", q + h * e), P.a, P.L)
                                  - actuators(q4_of("1R2T", q - h * e), P.a, P.L)) / (2 * h) for e in np.eye(3)])
            ref = J @ np.linalg.solve(J.T @ J, grad_potential("1R2T", q, P))
        else:
            ref = np.asarray(forces(q, qd, qdd, np.ones(4))[0]).ravel()
        assert np.allclose(f, ref, rtol=0, atol=2e-6), (t, f, ref)
    assert re.search(r"^5001 samples at 1000 Hz: every output finite", text, re.M)
    z_out = P.L + OUT_OF_REACH_MARGIN
    assert re.search(rf"^out of reach: q = \(0 rad, 0 m, {z_out:g} m\) gives f = tau = NaN, detected$", text, re.M)


def _tool_build(builds, tool, compile_step):
    """The finished ``tool`` job (skipped if the tool is missing): every step passed, no warning, example checked."""
    if tool not in builds:
        pytest.skip(f"{tool} is not installed")
    done = builds[tool].result()
    _assert_steps_ok(done)
    assert "warning" not in done[compile_step][1].stdout + done[compile_step][1].stderr
    _check_example_output(done[-1][1].stdout)


def test_cmake_build_and_example(builds):
    _tool_build(builds, "cmake", compile_step=1)
    build = builds["cmake_dir"] / "build"
    assert (build / "librpm_casadi_gen.a").is_file() and (build / "librpm_casadi_gen.so").is_file()


def test_make_build_and_example(builds):
    _tool_build(builds, "make", compile_step=0)
    d = builds["make_dir"]
    assert all((d / p).is_file() for p in BUILD_PRODUCTS)
    _assert_steps_ok(_steps([["make", "clean"]], d))
    assert sorted(os.listdir(d)) == sorted(PACKAGE_FILES)


# -- (4) the command line ----------------------------------------------------------------------
def test_cli_codegen_build(builds):
    (cmd, r), = builds["cli"].result()
    assert r.returncode == 0, r.stderr
    d = builds["cli_dir"]
    assert sorted(os.listdir(d)) == sorted(PACKAGE_FILES + BUILD_PRODUCTS)
    for name in PACKAGE_FILES:
        assert re.search(rf"^\s+{re.escape(name)}\s+\d+ bytes$", r.stdout, re.M), name
    assert "built: " + ", ".join(BUILD_PRODUCTS) in r.stdout
    _check_example_output(r.stdout)
    # Its shared library is a valid CasADi external.
    q = np.array([0.05, 0.01, 0.24])
    f = ca.external("rpm_forces_2r1t", str(d / "librpm_casadi_gen.so"))
    got = np.asarray(f(q, [0.1, 0, 0], [0, 1, 0], [1, 2, 1, 1])[0]).ravel()
    ref = np.asarray(FUNCS["rpm_forces_2r1t"](q, [0.1, 0, 0], [0, 1, 0], [1, 2, 1, 1])[0]).ravel()
    assert np.allclose(got, ref, rtol=TOL, atol=TOL * max(1, np.abs(ref).max()))


def test_cli_bad_params_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from rpm_casadi.cli.main import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text("L = -0.33\n")
    (tmp_path / "empty").mkdir()
    for out in ("new", "empty"):
        assert main(["codegen", "--out", out, "--params", "bad.toml"]) == 2
        cap = capsys.readouterr()
        assert cap.out == "" and len(cap.err.strip().splitlines()) == 1 and "'L'" in cap.err
    assert not (tmp_path / "new").exists() and os.listdir(tmp_path / "empty") == []


# -- the package itself ------------------------------------------------------------------------
def test_package_files_and_readme(builds):
    d = builds["pkg"]
    assert sorted(os.listdir(d)) == sorted(PACKAGE_FILES)  # no temporary files left
    header = (d / "rpm_casadi_gen.h").read_text()
    readme = (d / "README.md").read_text()
    assert header.startswith("/*") and f"L = {P.L!r}" in header.split("*/")[0]
    for name in export_function_names():
        assert re.search(rf"\bint {name}\(const casadi_real\*\* arg", header), name
        assert f"`{name}`" in readme, name
    assert f"L = {P.L!r}" in readme and "column-major" in readme and "_work(" in readme


def test_build_without_compiler_is_a_solver_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-rpm")
    with pytest.raises(BuildError, match="no C compiler"):
        write_package(tmp_path / "pkg", P, build=True)
    assert sorted(os.listdir(tmp_path / "pkg")) == sorted(PACKAGE_FILES)


# -- the example's checks can fail -------------------------------------------------------------
_STUB = """\
#include <math.h>
#include <stdlib.h>
#include "rpm_casadi_gen.h"
/* Stand-ins returning %(value)s for every output. */
#define STUB(name, n_arg, n_res, sizes) \\
  int name(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem) { \\
    static const int sz[] = sizes; int i, j; (void)arg; (void)iw; (void)w; (void)mem; \\
    for (i = 0; i < n_res; ++i) for (j = 0; j < sz[i]; ++j) res[i][j] = %(value)s; return 0; } \\
  int name##_work(casadi_int *a, casadi_int *r, casadi_int *i, casadi_int *w) { \\
    *a = n_arg; *r = n_res; *i = 0; *w = 0; return 0; } \\
  int name##_checkout(void) { return 0; } \\
  void name##_release(int m) { (void)m; } \\
  void name##_incref(void) {} \\
  void name##_decref(void) {}
#define SIZES_F {4, 3}
#define SIZES_J {12}
STUB(rpm_forces_1r2t, 4, 2, SIZES_F)
STUB(rpm_jacobian_1r2t, 1, 1, SIZES_J)
void rpm_track_init(rpm_track_state *s) { (void)s; }
int rpm_1r2t_track_step(rpm_track_state *s, const casadi_real *q, const casadi_real *qd, const casadi_real *q_ref,
                        const casadi_real *qd_ref, const casadi_real *qdd_ref, casadi_real *f) {
  int i; (void)q; (void)qd; (void)q_ref; (void)qd_ref; (void)qdd_ref;
  s->scale = 1.0; s->saturated = 0; for (i = 0; i < 4; ++i) f[i] = %(value)s; return 0; }
"""


@pytest.mark.parametrize("value, message", [("NAN", "non-finite outputs"),
                                            ("0.0", "out-of-reach pose did not give NaN")])
def test_example_exits_nonzero_when_a_check_fails(builds, tmp_path, value, message):
    (tmp_path / "stub.c").write_text(_STUB % {"value": value})
    exe = tmp_path / "example"
    r = subprocess.run([CC, "-std=c99", "-O0", "-I", str(builds["pkg"]), str(builds["pkg"] / "example.c"),
                        str(tmp_path / "stub.c"), "-o", str(exe), "-lm"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and message in r.stderr, (r.returncode, r.stderr)


# -- the tracking step: C against Python over a whole tracked motion --------------------------------
def _track_state_type(n_params=0):
    """``rpm_track_state`` of the generated header (the README's layout); the parametric package's
    struct ends with ``p[n_params]``."""
    import ctypes

    d3, d4 = ctypes.c_double * 3, ctypes.c_double * 4

    class TrackState(ctypes.Structure):
        _fields_ = [("kp", d3), ("kd", d3), ("ki", d3), ("dt", ctypes.c_double), ("w", d4), ("fmin", d4),
                    ("fmax", d4), ("method", ctypes.c_int), ("integral", d3), ("qdd_cmd", d3),
                    ("scale", ctypes.c_double), ("saturated", ctypes.c_int)]
        if n_params:
            _fields_.append(("p", ctypes.c_double * n_params))

    return TrackState, d3, d4


def _closed_loop(mode, method, spread, widen, params=P):
    """A Python closed loop (+50 % platform mass, integral action, bounds about the feedforward's range
    scaled by ``spread`` and widened by ``widen``) with the model of ``params``: (motion, split, ctrl, result)."""
    from rpm_casadi import ForceSplit, Mechanism, PlantSetup, TrackingController, track

    mech = Mechanism(mode, params=params)
    motion = paper_motion(mode, 0.3)
    ff = mech.distribute(*motion.evaluate(np.linspace(0, 0.3, 61)), split=method).F
    lo, hi = ff.min(axis=0), ff.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * spread + widen
    split = ForceSplit(method, fmin=centre - half, fmax=centre + half)
    ctrl = TrackingController(mech, split, ki=[2000.0, 3000.0, 4000.0], dt=2e-3)
    r = track(mech, motion, controller=ctrl, plant=PlantSetup(payload=0.5 * params.m_platform), rate=500.0,
              compare=False)
    return motion, split, ctrl, r


def _replay(so, s, mode, method, motion, r):
    """rpm_<m>_track_step fed the closed loop's states: forces (N, 4), saturated (N,), scale (N,)."""
    import ctypes

    from rpm_casadi.codegen.track import TRACK_METHODS, track_step_name

    d3, d4 = ctypes.c_double * 3, ctypes.c_double * 4
    s.method = TRACK_METHODS[method]
    step = getattr(so, track_step_name(mode))
    qdd_ref = motion.evaluate(r.t)[2]
    f = d4()
    F, sat, scale = np.zeros((len(r.t), 4)), np.zeros(len(r.t), dtype=bool), np.zeros(len(r.t))
    for k in range(len(r.t)):
        assert step(ctypes.byref(s), *(d3(*v) for v in (r.q[k], r.qd[k], r.q_ref[k], r.qd_ref[k], qdd_ref[k])),
                    f) == 0
        F[k], sat[k], scale[k] = f[:], bool(s.saturated), s.scale
    return F, sat, scale


def _set_controller(so, s, ctrl, split):
    import ctypes

    so.rpm_track_init(ctypes.byref(s))
    s.kp[:], s.kd[:], s.ki[:], s.dt = ctrl.kp, ctrl.kd, ctrl.ki, ctrl.dt
    s.w[:], s.fmin[:], s.fmax[:] = split.w.tolist(), split.lower.tolist(), split.upper.tolist()


@pytest.mark.parametrize("mode, method, spread, widen", [("1R2T", "exact", 1.0, 0.0),
                                                          ("2R1T", "zero-reaction", 1.1, 2.0)])
def test_track_step_matches_python_over_a_tracked_motion(lib, mode, method, spread, widen):
    """rpm_<m>_track_step fed the states of a Python closed loop (+50 % platform mass, integral action,
    bounds about the feedforward's range: tight in 1R2T, so samples saturate both ways) gives the
    Python controller's forces, flags and integral to 1e-12."""
    import ctypes

    from rpm_casadi.codegen.track import TRACK_METHODS, track_step_name

    state_t, d3, d4 = _track_state_type()
    so = ctypes.CDLL(lib)
    motion, split, ctrl, r = _closed_loop(mode, method, spread, widen)
    s = state_t()
    _set_controller(so, s, ctrl, split)
    F, sat, scale = _replay(so, s, mode, method, motion, r)
    step = getattr(so, track_step_name(mode))
    qdd_ref = motion.evaluate(r.t)[2]
    f = d4()
    assert np.all(np.isfinite(r.q))
    _assert_close(F, r.F, f"{mode} {method} track step")
    assert np.array_equal(sat, r.saturated)
    assert np.allclose(s.integral[:], ctrl.integral, rtol=1e-12, atol=1e-15)
    assert np.allclose(s.qdd_cmd[:], ctrl.qdd_cmd, rtol=1e-12, atol=1e-12)
    if mode == "1R2T":  # both saturation branches were taken (feedback scaled down; dropped, a = 0), and none
        assert ((scale > 0) & (scale < 1)).sum() > 10 and (sat & (scale == 0)).sum() > 10 and (~sat).sum() > 5
    s.method = 99
    assert step(ctypes.byref(s), *(d3(*v) for v in (r.q[0], r.qd[0], r.q_ref[0], r.qd_ref[0], qdd_ref[0])), f) == 2
    s.method = TRACK_METHODS[method]
    far = d3(0.0, 0.0, P.L + OUT_OF_REACH_MARGIN)
    assert step(ctypes.byref(s), far, d3(), far, d3(), d3(), f) == 1


def test_parametric_track_step_uses_its_parameters(builds):
    """The parametric package's step: ``rpm_track_init`` sets p to the nominal parameters; with the
    fitted set copied into p it gives the Python controller of that model (1e-12), and with the
    nominal p it does not (so p is really read)."""
    import ctypes
    import dataclasses

    from rpm_casadi.model.parametric import parameter_layout, parameter_vector

    so = ctypes.CDLL(builds["plib"].result())
    n = len(parameter_layout())
    state_t, _, _ = _track_state_type(n)
    fitted = dataclasses.replace(P, m_platform=1.4 * P.m_platform, L=P.L * 1.02)
    motion, split, ctrl, r = _closed_loop("1R2T", "exact", 1.0, 0.0, params=fitted)
    s = state_t()
    _set_controller(so, s, ctrl, split)
    assert np.array_equal(s.p[:], parameter_vector(P))
    F_nominal, _, _ = _replay(so, s, "1R2T", "exact", motion, r)
    assert np.max(np.abs(F_nominal - r.F)) > 1e-3
    _set_controller(so, s, ctrl, split)
    s.p[:] = parameter_vector(fitted).tolist()
    F, sat, _ = _replay(so, s, "1R2T", "exact", motion, r)
    _assert_close(F, r.F, "parametric track step")
    assert np.array_equal(sat, r.saturated) and sat.any()
    assert np.allclose(s.integral[:], ctrl.integral, rtol=1e-12, atol=1e-15)
