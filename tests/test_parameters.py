import dataclasses
import math

import numpy as np
import pytest

from rpm_casadi import ParameterError, Parameters, load_parameters
from rpm_casadi.cli.main import main


def test_defaults_are_the_papers_values():
    p = Parameters()
    assert (p.a, p.L, p.m_platform) == (0.09, 0.33, 0.254)
    assert p.m_links == (0.238, 0.238, 0.393)
    assert p.m_sliders == (0.053, 0.053, 0.041)
    assert p.I_rotor == 1.0e-4 and p.g == 9.81
    # docs/model.md: thin disc of radius a about o', slender rods.
    assert np.allclose(p.I_platform, np.diag([0.254 * 0.09**2 / 4, 0.254 * 0.09**2 / 4, 0.254 * 0.09**2 / 2]))
    assert np.allclose(p.I_links, [m * 0.33**2 / 12 for m in (0.238, 0.238, 0.393)])


def test_toml_round_trip(tmp_path, capsys):
    assert main(["params"]) == 0
    text = capsys.readouterr().out
    f = tmp_path / "p.toml"
    f.write_text(text)
    assert load_parameters(f) == Parameters()
    odd = Parameters(a=0.1 / 3, m_links=(0.1, 0.2, 0.30000000000000004), g=0.0)
    odd.save(f)
    assert load_parameters(f) == odd


