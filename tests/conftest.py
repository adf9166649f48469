import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

from rpm_casadi.model import DEFAULT_PARAMETERS  # noqa: E402


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture
def params():
    return DEFAULT_PARAMETERS
