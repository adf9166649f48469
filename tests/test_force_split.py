"""ForceSplit: the one force-split specification, validated at construction."""

import math

import numpy as np
import pytest

import rpm_casadi as rc
from rpm_casadi.distribution import as_split


def test_defaults_are_unbounded_pinv():
    s = rc.ForceSplit()
    assert s.method == "pinv" and s.weights is None and not s.bounded
    assert s.fmin == (-math.inf,) * 4 and s.fmax == (math.inf,) * 4
    np.testing.assert_array_equal(s.w, np.ones(4))


def test_frozen_and_hashable():
    s = rc.ForceSplit("exact", fmin=-40, fmax=40)
    with pytest.raises(AttributeError):
        s.method = "pinv"  # type: ignore[misc]
    assert hash(s) == hash(rc.ForceSplit("exact", fmin=[-40] * 4, fmax=(40, 40, 40, 40)))


def test_options_are_keyword_only():
    with pytest.raises(TypeError):
        rc.ForceSplit("pinv", [1, 1, 1, 1])  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, words", [
    (dict(method="nope"), "unknown method"),
    (dict(method="qp:nosuchsolver"), "not available"),
    (dict(weights=[1, 1, 1]), "4 numbers"),
    (dict(weights=[1, 1, 0, 1]), "positive"),
    (dict(weights=[1, 1, math.nan, 1]), "positive"),
    (dict(fmin=5, fmax=-5), "greater than"),
    (dict(fmin=[math.nan] * 4), "NaN"),
    (dict(method="max-margin", fmin=-5), "finite"),
    (dict(method="zero-reaction", weights=[1, 2, 3, 4]), "does not use weights"),
    (dict(cond_max=math.nan), "cond_max"),
    (dict(cond_max=-1.0), "cond_max"),
    (dict(cond_max=0.5), "cond_max"),
    (dict(cond_max=math.inf), "cond_max"),
])
def test_bad_input_is_an_input_error(kwargs, words):
    method = kwargs.pop("method", "pinv")
    with pytest.raises(rc.InputError, match=words):
        rc.ForceSplit(method, **kwargs)


def test_weights_are_used_normalised():
    s = rc.ForceSplit(weights=[1e200, 2e200, 1e200, 4e200])
    np.testing.assert_allclose(s.w, [0.25, 0.5, 0.25, 1.0])
    assert np.all(np.isfinite(s.w))


def test_numerically_infinite_bounds_are_infinite():
    s = rc.ForceSplit("exact", fmin=-1e300, fmax=[1e300, 5, 1e300, 5])
    assert s.fmin == (-math.inf,) * 4
    assert s.fmax == (math.inf, 5.0, math.inf, 5.0)


def test_as_split():
    assert as_split(None) == rc.ForceSplit()
    assert as_split("exact") == rc.ForceSplit("exact")
    s = rc.ForceSplit("min-max", fmin=-3, fmax=3)
    assert as_split(s) is s
    assert as_split("exact", fmin=-3, fmax=3) == rc.ForceSplit("exact", fmin=-3, fmax=3)
    with pytest.raises(rc.InputError, match="once"):
        as_split(s, fmin=-1)
    with pytest.raises(rc.InputError, match="ForceSplit or a method name"):
        as_split(3)  # type: ignore[arg-type]


def test_replace_validates_again():
    s = rc.ForceSplit("exact", fmin=-3, fmax=3)
    assert s.replace(method="min-max").method == "min-max"
    with pytest.raises(rc.InputError):
        s.replace(cond_max=0.0)


def test_reserved_shrinks_each_box_about_its_centre_and_derates_the_drives():
    from rpm_casadi import ForceSplit
    from rpm_casadi.drives import example_drives
    from rpm_casadi.errors import InputError

    split = ForceSplit("exact", fmin=[-40, -20, 0, -np.inf], fmax=[40, 60, np.inf, 10])
    r = split.reserved(0.25)
    # Hand computation: centre +- 0.75 half-width; a one-sided bound moves in by 0.25 |bound|.
    np.testing.assert_allclose(r.lower[:3], [-30, -10, 0])
    np.testing.assert_allclose(r.upper[:2], [30, 50])
    assert r.upper[2] == np.inf and r.lower[3] == -np.inf and r.upper[3] == 7.5
    assert split.reserved(0) is split
    d = ForceSplit("exact", drives=example_drives()).reserved(0.5)
    np.testing.assert_allclose(d.drives.peak, 0.5 * example_drives().peak)
    assert np.all(d.drives.rated <= d.drives.peak)
    for bad in (-0.1, 1.0, "0.1", True, float("nan")):
        with pytest.raises(InputError, match="reserve"):
            split.reserved(bad)
