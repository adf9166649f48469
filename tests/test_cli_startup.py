"""The command line starts at once: each command's module is imported only when that command runs."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys

import pytest

cli_main = importlib.import_module("rpm_casadi.cli.main")  # the module (rpm_casadi.cli.main is also the function)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: Modules that the top-level --help (and the import of the CLI) must not import.
HEAVY = ("matplotlib", "casadi", "numpy", "qpsolvers", "scipy", "rpm_casadi.model", "rpm_casadi.backend",
         "rpm_casadi.mechanism", "rpm_casadi.plotting", "rpm_casadi.visualization")


_MAIN = "import importlib\nm = importlib.import_module('rpm_casadi.cli.main')\n"


def _imported_after(code: str, *, cwd: str, env: dict[str, str] | None = None) -> dict[str, list[str]]:
    """Run ``code`` in a fresh interpreter; which heavy and which command modules it imported."""
    probe = (f"import sys, json\n{code}\n"
             "mods = sorted(sys.modules)\n"
             f"heavy = [m for m in mods if any(m == h or m.startswith(h + '.') for h in {HEAVY!r})]\n"
             "cmds = [m for m in mods if m.startswith('rpm_casadi.cli.') and m.endswith('_cmd')]\n"
             "print(json.dumps({'heavy': heavy, 'commands': cmds}), file=sys.__stderr__)\n")
    env = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), **(env or {})}
    done = subprocess.run([sys.executable, "-c", probe], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    return json.loads(last)


def _registered(name: str) -> list[tuple[str, str | None]]:
    """The (name, help) pairs that the module of command ``name`` registers on a fresh subparsers action."""
    sub = argparse.ArgumentParser().add_subparsers()
    cli_main.command_module(name).register(sub)
    return [(a.dest, a.help) for a in sub._choices_actions]


@pytest.mark.parametrize("name", list(cli_main.COMMANDS))
def test_table_agrees_with_each_modules_registration(name):
    module, line = cli_main.COMMANDS[name]
    assert importlib.import_module(f"rpm_casadi.cli.{module}") is cli_main.command_module(name)
    assert _registered(name) == [(name, line)]


def test_every_command_module_is_in_the_table():
    here = os.path.join(ROOT, "rpm_casadi", "cli")
    on_disk = {f[:-3] for f in os.listdir(here) if f.endswith("_cmd.py")}
    assert on_disk == {m for m, _ in cli_main.COMMANDS.values()}


def test_help_lists_every_command_with_its_line(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main.main(["--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for name, (_, line) in cli_main.COMMANDS.items():
        assert f"{name} {' '.join(line.split())}" in out


@pytest.mark.parametrize("name", list(cli_main.COMMANDS))
def test_help_of_each_command(name, capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main.main([name, "--help"])
    assert exc.value.code == 0
    assert f"usage: rpm-casadi {name}" in capsys.readouterr().out


def test_full_and_lazy_parsers_agree_on_a_command_line():
    argv = ["-v", "solve", "--mode", "1R2T", "--rate", "200", "--no-plot"]
    full = vars(cli_main.build_parser().parse_args(argv))
    lazy = vars(cli_main.build_parser(["solve"]).parse_args(argv))
    assert full.keys() == lazy.keys()
    assert {k: v for k, v in full.items() if k != "_subparsers"} == {k: v for k, v in lazy.items()
                                                                     if k != "_subparsers"}


@pytest.mark.parametrize(("argv", "expected"), [
    (["solve", "--mode", "1R2T"], "solve"), (["-v", "-q", "dme"], "dme"), (["--", "params"], "params"),
    (["--help"], None), (["-v"], None), (["sovle"], None), ([], None),
])
def test_command_in(argv, expected):
    assert cli_main.command_in(argv) == expected


def test_unknown_command_names_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main.main(["sovle"])
    assert exc.value.code == cli_main.EXIT_USAGE
    err = capsys.readouterr().err
    assert "invalid choice: 'sovle'" in err
    for name in cli_main.COMMANDS:
        assert f"'{name}'" in err


def test_view_names_are_the_views_drawn():
    from rpm_casadi.cli.view_cmd import VIEW_NAMES
    from rpm_casadi.visualization import VIEWS

    assert VIEW_NAMES == tuple(VIEWS)


def test_importing_the_cli_and_its_help_import_nothing_heavy(tmp_path):
    got = _imported_after(_MAIN + "try:\n    m.main(['--help'])\nexcept SystemExit:\n    pass",
                          cwd=str(tmp_path))
    assert got == {"heavy": [], "commands": []}


def test_solve_help_and_run_without_a_figure_import_no_matplotlib(tmp_path):
    got = _imported_after(_MAIN + "try:\n    m.main(['solve', '--help'])\nexcept SystemExit:\n    pass",
                          cwd=str(tmp_path))
    assert not [m for m in got["heavy"] if m.split(".")[0] in ("matplotlib", "qpsolvers")]
    # solve's --animate options come from animate_cmd (and its --views from view_cmd), both light
    assert "rpm_casadi.cli.solve_cmd" in got["commands"]
    assert set(got["commands"]) <= {f"rpm_casadi.cli.{m}" for m in ("solve_cmd", "animate_cmd", "view_cmd")}
    argv = ["solve", "--mode", "1R2T", "--rate", "50", "--no-plot", "--no-compile", "--out", "f.csv"]
    got = _imported_after(_MAIN + f"assert m.main({argv!r}) == 0", cwd=str(tmp_path))
    assert (tmp_path / "f.csv").stat().st_size > 0
    assert not [m for m in got["heavy"] if m.split(".")[0] in ("matplotlib", "qpsolvers")]


def test_every_commands_help_imports_nothing_heavy(tmp_path):
    """``rpm-casadi <command> --help``, for every command, in one fresh process: the full parser (every
    command's module) and each help text load neither numpy nor CasADi nor matplotlib."""
    code = (_MAIN + "import contextlib, io\n"
            "m.build_parser()\n"
            "for name in m.COMMANDS:\n"
            "    with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "        try:\n"
            "            m.main([name, '--help'])\n"
            "        except SystemExit as exc:\n"
            "            assert exc.code == 0, (name, exc.code)\n"
            "    assert f'usage: rpm-casadi {name}' in out.getvalue(), name\n")
    got = _imported_after(code, cwd=str(tmp_path))
    assert got["heavy"] == []
    assert set(got["commands"]) == {f"rpm_casadi.cli.{m}" for m, _ in cli_main.COMMANDS.values()}


@pytest.mark.slow  # two fresh interpreters (the command and its helper): about 1.5 s of CPU time
@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="the figure helper needs a second CPU")
def test_solve_draws_its_figure_in_the_helper_process(tmp_path):
    """A fresh ``rpm-casadi solve`` with its figure: drawn by the helper, so the command's own process
    never imports matplotlib; the figure is a whole PNG with the forces' panels."""
    argv = ["solve", "--mode", "1R2T", "--duration", "0.5", "--rate", "100", "--no-compile", "--fmin", "-2",
            "--fmax", "2"]
    code = _MAIN + f"assert m.main({argv!r}) in (0, 3)"
    got = _imported_after(code, cwd=str(tmp_path), env={"RPM_CASADI_FIGURE_HELPER": "1"})
    assert not [m for m in got["heavy"] if m.split(".")[0] == "matplotlib"]
    png = (tmp_path / "forces.png").read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 20_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["forces.csv", "forces.png"]  # no temporary left


