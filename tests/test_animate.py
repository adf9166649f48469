"""Animations: frame count and size, both modes and the switch, streamed output, the commands."""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from rpm_casadi.cli.main import build_parser, main  # noqa: E402
from rpm_casadi.io.forces_csv import read_forces_csv  # noqa: E402
from rpm_casadi.visualization import animate, has_mp4, read_motion_record  # noqa: E402
from rpm_casadi.visualization.writers import GifWriter  # noqa: E402

DPI = 20          # tiny frames: (7.5 x 7 in) * 20 = 150 x 140 pixels for one view
SIZE_1 = (150, 140)


@pytest.fixture(scope="module")
def scenario_csv(tmp_path_factory):
    """The paper scenario at td = 0.4 s, 50 Hz, as `rpm-casadi solve` writes it."""
    path = tmp_path_factory.mktemp("motion") / "forces.csv"
    assert main(["solve", "--duration", "0.4", "--rate", "50", "--out", str(path), "--no-plot"]) == 0
    return path


def gif_frames(path):
    with Image.open(path) as img:
        durations = []
        for k in range(img.n_frames):
            img.seek(k)
            durations.append(img.info["duration"])
        return img.n_frames, img.size, durations


def test_the_record_of_a_scenario(scenario_csv):
    rec = read_motion_record(scenario_csv)
    table = read_forces_csv(scenario_csv)
    assert rec.n_phases == 2 and rec.phase_modes() == ["1R2T", "2R1T"]
    assert np.allclose(rec.phase_starts(), [0.4])
    assert rec.duration == pytest.approx(0.8)
    # At the samples' own times the record gives the file's rows (phase 1 owns the switch instant).
    q4, F, phase = rec.at(table["t"][:21])
    assert np.allclose(q4, np.column_stack([table[c][:21] for c in ("theta", "phi", "x", "z")]))
    assert np.allclose(F, np.column_stack([table[f"f{i}"][:21] for i in range(1, 5)]))
    assert np.all(phase == 0)
    # Halfway between two samples of phase 2: the mean of the two rows.
    q4, F, phase = rec.at(np.array([0.5 * (table["t"][30] + table["t"][31])]))
    rows = np.column_stack([table[f"f{i}"][30:32] for i in range(1, 5)])
    assert phase[0] == 1 and np.allclose(F[0], rows.mean(axis=0))


@pytest.mark.parametrize("fps, speed", [(10.0, 1.0), (5.0, 0.5)])
def test_gif_frame_count_and_size(tmp_path, scenario_csv, fps, speed):
    out = tmp_path / "m.gif"
    n = animate(str(scenario_csv), out, fps=fps, speed=speed, dpi=DPI)
    expect = math.floor(0.8 * fps / speed + 1e-9) + 1
    frames, size, durations = gif_frames(out)
    assert n == frames == expect
    assert size == SIZE_1
    # GIF delays are whole hundredths of a second; they add up to the frame rate's time.
    assert abs(sum(durations) - 1000 * expect / fps) <= 10
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_the_frames_show_the_motion(tmp_path):
    sol = rc.solve_trajectory("1R2T", rc.paper_motion("1R2T", duration=0.3).sample(100.0))
    out = tmp_path / "one.gif"
    assert animate(sol, out, fps=10, dpi=DPI, forces=True, views=2) == 4
    with Image.open(out) as img:
        assert img.size == (12 * DPI, 7 * DPI)
        first = np.asarray(img.convert("RGB")).copy()
        img.seek(img.n_frames - 1)
        last = np.asarray(img.convert("RGB")).copy()
    assert np.mean(np.any(first != last, axis=2)) > 0.005


def test_the_gif_is_streamed(tmp_path):
    """Each frame is in the file once written: nothing is held back for the end (bounded memory)."""
    path = tmp_path / "s.gif"
    w = GifWriter(str(path), 10.0)
    rng = np.random.default_rng(1)
    sizes = []
    for _ in range(4):
        frame = np.full((60, 80, 3), 255, dtype=np.uint8)
        frame[rng.integers(0, 60, 200), rng.integers(0, 80, 200)] = (200, 30, 30)
        w.write(frame)
        sizes.append(path.stat().st_size)
    w.close()
    assert all(b > a for a, b in zip(sizes[:-1], sizes[1:], strict=True))
    assert gif_frames(path)[:2] == (4, (80, 60))


def test_mp4(tmp_path, scenario_csv):
    if not has_mp4():
        pytest.skip("MP4 needs imageio-ffmpeg (pip install 'rpm-casadi[video]'); not installed here")
    import imageio_ffmpeg

    out = tmp_path / "m.mp4"
    n = animate(str(scenario_csv), out, fps=10, dpi=DPI)
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == frames == 9 and seconds == pytest.approx(0.9, abs=0.05)
    assert out.read_bytes()[4:8] == b"ftyp"


