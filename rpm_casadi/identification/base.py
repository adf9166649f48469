"""Identifiable (base) combinations of the inertial parameters, from the stacked regressor.

Some columns of the regressor vanish along every motion of a mode (the platform of 1R2T turns
about y only) or move together (a link's mass and its transverse inertia). QR with column pivoting
of the column-normalised stacked regressor ``A`` (m, 17) finds its rank ``nb``, a set of
independent columns (the *base* columns, ``pi_b``) and the dependent rest ``pi_d``:

    A pi = A_b beta,    beta = pi_b + K pi_d    (K shape (nb, 17 - nb))

``beta`` (nb,) are the base parameters: what the data determine. The directions ``pi`` can move
without changing any prediction (``A dpi = 0``), the unidentifiable combinations, are the
columns of ``[-K; I]`` (in the order of ``pi``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import InputError
from .regressor import INERTIAL_NAMES

__all__ = ["BaseParameters", "base_parameters", "RANK_TOLERANCE"]

#: A pivot of the column-normalised QR below this share of the largest counts as zero.
RANK_TOLERANCE = 1e-8


@dataclass(frozen=True, kw_only=True)
class BaseParameters:
    """The base parameters of a stacked regressor.

    Attributes
    ----------
    independent : tuple of int     indices in ``pi`` of the base columns (nb,)
    dependent : tuple of int       indices of the other columns (p - nb,)
    K : array, shape (nb, p - nb)  ``beta = pi[independent] + K @ pi[dependent]``
    labels : tuple of str          the name of each column (p,), default :data:`~.regressor.INERTIAL_NAMES`
    """

    independent: tuple[int, ...]
    dependent: tuple[int, ...]
    K: NDArray[np.float64]
    labels: tuple[str, ...] = INERTIAL_NAMES

    @property
    def count(self) -> int:
        """nb, the number of identifiable combinations."""
        return len(self.independent)

    @property
    def map(self) -> NDArray[np.float64]:
        """B, shape (nb, p): ``beta = B @ pi``."""
        B = np.zeros((self.count, len(self.labels)))
        B[:, list(self.independent)] = np.eye(self.count)
        if self.dependent:
            B[:, list(self.dependent)] = self.K
        return B

    @property
    def nullspace(self) -> NDArray[np.float64]:
        """N, shape (p, p - nb): the unidentifiable directions (``A @ N = 0``), one a column."""
        N = np.zeros((len(self.labels), len(self.dependent)))
        N[list(self.independent), :] = -self.K
        N[list(self.dependent), :] = np.eye(len(self.dependent))
        return N

    def beta(self, pi: NDArray[np.float64]) -> NDArray[np.float64]:
        """The base parameters of a full parameter vector ``pi`` (p,)."""
        return self.map @ np.asarray(pi, dtype=float)

    def names(self) -> list[str]:
        """Each base parameter written out, e.g. ``m_links[1] + 0.25*m_sliders[1]``."""
        return [_combination(row, self.labels) for row in self.map]

    def unidentifiable(self) -> list[str]:
        """Each unidentifiable direction written out (its entries scaled to a largest of 1)."""
        return [_combination(col / np.max(np.abs(col)), self.labels) for col in self.nullspace.T]


def _combination(coef: NDArray[np.float64], labels: tuple[str, ...]) -> str:
    parts: list[str] = []
    for c, name in zip(coef, labels, strict=True):
        if abs(c) < 1e-12:
            continue
        sign = "-" if c < 0 else "+"
        mag = "" if abs(abs(c) - 1) < 1e-12 else f"{abs(c):.6g}*"
        parts.append(f"{sign} {mag}{name}")
    text = " ".join(parts)
    return text[2:] if text.startswith("+ ") else text


def base_parameters(A: NDArray[np.float64], *, tol: float = RANK_TOLERANCE,
                    labels: tuple[str, ...] = INERTIAL_NAMES) -> BaseParameters:
    """The base parameters of the stacked regressor ``A``, shape (m, p) (rows: equations), p = len(labels).

    The columns are normalised to unit length first, so that the rank decision does not depend
    on the units (a mass column is larger than an inertia column by about 1/L^2).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[1] != len(labels):
        raise InputError(f"the stacked regressor must have shape (m, {len(labels)}), got {A.shape}")
    norms = np.linalg.norm(A, axis=0)
    if not np.any(norms > 0):
        raise InputError("the regressor is zero: the data excite no inertial parameter")
    scale = np.where(norms > 0, norms, 1.0)
    _, R, perm = scipy.linalg.qr(A / scale, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    nb = int(np.sum(diag > tol * diag[0]))
    ind, dep = perm[:nb], perm[nb:]
    # A_s[:, dep] = A_s[:, ind] @ Ks with Ks = R11^-1 R12 (scaled columns); back to SI columns.
    Ks = scipy.linalg.solve_triangular(R[:nb, :nb], R[:nb, nb:])
    K = Ks * scale[dep][None, :] / scale[ind][:, None]
    order = np.argsort(ind)  # base columns in the order of pi
    dep_order = np.argsort(dep)
    K = K[order][:, dep_order]
    return BaseParameters(independent=tuple(int(i) for i in np.sort(ind)),
                          dependent=tuple(int(i) for i in np.sort(dep)), K=K, labels=tuple(labels))