def test_partial_file_derives_inertias(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("m_platform = 0.5\nL = 0.4\n")
    p = load_parameters(f)
    assert p.m_platform == 0.5 and p.a == 0.09
    assert math.isclose(p.I_platform[2][2], 0.5 * 0.09**2 / 2)
    assert math.isclose(p.I_links[2], 0.393 * 0.4**2 / 12)


@pytest.mark.parametrize("text, key", [
    ("a = 0.0", "a"),
    ("L = -0.3", "L"),
    ("m_platform = 0", "m_platform"),
    ("m_links = [0.2, -0.1, 0.3]", "m_links"),
    ("m_sliders = [0.2, 0.1]", "m_sliders"),
    ("I_links = [0.1, -1e-3, 0.1]", "I_links"),
    ("I_rotor = -1e-4", "I_rotor"),
    ("I_platform = [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]", "I_platform"),
    ("I_platform = [[1, 0, 0], [0, -1, 0], [0, 0, 1]]", "I_platform"),
    ("g = nan", "g"),
    ("a = 'big'", "a"),
    ("lenght = 0.3", "lenght"),
])
def test_invalid_values_name_the_key(tmp_path, text, key):
    f = tmp_path / "p.toml"
    f.write_text(text + "\n")
    with pytest.raises(ParameterError) as ei:
        load_parameters(f)
    assert ei.value.key == key
    assert repr(key) in str(ei.value)


def test_parameters_are_immutable_and_hashable():
    p = Parameters()
    with pytest.raises(dataclasses.FrozenInstanceError, match="'a'"):
        p.a = 1.0
    assert p.a == 0.09
    assert hash(p) == hash(Parameters()) and {p: 1}[Parameters()] == 1
    q = p.replace(a=0.1)
    assert q != p and q.a == 0.1 and p.a == 0.09
    with pytest.raises(ParameterError) as ei:
        p.replace(L=-0.3)
    assert ei.value.key == "L" and "'L'" in str(ei.value)


def test_bad_toml_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("a = = 1\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_parameters(f)
    with pytest.raises(ParameterError, match="cannot read"):
        load_parameters(tmp_path / "missing.toml")


def test_replace_derives_the_derived_inertias_again_and_keeps_explicit_ones():
    from rpm_casadi.description import Parameters as P
    m, a, L = 0.5, 0.1, 0.4
    disc = ((m * a * a / 4, 0, 0), (0, m * a * a / 4, 0), (0, 0, m * a * a / 2))  # thin disc, by hand
    got = P().replace(m_platform=m, a=a).I_platform
    assert np.allclose(got, disc, rtol=1e-14, atol=0)
    assert P().replace(m_platform=m).I_platform == P(m_platform=m).I_platform
    assert np.allclose(P().replace(L=L).I_links, [mi * L * L / 12 for mi in P().m_links], rtol=1e-14)
    assert P().replace(m_links=(0.1, 0.2, 0.3)).I_links == P(m_links=(0.1, 0.2, 0.3)).I_links
    # Twice in a row, and across a pickle: still derived.
    import pickle
    twice = pickle.loads(pickle.dumps(P().replace(a=a))).replace(m_platform=m)
    assert twice.I_platform == P(a=a, m_platform=m).I_platform
    # Explicit inertias are kept, given to the constructor or to replace.
    mine = ((1e-3, 0.0, 0.0), (0.0, 1e-3, 0.0), (0.0, 0.0, 2e-3))
    assert P(I_platform=mine).replace(m_platform=m).I_platform == mine
    assert P().replace(I_platform=mine).replace(a=a).I_platform == mine
    assert P(I_links=(1e-3,) * 3).replace(L=L).I_links == (1e-3,) * 3
    assert P(I_platform=mine).replace(L=L).I_links == P(L=L).I_links  # the other one stays derived


# -- issue 18.17: plausible physical values; 18.12: bounded reads of the file -------------------
@pytest.mark.parametrize("key, value", [("g", 1e308), ("g", -1e4), ("a", 90.0), ("L", 330.0), ("L", 1e-6),
                                        ("m_platform", 1e6), ("m_links", (0.2, 0.2, 1e-9)),
                                        ("m_sliders", (1e5, 0.05, 0.05)), ("I_rotor", 1e6),
                                        ("I_links", (1e5, 0.0, 0.0))])
def test_implausible_physical_values_are_refused(key, value):
    """g = 1e308 gave forces near 1e307; a length typed in mm gave a mechanism 1000 times too large."""
    with pytest.raises(ParameterError, match="not plausible") as info:
        Parameters(**{key: value})
    assert info.value.key == key and repr(key) in str(info.value)


@pytest.mark.parametrize("key, value", [("g", 0.0), ("g", -9.81), ("g", 1000.0), ("a", 1e-4), ("L", 10.0),
                                        ("m_platform", 1e-6), ("m_links", (1e4, 1e4, 1e4)), ("I_rotor", 0.0)])
def test_plausible_edge_values_are_accepted(key, value):
    assert getattr(Parameters(**{key: value}), key) == value


def test_implausible_value_in_a_file_exits_2(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("g = 1e308\n")
    assert main(["params", "--params", str(f)]) == 2
    err = capsys.readouterr().err
    assert "'g'" in err and "not plausible" in err and len(err.strip().splitlines()) == 1


def _in_thread(seconds, fn, *args):
    import threading

    box: list = []
    th = threading.Thread(target=lambda: box.append(fn(*args)), daemon=True)
    th.start()
    th.join(seconds)
    assert box, f"{fn.__name__}{args} did not return within {seconds} s"
    return box[0]


def test_params_from_dev_zero_or_a_fifo_fail_at_once(tmp_path, capsys):
    """``params --params /dev/zero`` read forever, ``--params FIFO`` blocked."""
    import os

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    for path, kind in (("/dev/zero", "a device"), (str(fifo), "a FIFO")):
        if not os.path.exists(path):
            continue
        assert _in_thread(10, main, ["params", "--params", path]) == 2
        err = capsys.readouterr().err
        assert kind in err and "regular file" in err and len(err.strip().splitlines()) == 1


def test_parameter_file_size_cap_stdin_and_bom(tmp_path, capsys, monkeypatch):
    import io
    import sys

    from rpm_casadi.io import PARAMETER_FILE_LIMIT

    big = tmp_path / "big.toml"
    big.write_text("# padding\n" * (PARAMETER_FILE_LIMIT // 10 + 1) + "g = 9.81\n")
    with pytest.raises(ParameterError, match="larger than"):
        load_parameters(big)
    bom = tmp_path / "bom.toml"
    bom.write_bytes("\ufeffg = 3.71\n".encode())
    assert load_parameters(bom).g == 3.71
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"g = 1.62\nL = 0.3\n")))
    assert main(["params", "--params", "-"]) == 0
    out = capsys.readouterr().out
    assert "\ng = 1.62\n" in out and "\nL = 0.3\n" in out
    assert main(["params", "--params", ""]) == 2
    assert "empty" in capsys.readouterr().err


def test_unknown_mode_lists_only_the_operation_modes():
    """``rc.Mechanism(1)`` listed an undocumented 4DOF mode; it stays accepted, unlisted."""
    import rpm_casadi as rc
    from rpm_casadi.description.modes import get_mode

    for bad in (1, "3R", None):
        with pytest.raises(rc.InputError) as info:
            get_mode(bad)
        assert "1R2T" in str(info.value) and "2R1T" in str(info.value) and "4DOF" not in str(info.value)
    with pytest.raises(rc.InputError) as info:
        rc.Mechanism(1)
    assert "4DOF" not in str(info.value)
    assert get_mode("4dof").name == "4DOF"
