"""``excitation``'s option checks: ``limit_reserve`` is a fraction of each range limit's span (issue 19's review:
the keyword was ``margin``, which elsewhere means a distance in metres)."""

from __future__ import annotations

import inspect

import pytest

import rpm_casadi as rc
from rpm_casadi.errors import InputError


@pytest.mark.parametrize("bad", [-0.01, 0.5, 1.0, float("nan"), float("inf"), True, "0.1"])
def test_limit_reserve_outside_its_range_is_refused_before_any_work(bad):
    with pytest.raises(InputError, match="limit_reserve must be a fraction"):
        rc.excitation("1R2T", duration=2.0, limit_reserve=bad)


def test_margin_is_not_a_keyword_of_excitation():
    """``margin`` is the workspace distance [m] of ``optimize``; excitation's fraction has its own name."""
    params = inspect.signature(rc.excitation).parameters
    assert "margin" not in params and params["limit_reserve"].kind is inspect.Parameter.KEYWORD_ONLY
    with pytest.raises(TypeError):
        rc.excitation("1R2T", duration=2.0, margin=0.02)  # type: ignore[call-arg]
