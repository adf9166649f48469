"""``rpm-casadi solve --drives FILE`` (in-process): the drive columns, the sizing table, --weights drives,
and ``--time-optimal --drives`` without force bounds."""

from __future__ import annotations

import io
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

from rpm_casadi.cli.main import main
from rpm_casadi.drives import EXAMPLE_DRIVES_TOML, example_drives
from rpm_casadi.io.table import read_table

WEAK = """
[drive.1]
ratio = 628.3
efficiency = 0.9
rotor_inertia = 2e-5
viscous = 3e-4
coulomb = 0.02
peak_torque = 0.3
rated_torque = 0.2
max_speed = 150.0
corner_speed = 40.0
"""


def _run(argv: list[str]) -> tuple[int, str]:
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(argv)
    return code, buf.getvalue()


def _weak_file(tmp_path: Path) -> Path:
    text = WEAK + WEAK.replace("drive.1", "drive.2") + WEAK.replace("drive.1", "drive.3") + WEAK.replace(
        "drive.1", "drive.4").replace("ratio = 628.3", "ratio = 20.0")
    p = tmp_path / "weak.toml"
    p.write_text(text)
    return p


def test_solve_appends_drive_columns(tmp_path: Path) -> None:
    drives = tmp_path / "d.toml"
    drives.write_text(EXAMPLE_DRIVES_TOML)
    out = tmp_path / "f.csv"
    code, text = _run(["solve", "--mode", "1R2T", "--duration", "1", "--rate", "2000", "--drives", str(drives),
                       "--out", str(out), "--no-plot"])
    assert code == 0
    assert "drive sizing" in text and "all drives pass" in text
    cols = read_table(out, text_columns=("mode",))
    for name in ("w1", "w4", "tm1", "tm4", "i1", "i4", "pe"):
        assert name in cols
    dr = example_drives()
    t = cols["t"]
    for i in range(4):
        d = cols[f"d{i + 1}"]
        w, tm, f = cols[f"w{i + 1}"], cols[f"tm{i + 1}"], cols[f"f{i + 1}"]
        # w = r d' (d' by differences of the written actuator values)
        np.testing.assert_allclose(w[1:-1], dr.r[i] * np.gradient(d, t)[1:-1], rtol=1e-3,
                                   atol=1e-3 * np.abs(w).max())
        # tm - F / (r eta) - b w - c sign(w) = Jm r d'' = Jm w'
        rest = tm - f / (dr.r[i] * dr.eta[i]) - dr.b[i] * w - dr.c[i] * np.sign(w)
        np.testing.assert_allclose(rest[2:-2], dr.Jm[i] * np.gradient(w, t)[2:-2], rtol=1e-2,
                                   atol=1e-2 * np.abs(rest).max())
        np.testing.assert_allclose(cols[f"i{i + 1}"], tm / dr.kt[i], rtol=1e-12)  # type: ignore[index]


def test_weights_drives(tmp_path: Path) -> None:
    drives = tmp_path / "d.toml"
    drives.write_text(EXAMPLE_DRIVES_TOML)
    code, text = _run(["solve", "--mode", "1R2T", "--weights", "drives", "--drives", str(drives), "--out",
                       str(tmp_path / "f.csv"), "--no-plot"])
    assert code == 0 and "weights 0.000903" in text
    code, _ = _run(["solve", "--mode", "1R2T", "--weights", "drives", "--out", str(tmp_path / "g.csv"), "--no-plot"])
    assert code == 2 and not (tmp_path / "g.csv").exists()


def test_time_optimal_with_drives_alone(tmp_path: Path) -> None:
    drives = _weak_file(tmp_path)
    out = tmp_path / "t.csv"
    code, text = _run(["solve", "--mode", "1R2T", "--time-optimal", "--drives", str(drives), "--grid", "300",
                       "--rate", "20000", "--out", str(out), "--no-plot"])
    assert code == 0, text
    assert "time-optimal duration" in text and "drive sizing" in text
    cols = read_table(out, text_columns=("mode",))
    w = np.stack([cols[f"w{i}"] for i in range(1, 5)], axis=1)
    tm = np.stack([cols[f"tm{i}"] for i in range(1, 5)], axis=1)
    # the envelope by hand: 0.3 N m to 40 rad/s, falling linearly to 0 at 150 rad/s
    E = np.where(np.abs(w) <= 40.0, 0.3, 0.3 * (150.0 - np.abs(w)) / 110.0)
    assert np.all(np.abs(w) <= 150.0 * (1 + 1e-9))
    assert np.all(np.abs(tm) <= E + 1e-6 * 0.3)
    assert np.max(np.abs(tm) / np.maximum(E, 1e-12)) > 0.99  # the motion rides on the envelope