def test_the_names_the_parsers_show_are_the_librarys():
    from rpm_casadi.analysis.maps import DEFAULT_GRID, MAX_GRID
    from rpm_casadi.cli import names
    from rpm_casadi.description.modes import OPERATION_MODES
    from rpm_casadi.export import INTEGRATORS
    from rpm_casadi.optimal import DEFAULT_INTERVALS, DEFAULT_MARGIN, OBJECTIVES
    from rpm_casadi.sweep.metrics import METRICS
    from rpm_casadi.topp import DEFAULT_SMOOTH_GRID
    from rpm_casadi.trajectories import PAPER_DURATION

    assert names.PAPER_DURATION == PAPER_DURATION and names.OPERATION_MODES == tuple(OPERATION_MODES)
    assert (names.DEFAULT_MAP_GRID, names.MAX_MAP_GRID) == (DEFAULT_GRID, MAX_GRID)
    assert (names.OBJECTIVES, names.OPTIMAL_INTERVALS, names.OPTIMAL_MARGIN) == (tuple(OBJECTIVES),
                                                                                 DEFAULT_INTERVALS, DEFAULT_MARGIN)
    assert names.INTEGRATORS == tuple(INTEGRATORS) and names.SWEEP_METRICS == tuple(METRICS)
    assert names.DEFAULT_SMOOTH_GRID == DEFAULT_SMOOTH_GRID


def test_figure_formats_are_matplotlibs():
    from matplotlib.backend_bases import FigureCanvasBase

    from rpm_casadi.plotting.backend import FIGURE_FORMATS

    assert sorted(FIGURE_FORMATS) == sorted(FigureCanvasBase.get_supported_filetypes())


def test_the_package_and_the_top_level_parser_import_no_numpy(tmp_path):
    """``import rpm_casadi`` and the parser of ``--help`` (built in full for it) load only light modules:
    numpy comes with the first name that needs it (``rc.Mode``), CasADi with ``rc.Mechanism``."""
    code = ("import rpm_casadi as rc, argparse\n"
            "light = [m for m in ('numpy', 'casadi') if m in sys.modules]\n"
            "m = __import__('rpm_casadi.cli.main', fromlist=['build_parser'])\n"
            "m.build_parser(())\n"
            "light += [m for m in ('numpy', 'casadi') if m in sys.modules]\n"
            "mode = rc.Mode\n"
            "assert 'numpy' in sys.modules and 'casadi' not in sys.modules, 'rc.Mode'\n"
            "import rpm_casadi.description as d, rpm_casadi.drives as dr, rpm_casadi.trajectories as t\n"
            "assert mode is d.Mode and rc.Drives is dr.Drives and rc.Scenario is t.Scenario\n"
            "assert rc.drives is dr and 'Trajectory' in dir(rc) and 'io' in dir(rc)\n"
            "assert light == [], light")
    got = _imported_after(code, cwd=str(tmp_path))
    assert [m for m in got["heavy"] if m.split(".")[0] in ("casadi", "matplotlib")] == []


def test_the_root_lazy_tables_name_what_exists():
    import rpm_casadi as rc

    here = os.path.join(ROOT, "rpm_casadi")
    on_disk = {d for d in os.listdir(here) if os.path.isfile(os.path.join(here, d, "__init__.py"))}
    assert rc._SUBPACKAGES == on_disk
    light = {n: s for n, s in rc._LAZY.items() if s in ("description", "drives", "trajectories")}
    assert len(light) == 21  # the names that were imported eagerly before; the rest need CasADi
    for name, sub in light.items():
        assert name in importlib.import_module(f"rpm_casadi.{sub}").__all__, (name, sub)
