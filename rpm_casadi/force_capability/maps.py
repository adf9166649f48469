"""Maps of the force capability over the grids of the dynamic manipulability maps.

The grid, its ranges and defaults, and the reach mask are those of
:func:`rpm_casadi.analysis.dme_map` (:func:`rpm_casadi.analysis.map_grid`): 1R2T over
(theta, x), 2R1T over (theta, phi) with x = z tan(theta), at fixed z. Cells out of
reach are masked (NaN, ``reachable`` False); a grid with no cell within reach is an
error. The model terms come from one batched CasADi call, the capability from numpy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..analysis.maps import (
    CHUNK,
    DEFAULT_GRID,
    GridLike,
    MapGrid,
    as_grid,
    base_coordinates,
    map_grid,
    no_valid_cell_error,
)
from ..description.modes import Mode
from ..description.parameters import Parameters
from ..distribution.force_split import SplitLike
from ..errors import InputError
from ..logs import progress_iter
from ..mechanism.resolve import MechanismLike, as_mechanism
from .pose import Capability, capability_from_terms, check_length, split_bounds
from .terms import RestTerms, check_payload, rest_terms

__all__ = ["CapabilityMap", "MAP_FIELDS", "capability_map"]

#: The 2-D fields of a map: name -> (label, unit of the default norm).
MAP_FIELDS = {"margin": ("static capacity margin", "N, N m"), "accel_iso": ("isotropic acceleration", "m/s², rad/s²")}


@dataclass(frozen=True, kw_only=True)
class CapabilityMap:
    """The capability of one mode over a (theta, second) grid at height z.

    Attributes
    ----------
    grid : MapGrid                      the poses (theta varying slowest)
    reachable : array, shape (N,) bool
    capability : Capability             at the reachable cells only (``capability.q`` is those poses)
    params : Parameters

    Per-cell arrays over the whole grid, NaN where unreachable, come from :meth:`values`;
    2-D fields (n1, n2) from :meth:`field`.
    """

    grid: MapGrid
    reachable: NDArray
    capability: Capability
    params: Parameters

    @property
    def mode(self) -> Mode:
        return self.grid.mode

    @property
    def z(self) -> float:
        return self.grid.z

    @property
    def theta(self) -> NDArray:
        return self.grid.theta

    @property
    def second(self) -> NDArray:
        return self.grid.second

    @property
    def second_name(self) -> str:
        return self.grid.second_name

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    def values(self, name: str) -> NDArray:
        """A per-cell array over the whole grid (N,) or (N, n): ``feasible`` (float 0/1), ``margin``,
        ``accel_iso``, ``accel_pos``, ``accel_neg``; NaN where the cell is out of reach."""
        if name not in ("feasible", "margin", "accel_iso", "accel_pos", "accel_neg"):
            raise InputError(f"unknown field {name!r}")
        v = np.asarray(getattr(self.capability, name), dtype=float)
        out = np.full((len(self.reachable),) + v.shape[1:], np.nan)
        out[self.reachable] = v
        return out

    def field(self, name: str) -> NDArray:
        """A 2-D field (n1, n2): ``reachable``, ``feasible``, ``margin``, ``accel_iso``, or
        ``accel_<coordinate>_pos`` / ``_neg`` (e.g. ``accel_x_pos``)."""
        if name == "reachable":
            return self.reachable.reshape(self.shape)
        if name.startswith("accel_") and name.endswith(("_pos", "_neg")) and name != "accel_iso":
            coord, sign = name[6:-4], name[-3:]
            if coord not in self.mode.coordinates:
                raise InputError(f"{self.mode.name} has no coordinate {coord!r} (it has "
                                 f"{', '.join(self.mode.coordinates)})")
            return self.values(f"accel_{sign}")[:, self.mode.coordinates.index(coord)].reshape(self.shape)
        return self.values(name).reshape(self.shape)

    def q4(self) -> NDArray:
        """Base coordinates (theta, phi, x, z) of every cell, shape (N, 4) [rad, rad, m, m]."""
        return base_coordinates(self.second_name, self.grid.q)

    def counts(self) -> dict[str, int]:
        """Numbers of cells: ``total``, ``reachable``, ``unreachable``, ``feasible``, ``infeasible`` (reachable)."""
        f = int(np.sum(self.capability.feasible))
        r = int(self.reachable.sum())
        return {"total": len(self.reachable), "reachable": r, "unreachable": len(self.reachable) - r,
                "feasible": f, "infeasible": r - f}


def capability_map(mech: MechanismLike, *, split: SplitLike, grid: GridLike = DEFAULT_GRID, payload: float = 0.0,
                   length: float = 1.0, params: Parameters | None = None, progress: bool = False) -> CapabilityMap:
    """The force capability of a mode over a grid at height ``grid.z``.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        ``"1R2T"`` (grid over theta and x) or ``"2R1T"`` (grid over theta and phi), or a
        Mechanism of one of them.
    split : ForceSplit
        Its finite bounds ``fmin``, ``fmax`` [N, N, N, N m] (see :func:`~.pose.capability`).
    grid : Grid, int or (int, int)
        The poses, as :func:`~rpm_casadi.analysis.dme_map` (a number: points per axis of the
        default ranges); default 101 x 101 at z = 0.230 m.
    payload : float [kg]
        Point mass at the platform centre.
    length : float [m]
        Characteristic length of the norm (see :mod:`rpm_casadi.force_capability.pose`).
    params : Parameters, optional
        With a mode name; default the paper's.
    progress : bool
        Draw a progress bar over the chunks of poses (on a terminal only).

    Raises
    ------
    InputError
        Infinite bounds, bad payload, length, ranges, grid size or z.
    WorkspaceError
        No cell of the grid is within reach.

    Examples
    --------
    >>> m = capability_map("1R2T", split=ForceSplit(fmin=-3.0, fmax=3.0), grid=5)
    >>> m.field("margin").shape, m.counts()["reachable"]
    ((5, 5), 25)
    """
    lo, hi = split_bounds(split)
    payload = check_payload(payload)
    length = check_length(length)
    m = as_mechanism(mech, params=params)
    g = map_grid(m.mode, as_grid(grid))
    chunks = [rest_terms(m.params, g.mode.name, g.q[k:k + CHUNK], payload)
              for k in progress_iter(range(0, len(g.q), CHUNK), desc=f"capability {m.mode.name}",
                                     progress=progress, unit="chunk")]
    t = chunks[0] if len(chunks) == 1 else RestTerms(**{f.name: np.concatenate([getattr(c, f.name) for c in chunks])
                                                        for f in dataclasses.fields(RestTerms)})
    if not t.reachable.any():
        raise no_valid_cell_error(g, m.params, t.reachable)
    r = t.reachable
    cap = capability_from_terms(g.mode, g.q[r], t.J[r], t.M[r], t.G[r], lo, hi, payload=payload, length=length)
    return CapabilityMap(grid=g, reachable=r, capability=cap, params=m.params)