def test_a_motion_without_forces(tmp_path):
    csv = tmp_path / "q.csv"
    t = np.linspace(0.0, 0.5, 11)
    rows = ["t,theta,phi,x,z"] + [f"{ti},{0.1 * ti},0,{-0.01 * ti},{0.24 - 0.02 * ti}" for ti in t]
    csv.write_text("\n".join(rows) + "\n")
    rec = read_motion_record(csv)
    assert rec.F is None and rec.phase_modes() == ["4DOF"]
    assert animate(str(csv), tmp_path / "q.gif", fps=4, dpi=DPI) == 3
    with pytest.raises(rc.InputError, match="no forces"):
        animate(str(csv), tmp_path / "f.gif", fps=4, dpi=DPI, forces=True)


@pytest.mark.parametrize("text, words", [
    ("", "empty file"),
    ("t,theta,x,z\n0,0,0,0.24\n", "missing column phi"),
    ("t,theta,phi,x,z\n0,0,0,0,abc\n", "line 2 column 5 (z)"),
    ("t,theta,phi,x,z\n0,0,0,0,0.24\n0.1,0,0\n", "line 3: 3 fields"),
    ("t,mode,theta,phi,x,z\n0,3R,0,0,0,0.24\n", "unknown mode '3R'"),
    ("t,theta,phi,x,z\n0,0,0,0,0.24\n0.1,0,0,0,nan\n", "finite"),
])
def test_bad_files(tmp_path, text, words):
    csv = tmp_path / "bad.csv"
    csv.write_text(text)
    with pytest.raises(rc.InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        read_motion_record(csv)


def test_bad_options(tmp_path, scenario_csv):
    with pytest.raises(rc.InputError, match=".gif or .mp4"):
        animate(str(scenario_csv), tmp_path / "m.avi")
    with pytest.raises(rc.InputError, match="fps"):
        animate(str(scenario_csv), tmp_path / "m.gif", fps=0)
    with pytest.raises(rc.InputError, match="more than"):
        animate(str(scenario_csv), tmp_path / "m.gif", fps=1e6)
    with pytest.raises(rc.InputError, match="one or two views"):
        animate(str(scenario_csv), tmp_path / "m.gif", views=4)
    assert not list(tmp_path.iterdir())


# -- the commands ----------------------------------------------------------------------------------


def test_animate_command(tmp_path, scenario_csv, capsys):
    out = tmp_path / "m.gif"
    assert main(["animate", str(scenario_csv), "--out", str(out), "--fps", "5", "--speed", "2", "--dpi", str(DPI),
                 "--forces"]) == 0
    assert gif_frames(out)[0] == 3
    assert "3 frames" in capsys.readouterr().out


@pytest.mark.parametrize("argv, status, words", [
    (["missing.csv"], 2, "no such file"),
    (["{csv}", "--out", "m.avi"], 2, ".gif or .mp4"),
    (["{csv}", "--fps", "-1"], 2, "fps"),
    (["{csv}", "--views", "iso,top,side"], 2, "one or two views"),
    (["{far}"], 1, "limb 1"),
])
def test_animate_command_errors(tmp_path, capsys, scenario_csv, argv, status, words):
    far = tmp_path / "far.csv"
    far.write_text("t,mode,theta,phi,x,z\n0,1R2T,0,0,0,0.24\n0.1,1R2T,0,0,0,0.40\n")
    argv = [a.format(csv=scenario_csv, far=far) for a in argv]
    argv = [str(tmp_path / a) if a in ("missing.csv", "m.avi") else a for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "m.gif")]
    assert main(["animate", *argv]) == status
    err = capsys.readouterr().err
    assert words in err and "rpm-casadi animate: error" in err
    assert not (tmp_path / "m.gif").exists()


def test_solve_animate_shortcut(tmp_path, capsys):
    csv, gif = tmp_path / "f.csv", tmp_path / "f.gif"
    assert main(["solve", "--mode", "2R1T", "--duration", "0.3", "--rate", "50", "--out", str(csv), "--no-plot",
                 "--animate", str(gif), "--animate-fps", "10", "--animate-dpi", str(DPI)]) == 0
    assert gif_frames(gif)[:2] == (4, SIZE_1)
    assert f"wrote {gif}" in capsys.readouterr().out


def test_animate_shortcut_options():
    parser = build_parser()
    for command in ("solve", "optimize"):
        args = parser.parse_args([command, "--animate", "x.mp4" if has_mp4() else "x.gif", "--animate-fps", "12"])
        assert args.animate_fps == 12.0 and args.animate_speed == 1.0
    with pytest.raises(SystemExit) as exc:      # refused when the options are read, before any work
        main(["solve", "--animate", "x.avi"])
    assert exc.value.code == 2
    assert main(["solve", "--out", "-", "--no-plot", "--duration", "0.2", "--rate", "20", "--animate", "x.gif"]) == 2
