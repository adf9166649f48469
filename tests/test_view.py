"""Pictures of a pose: the drawn points are the model's kinematics; the figure and the ``view`` command."""

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import rpm_casadi as rc  # noqa: E402
from reference import bodies, q4_of, rotation  # noqa: E402
from rpm_casadi.cli.main import main  # noqa: E402
from rpm_casadi.visualization import POINT_NAMES, ForceScale, MechanismDrawing, plot_pose, pose_points  # noqa: E402

DEG = np.pi / 180


def random_poses(mode, rng, n=12):
    """Seeded poses inside the paper's workspace (theta, phi within 15 deg, |x| within 40 mm, z 210-260 mm)."""
    ang = rng.uniform(-15 * DEG, 15 * DEG, size=(n, 2))
    z = rng.uniform(0.21, 0.26, size=n)
    if mode == "1R2T":
        return np.column_stack([ang[:, 0], rng.uniform(-0.04, 0.04, size=n), z])
    return np.column_stack([ang, z])


@pytest.mark.parametrize("mode", ["1R2T", "2R1T"])
def test_drawn_points_are_the_models_kinematics(mode, rng, params):
    mech = rc.Mechanism(mode)
    a, L = params.a, params.L
    attach = np.array([[-a, 0, 0], [a, 0, 0], [0, a, 0]])
    for q in random_poses(mode, rng):
        pts = pose_points(mech, q)
        assert set(pts) == set(POINT_NAMES)
        q4 = q4_of(mode, q)
        R = rotation(q4[0], q4[1])
        ref = bodies(q4, a, L)
        assert np.allclose(pts["o'"], [q4[2], 0.0, q4[3]], atol=1e-14)
        for i in range(3):
            B, P, C = pts[f"B{i + 1}"], pts[f"P{i + 1}"], pts[f"C{i + 1}"]
            assert np.linalg.norm(B - P) == pytest.approx(L, abs=1e-12)          # link length
            assert np.linalg.norm(B - pts["o'"]) == pytest.approx(a, abs=1e-12)  # on the platform's rim
            assert np.allclose(B, pts["o'"] + R @ attach[i], atol=1e-12)         # attachment point B_i = R B_i' + o'
            assert np.allclose(B, ref["B"][i], atol=1e-12) and np.allclose(P, ref["P"][i], atol=1e-12)
            assert np.allclose(C, 0.5 * (B + P), atol=1e-14)
        # Platform size: the attachment triangle of sides 2a, sqrt(2) a, sqrt(2) a.
        assert np.linalg.norm(pts["B1"] - pts["B2"]) == pytest.approx(2 * a, abs=1e-12)
        assert np.linalg.norm(pts["B3"] - pts["B1"]) == pytest.approx(np.sqrt(2) * a, abs=1e-12)
        # The platform frame's axes are R's columns.
        axes = np.column_stack([(pts[k] - pts["o'"]) / a for k in "uvw"])
        assert np.allclose(axes, R, atol=1e-12)
        # The sliders sit on their axes, and ik's d is recovered from the points.
        P1, P2, P3, B3 = pts["P1"], pts["P2"], pts["P3"], pts["B3"]
        assert np.allclose([P1[1], P1[2], P2[1], P2[2], P3[0], P3[2]], 0.0, atol=1e-15)
        d = [-P1[0], P2[0], P3[1], np.arctan2(B3[0] - P3[0], B3[2] - P3[2])]
        assert np.allclose(d, mech.ik(q), atol=1e-12)
        # Each slider is within its rail, which spans the stroke.
        for i, rng_i in enumerate((params.d1_range, params.d2_range, params.d3_range)):
            start, end = pts[f"rail{i + 1}_start"], pts[f"rail{i + 1}_end"]
            assert np.isclose(np.abs(start).sum(), rng_i[0]) and np.isclose(np.abs(end).sum(), rng_i[1])
            s = np.dot(pts[f"P{i + 1}"] - start, end - start) / np.dot(end - start, end - start)
            assert 0.0 <= s <= 1.0


