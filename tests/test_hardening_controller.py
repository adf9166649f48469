"""ForceController: a wrong input shape is an InputError naming the argument and the shape."""

import numpy as np
import pytest

from rpm_casadi import ForceController, Mechanism
from rpm_casadi.errors import InputError


@pytest.fixture(scope="module")
def ctrl():
    return ForceController(Mechanism("1R2T", compiled=False), "pinv")


@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("bad, shape", [([0.1, 0.2], "(2,)"), (np.zeros((1, 3)), "(1, 3)"), (0.1, "()"),
                                        (np.zeros((3, 1)), "(3, 1)"), ([0, 0, 0, 0], "(4,)")])
def test_wrong_shape(ctrl, which, bad, shape):
    args = [[0.1, 0.0, 0.25], [0, 0, 0], [0, 0, 0]]
    args[which] = bad
    name = ("q", "qd", "qdd")[which]
    pattern = rf"{name} must have shape \(3,\).*got shape " + shape.replace("(", "[(]").replace(")", "[)]")
    with pytest.raises(InputError, match=pattern):
        ctrl(*args)


def test_strings_refused(ctrl):
    with pytest.raises(InputError, match="qd"):
        ctrl([0.1, 0.0, 0.25], "abc", [0, 0, 0])


def test_right_shape_still_works(ctrl):
    F = ctrl(np.array([0.1, 0.0, 0.25]), (0, 0, 0), [0.0, 0.0, 0.0])
    assert F.shape == (4,) and np.all(np.isfinite(F))
