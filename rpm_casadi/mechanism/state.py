"""The kinematic state of a batch: what the force distribution needs from the model."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["KinematicState"]


@dataclass(frozen=True, kw_only=True)
class KinematicState:
    """Everything the force solve needs at N samples (see :meth:`Mechanism.state`).

    For one sample (q of shape (n,)) the leading N is dropped from every field, as everywhere
    in the package.

    Attributes
    ----------
    q4 : array, shape (N, 4) [rad, rad, m, m]   base coordinates (theta, phi, x, z)
    d : array, shape (N, 4) [m, m, m, rad]      actuator values
    J : array, shape (N, 4, n)                  actuator Jacobian dd/dq
    tau : array, shape (N, n)                   generalised forces M qdd + C qd + G
    J4 : array, shape (N, 4, 4) or None         dd/dq4 in the base coordinates
    tau4 : array, shape (N, 4) or None          generalised forces of the same motion in q4
    grad_g : array, shape (N, 4) or None        gradient of the reconfigurable joint's
                                                constraint sin(phi) sin(theta - d4) in q4
    The last three are None when the state was computed with ``base=False``.
    """

    q4: np.ndarray
    d: np.ndarray
    J: np.ndarray
    tau: np.ndarray
    J4: np.ndarray | None = None
    tau4: np.ndarray | None = None
    grad_g: np.ndarray | None = None

    @property
    def single(self) -> bool:
        """Whether this is the state of one sample (no leading N)."""
        return np.ndim(self.J) == 2

    def __len__(self) -> int:
        """N (1 for one sample)."""
        return 1 if self.single else len(self.tau)

    def batched(self) -> KinematicState:
        """The same state with a leading N (N = 1 for one sample; a batch is returned as it is)."""
        if not self.single:
            return self
        return dataclasses.replace(self, **{f.name: np.asarray(v)[None] for f in dataclasses.fields(self)
                                            if (v := getattr(self, f.name)) is not None})

    def sample(self, k: int) -> KinematicState:
        """The one-sample state of sample k (fields without the leading N)."""
        b = self.batched()
        return dataclasses.replace(b, **{f.name: np.asarray(v)[k] for f in dataclasses.fields(b)
                                         if (v := getattr(b, f.name)) is not None})