def test_points_follow_the_parameters(rng):
    p = rc.DEFAULT_PARAMETERS.replace(a=0.07, L=0.36)
    q = random_poses("2R1T", rng, 1)[0]
    pts = pose_points("2R1T", q, params=p)
    for i in range(3):
        assert np.linalg.norm(pts[f"B{i + 1}"] - pts[f"P{i + 1}"]) == pytest.approx(0.36, abs=1e-12)
        assert np.linalg.norm(pts[f"B{i + 1}"] - pts["o'"]) == pytest.approx(0.07, abs=1e-12)


def test_a_pose_out_of_reach_names_the_limb():
    with pytest.raises(rc.WorkspaceError) as err:
        pose_points("1R2T", [0.0, 0.0, 0.40])
    assert err.value.limb == 1 and "limb 1" in str(err.value)


def render(fig) -> np.ndarray:
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba()).copy()
    plt.close(fig)
    return img


def test_the_picture_changes_with_the_pose():
    a = render(plot_pose("1R2T", [10 * DEG, -0.03, 0.25], views=1))
    b = render(plot_pose("1R2T", [-5 * DEG, 0.02, 0.23], views=1))
    again = render(plot_pose("1R2T", [10 * DEG, -0.03, 0.25], views=1))
    assert a.shape == b.shape
    assert np.array_equal(a, again)                       # deterministic
    assert np.mean(np.any(a != b, axis=2)) > 0.002        # the mechanism moved


@pytest.mark.parametrize("views, n", [(1, 1), (2, 2), (4, 4), (("top", "side"), 2), ("front", 1)])
def test_views(views, n):
    fig = plot_pose("2R1T", [5 * DEG, 5 * DEG, 0.24], views=views)
    assert sum(ax.name == "3d" for ax in fig.axes) == n
    assert "2R1T" in fig.get_suptitle() and "φ = 5°" in fig.get_suptitle()
    plt.close(fig)


def test_bad_options():
    with pytest.raises(rc.InputError, match="unknown view"):
        plot_pose("1R2T", [0.0, 0.0, 0.24], views="back")
    with pytest.raises(rc.InputError, match="views must be"):
        plot_pose("1R2T", [0.0, 0.0, 0.24], views=3)
    with pytest.raises(rc.InputError, match="forces must be"):
        plot_pose("1R2T", [0.0, 0.0, 0.24], forces=[1.0, 2.0])
    with pytest.raises(rc.InputError, match="qd and qdd go with forces=True"):
        plot_pose("1R2T", [0.0, 0.0, 0.24], qd=[0.1, 0, 0])


def test_into_a_given_axes():
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    assert plot_pose("1R2T", [0.0, 0.0, 0.24], ax=ax, views="top") is fig
    with pytest.raises(rc.InputError, match="one view"):
        plot_pose("1R2T", [0.0, 0.0, 0.24], ax=ax, views=2)
    plt.close(fig)


def test_force_arrows_point_along_increasing_d(params):
    """f_i > 0 pushes slider 1 towards -x, slider 2 towards +x, slider 3 towards +y (docs/model.md)."""
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    q = [0.05, 0.01, 0.24]
    pts = pose_points("1R2T", q)
    F = np.array([1.5, -2.0, 0.5, 0.1])
    scale = ForceScale.of(F, params)
    drawing = MechanismDrawing(ax, params, np.array([[-0.6, -0.1, -0.1], [0.6, 0.6, 0.4]]), forces=True)
    drawing.update(pts, F, scale)
    expect = [np.array([-1.0, 0, 0]) * F[0], np.array([1.0, 0, 0]) * F[1], np.array([0, 1.0, 0]) * F[2]]
    for i in range(3):
        x, y, z = drawing._force_lines[i].get_data_3d()
        shaft = np.array([x[1] - x[0], y[1] - y[0], z[1] - z[0]])
        assert np.allclose(shaft, expect[i] / scale.per_newton)
        assert np.allclose([x[0], y[0]], pts[f"P{i + 1}"][:2])          # drawn at the slider
    # The largest slider force is drawn as 0.45 L.
    assert np.linalg.norm(expect[1] / scale.per_newton) == pytest.approx(0.45 * params.L)
    assert [t.get_text() for t in drawing._force_text] == ["f1 = 1.5 N", "f2 = -2 N", "f3 = 0.5 N", "f4 = 0.1 N m"]
    plt.close(fig)


