"""Identification of the masses and inertias from measured motions, and excitation trajectories.

- :mod:`.regressor`: ``tau = Y(q, qd, qdd) pi``, the dynamics linear in the 17 inertial parameters;
- :mod:`.base`: the identifiable (base) combinations, by QR with column pivoting;
- :mod:`.data`: measured motions from arrays or solve-format CSV files;
- :mod:`.fit`: weighted least squares with standard deviations, a physically consistent fit;
- :mod:`.excitation`: finite-Fourier-series motions that minimise the base regressor's condition number.

See docs/identification.md.
"""

from .base import BaseParameters, base_parameters
from .data import Measurement, measurement, read_measurement
from .excitation import Excitation, FourierMotion, excitation
from .fit import FRICTION_NAMES, Check, Identification, identify, noise_estimate
from .regressor import INERTIAL_NAMES, inertial_vector, regressor, regressor_function, with_inertial

__all__ = ["BaseParameters", "Check", "Excitation", "FRICTION_NAMES", "FourierMotion", "INERTIAL_NAMES",
           "Identification", "Measurement", "base_parameters", "excitation", "identify", "inertial_vector",
           "measurement", "noise_estimate", "read_measurement", "regressor", "regressor_function", "with_inertial"]
