"""The unit-aware parsing at the command-line edge (rpm_casadi.cli.units): SI inside, mm and deg written out."""

import math

import pytest

from rpm_casadi.cli.units import parse_pose, parse_quantity
from rpm_casadi.description.modes import get_mode
from rpm_casadi.errors import InputError


def test_quantities_and_their_kinds():
    assert parse_quantity("250mm", "m") == pytest.approx(0.25)
    assert parse_quantity("10deg", "rad") == pytest.approx(math.radians(10))
    assert parse_quantity("127g", "kg") == pytest.approx(0.127)
    assert parse_quantity("0.3", "m") == 0.3
    with pytest.raises(InputError, match="not a unit of mass"):
        parse_quantity("3m", "kg", "--payload")


def test_rates_take_their_per_second_suffix():
    mode = get_mode("1R2T")
    qd = parse_pose("theta=10deg/s,x=5mm/s,z=0", mode, per="/s")
    assert qd == pytest.approx((math.radians(10), 0.005, 0.0))
    assert parse_pose("theta=10deg,x=5mm,z=0", mode, per="/s") == qd  # the suffix may be left out
    qdd = parse_pose("theta=50deg/s^2,x=1m/s^2,z=-2", mode, per="/s^2")
    assert qdd == pytest.approx((math.radians(50), 1.0, -2.0))
    with pytest.raises(InputError, match="cannot read"):
        parse_pose("theta=10deg/s,x=0,z=0", mode)  # a pose is not a rate