def test_forces_at_rest_are_the_mechanisms():
    q = [5 * DEG, -0.01, 0.24]
    F = rc.Mechanism("1R2T").forces(np.array(q), np.zeros(3), np.zeros(3))
    fig = plot_pose("1R2T", q, forces=True, views=1)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert f"f1 = {F[0]:.3g} N" in texts and f"f4 = {F[3]:.3g} N m" in texts
    assert "forces at rest" in fig.get_suptitle()
    plt.close(fig)


# -- the command -----------------------------------------------------------------------------------


def test_view_command_writes_the_picture(tmp_path, capsys):
    out = tmp_path / "pose.png"
    code = main(["view", "--mode", "1r2t", "--pose", "theta=10deg,x=-30mm,z=250mm", "--forces", "--views", "2",
                 "--dpi", "40", "--out", str(out)])
    assert code == 0
    with Image.open(out) as img:
        assert img.format == "PNG" and img.size == (12 * 40, 6 * 40)
    assert "wrote" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary file left


def test_view_command_default_pose_and_svg(tmp_path):
    out = tmp_path / "pose.svg"
    assert main(["view", "--mode", "2R1T", "--views", "top", "--out", str(out)]) == 0
    assert out.read_text().lstrip().startswith("<?xml")


def test_view_command_with_rates(tmp_path):
    out = tmp_path / "pose.png"
    assert main(["view", "--mode", "2R1T", "--pose", "theta=5deg,phi=5deg,z=240mm", "--forces",
                 "--qd", "theta=10deg,phi=0,z=0", "--qdd", "theta=0,phi=0,z=-0.5", "--views", "1", "--dpi", "30",
                 "--out", str(out)]) == 0


@pytest.mark.parametrize("argv, status, words", [
    (["--mode", "1R2T", "--pose", "theta=0,x=0,z=400mm"], 1, "limb 1"),
    (["--mode", "1R2T", "--pose", "theta=0,x=0,z=400"], 1, "did you mean 400mm"),
    (["--mode", "3R", "--pose", "theta=0,x=0,z=0.24"], 2, "--mode"),
    (["--mode", "1R2T", "--pose", "theta=0,phi=0,z=0.24"], 2, "not a 1R2T coordinate"),
    (["--mode", "1R2T", "--qd", "theta=0,x=0,z=0"], 2, "--qd and --qdd go with --forces"),
    (["--mode", "1R2T", "--views", "back"], 2, "unknown view"),
    (["--mode", "1R2T", "--out", "pose.xyz"], 2, "format"),
    (["--mode", "1R2T", "--dpi", "5"], 2, "--dpi"),
])
def test_view_command_errors(tmp_path, capsys, argv, status, words):
    argv = [a if a != "pose.xyz" else str(tmp_path / a) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "p.png")]
    assert main(["view", *argv]) == status
    err = capsys.readouterr().err
    assert words in err and "rpm-casadi view: error" in err
    assert not (tmp_path / "p.png").exists()


def test_view_to_standard_output(capfdbinary):
    assert main(["view", "--mode", "1R2T", "--views", "1", "--dpi", "20", "--out", "-"]) == 0
    data = capfdbinary.readouterr().out
    assert Image.open(io.BytesIO(data)).format == "PNG"
