"""Maps of the indices over a grid of poses at fixed z (the paper's Figs. 4 and 5).

1R2T: a grid over (theta, x); 2R1T: a grid over (theta, phi), with x = z tan(theta).
Unreachable cells (out of reach, or outside the mechanism's range limits of the parameters,
see :mod:`rpm_casadi.description.workspace`) and near-singular cells are masked (NaN) and
counted; a grid with no
valid cell at all is an error, not an empty map.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..description.parameters import Parameters
from ..distribution.closed_form import DEFAULT_COND_MAX
from ..errors import InputError, SingularityError, WorkspaceError
from ..logs import progress_iter
from ..mechanism.mechanism import Mechanism
from ..mechanism.resolve import MechanismLike, as_mechanism
from ..model.batch import FixedInputFunction
from .ellipsoids import RANK_RTOL
from .indices import DmeIndices, concat_indices, dme_indices

__all__ = ["CHUNK", "DEFAULT_GRID", "DEFAULT_RANGES", "DEFAULT_Z", "MAX_ANGLE", "MAX_GRID", "MAX_LENGTH", "DmeMap",
           "Grid", "GridLike", "MapGrid", "as_grid", "base_coordinates", "dme_map", "map_grid", "no_valid_cell_error",
           "second_coordinate"]

_DEG = math.pi / 180
#: Height of the paper's maps [m].
DEFAULT_Z = 0.230
#: Points per axis of the default grid.
DEFAULT_GRID = 101
#: Largest accepted number of points per axis.
MAX_GRID = 1001
#: Default ranges [rad or m] of the grid coordinates.
DEFAULT_RANGES = {"theta": (-15 * _DEG, 15 * _DEG), "x": (-0.050, 0.050), "phi": (-15 * _DEG, 15 * _DEG)}


def second_coordinate(mode: str | Mode) -> str:
    """The grid's second coordinate: ``"x"`` for 1R2T, ``"phi"`` for 2R1T."""
    m = get_mode(mode)
    if m.name not in OPERATION_MODES:
        raise InputError(f"maps are drawn for the operation modes {', '.join(OPERATION_MODES)}, not {m.name}")
    return "x" if m.name == "1R2T" else "phi"


@dataclass(frozen=True, kw_only=True)
class DmeMap:
    """The indices of one mode over a (theta, second) grid at height z.

    Attributes
    ----------
    mode : Mode
    z : float [m]
    theta : array, shape (n1,) [rad]                grid values of theta
    second : array, shape (n2,) [m or rad]          grid values of x (1R2T) or phi (2R1T)
    second_name : str                               ``"x"`` or ``"phi"``
    indices : DmeIndices                            at the n1*n2 poses, theta varying slowest
    params : Parameters

    2-D fields (n1, n2) come from :meth:`field`; the poses' base coordinates from :meth:`q4`.
    """

    mode: Mode
    z: float
    theta: np.ndarray
    second: np.ndarray
    second_name: str
    indices: DmeIndices
    params: Parameters

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.theta), len(self.second))

    def grid(self, flat: ArrayLike) -> np.ndarray:
        """Reshape a per-pose array (n1*n2, ...) to (n1, n2, ...)."""
        a = np.asarray(flat)
        return a.reshape(self.shape + a.shape[1:])

    def field(self, name: str) -> np.ndarray:
        """A 2-D field (n1, n2): ``omega_R``, ``omega_T``, ``rank_R``, ``rank_T``, ``reachable``,
        ``near_singular``, ``valid``, ``condition``, ``fwd_omega_R``, ``fwd_omega_T``,
        ``volume_R``, ``volume_T``."""
        ix = self.indices
        parts = {"R": ix.rotational, "T": ix.translational}
        if name in ("reachable", "near_singular", "valid", "condition"):
            return self.grid(getattr(ix, name))
        for prefix, attr in (("omega_", "omega"), ("rank_", "rank"), ("fwd_omega_", "fwd_omega"),
                             ("volume_", "volume")):
            if name.startswith(prefix) and name[len(prefix):] in parts:
                return self.grid(getattr(parts[name[len(prefix):]], attr))
        raise InputError(f"unknown field {name!r}")

    def q4(self) -> np.ndarray:
        """Base coordinates (theta, phi, x, z) of every pose, shape (n1*n2, 4) [rad, rad, m, m]."""
        return base_coordinates(self.second_name, self.indices.q)

    def counts(self) -> dict[str, int]:
        """Numbers of cells: ``total``, ``reachable``, ``unreachable``, ``near_singular``, ``valid``."""
        ix = self.indices
        return {"total": int(ix.q.shape[0]), "reachable": int(ix.reachable.sum()),
                "unreachable": int((~ix.reachable).sum()), "near_singular": int(ix.near_singular.sum()),
                "valid": int(ix.valid.sum())}


def base_coordinates(second_name: str, q: np.ndarray) -> np.ndarray:
    """Base coordinates (theta, phi, x, z), shape (N, 4), of map poses q (N, 3) [rad, m or rad, m].

    1R2T (``second_name == "x"``): phi = 0; 2R1T (``"phi"``): x = z tan(theta).
    """
    theta, z = q[:, 0], q[:, 2]
    if second_name == "x":
        return np.column_stack([theta, np.zeros_like(theta), q[:, 1], z])
    return np.column_stack([theta, q[:, 1], z * np.tan(theta), z])


@dataclass(frozen=True, kw_only=True)
class MapGrid:
    """The poses of a map: a (theta, second) grid of one mode at height z.

    Attributes
    ----------
    mode : Mode
    z : float [m]
    theta : array, shape (n1,) [rad]
    second : array, shape (n2,) [m or rad]    x (1R2T) or phi (2R1T)
    second_name : str                         ``"x"`` or ``"phi"``
    q : array, shape (n1*n2, 3)               the poses in the mode's coordinates, theta varying slowest
    """

    mode: Mode
    z: float
    theta: np.ndarray
    second: np.ndarray
    second_name: str
    q: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.theta), len(self.second))


#: Largest magnitude of a grid angle (theta, phi) [rad]: beyond 90 deg the platform is upside down
#: and x = z tan(theta) of the 2R1T map is undefined.
MAX_ANGLE = math.pi / 2
#: Largest magnitude of a grid length (x, z) [m]: far beyond the reach of any plausible build of
#: the mechanism (its links are about 0.1-0.3 m long).
MAX_LENGTH = 10.0


def _sizes(grid: Any) -> tuple[int, int]:
    sizes = (grid, grid) if np.ndim(grid) == 0 else tuple(grid)
    if len(sizes) != 2:
        raise InputError(f"grid size must be N or (N1, N2), got {grid!r}")
    out = []
    for s in sizes:
        try:
            whole = not isinstance(s, bool) and float(s).is_integer()
        except (TypeError, ValueError, OverflowError):
            whole = False
        if not whole or not (2 <= int(s) <= MAX_GRID):
            raise InputError(f"grid size must be a whole number from 2 to {MAX_GRID}, got {s!r}")
        out.append(int(s))
    return out[0], out[1]


def _range(values: tuple[float, float] | None, name: str, unit: str, bound: float) -> tuple[float, float] | None:
    """A checked range (lo, hi): two finite numbers, lo < hi, both within [-bound, bound] (open for angles)."""
    if values is None:
        return None
    try:
        lo, hi = (float(v) for v in values)
    except (TypeError, ValueError):
        raise InputError(f"{name} range must be two numbers A < B, got {values!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InputError(f"{name} range must be two finite numbers A < B, got ({lo}, {hi})")
    if unit == "rad":
        if not (-bound < lo and hi < bound):
            raise InputError(f"{name} range must lie within (-{math.degrees(bound):g}, {math.degrees(bound):g}) deg, "
                             f"got ({math.degrees(lo):g}, {math.degrees(hi):g}) deg")
    elif not (-bound <= lo and hi <= bound):
        raise InputError(f"{name} range must lie within [-{bound:g}, {bound:g}] m, got ({lo:g}, {hi:g}) m")
    return lo, hi


@dataclass(frozen=True, kw_only=True)
class Grid:
    """The grid of a map (shared by :func:`dme_map` and :func:`~rpm_casadi.force_capability.capability_map`).

    Parameters
    ----------
    z : float [m]
        Height of the platform origin; default 0.230 (the paper's maps). Finite, within
        ``[-MAX_LENGTH, MAX_LENGTH]``.
    size : int or (int, int)
        Points per axis (theta, second), each 2 to :data:`MAX_GRID`; default 101. Stored as a pair.
    theta_range : (float, float) [rad], optional
        Default (-15 deg, 15 deg); within (-90 deg, 90 deg).
    second_range : (float, float) [m for x (1R2T), rad for phi (2R1T)], optional
        Default x in (-0.050, 0.050) m, phi in (-15 deg, 15 deg); x within
        ``[-MAX_LENGTH, MAX_LENGTH]``, phi within (-90 deg, 90 deg) (checked by :func:`map_grid`,
        which knows the mode).

    Bad values are an :class:`InputError` at construction. ``Grid(size=21)`` and the shorthand
    ``grid=21`` of the map functions are the same.
    """

    z: float = DEFAULT_Z
    size: int | tuple[int, int] = DEFAULT_GRID
    theta_range: tuple[float, float] | None = None
    second_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        try:
            z = float(self.z)
        except (TypeError, ValueError):
            raise InputError(f"z must be a finite height in metres, got {self.z!r}") from None
        if isinstance(self.z, bool) or not math.isfinite(z):
            raise InputError(f"z must be a finite height in metres, got {self.z!r}")
        if abs(z) > MAX_LENGTH:
            raise InputError(f"z must be within [-{MAX_LENGTH:g}, {MAX_LENGTH:g}] m, got {z:g} m")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "size", _sizes(self.size))
        object.__setattr__(self, "theta_range", _range(self.theta_range, "theta", "rad", MAX_ANGLE))
        if self.second_range is not None:
            try:
                pair = tuple(float(v) for v in self.second_range)
            except (TypeError, ValueError):
                raise InputError(f"second range must be two numbers A < B, got {self.second_range!r}") from None
            object.__setattr__(self, "second_range", pair)

    @property
    def shape(self) -> tuple[int, int]:
        """(n1, n2): points along theta and along the second coordinate."""
        return self.size  # type: ignore[return-value]

    def replace(self, **changes: Any) -> Grid:
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)


#: What the ``grid=`` of the map functions takes: a Grid, or its size (N or (N1, N2)) for short.
GridLike = Grid | int | tuple[int, int]


def as_grid(grid: GridLike | None) -> Grid:
    """``grid=`` as a :class:`Grid` (None: the default grid; a number or pair: that size)."""
    if grid is None:
        return Grid()
    if isinstance(grid, Grid):
        return grid
    return Grid(size=grid)


def dme_map(mech: MechanismLike, *, grid: GridLike = DEFAULT_GRID, params: Parameters | None = None,
            platform: bool = False, rtol: float = RANK_RTOL, cond_max: float = DEFAULT_COND_MAX,
            function: ca.Function | FixedInputFunction | None = None, progress: bool = False) -> DmeMap:
    """The indices of a mode over a grid at height ``grid.z``.

    Parameters
    ----------
    mech : Mechanism, str or Mode
        ``"1R2T"`` (grid over theta and x) or ``"2R1T"`` (grid over theta and phi), or a
        Mechanism of one of them (its parameters).
    grid : Grid, int or (int, int)
        The poses (see :class:`Grid`); a number is the points per axis of the default grid.
    params : Parameters, optional
        With a mode name; default the paper's.
    platform, rtol, cond_max, function
        As :func:`~rpm_casadi.analysis.indices.dme_indices`.
    progress : bool
        Draw a progress bar over the chunks of poses (on a terminal only).

    Raises
    ------
    InputError
        Bad ranges, grid size or z.
    WorkspaceError, SingularityError
        No cell of the grid is both within reach and regular.

    Examples
    --------
    >>> m = dme_map("1R2T", grid=5)
    >>> m.field("omega_T").shape, m.counts()["valid"]
    ((5, 5), 25)
    """
    m = as_mechanism(mech, params=params)
    g = map_grid(m.mode, as_grid(grid))
    parts = [dme_indices(m, g.q[k:k + CHUNK], platform=platform, rtol=rtol, cond_max=cond_max, function=function)
             for k in progress_iter(range(0, len(g.q), CHUNK), desc=f"dme {m.mode.name}", progress=progress,
                                    unit="chunk")]
    ix = parts[0] if len(parts) == 1 else concat_indices(parts)
    if not ix.valid.any():
        raise no_valid_cell_error(g, m.params, ix.reachable, ix.condition)
    return DmeMap(mode=g.mode, z=g.z, theta=g.theta, second=g.second, second_name=g.second_name, indices=ix,
                  params=m.params)


#: Poses per evaluation of a map (the step of its progress bar).
CHUNK = 4096


def map_grid(mode: str | Mode, grid: GridLike = DEFAULT_GRID) -> MapGrid:
    """The poses of a map of ``mode`` on ``grid`` (see :class:`Grid`).

    Raises
    ------
    InputError
        Bad mode, ranges, grid size or z.
    """
    m = get_mode(mode)
    name = second_coordinate(m)
    spec = as_grid(grid)
    n1, n2 = spec.shape
    unit, bound = ("rad", MAX_ANGLE) if name == "phi" else ("m", MAX_LENGTH)
    second_range = _range(spec.second_range, name, unit, bound)
    theta = np.linspace(*(DEFAULT_RANGES["theta"] if spec.theta_range is None else spec.theta_range), n1)
    second = np.linspace(*(DEFAULT_RANGES[name] if second_range is None else second_range), n2)
    T, S = np.meshgrid(theta, second, indexing="ij")
    q = np.column_stack([T.ravel(), S.ravel(), np.full(T.size, spec.z)])
    return MapGrid(mode=m, z=spec.z, theta=theta, second=second, second_name=name, q=q)


def no_valid_cell_error(g: MapGrid, params: Parameters, reachable: np.ndarray,
                        condition: np.ndarray | None = None) -> WorkspaceError | SingularityError:
    """The error for a map with no valid cell: nothing within reach (naming the limb at the grid centre),
    or every reachable cell near-singular (with the best condition number of ``J^T J``)."""
    m, z = g.mode, g.z
    if not np.any(reachable) or condition is None:
        what = f"no pose of the {m.name} grid at z = {z:g} m is within reach and the mechanism's limits"
        try:
            Mechanism(m, params).check_reach(g.q[len(g.q) // 2])
        except WorkspaceError as exc:  # names the limb (or the limit) and the shortfall at the grid centre
            return exc.reworded(f"{what}; at the grid centre: {exc}")
        return WorkspaceError(what, limb=None, shortfall=float("nan"))
    worst = float(np.nanmin(condition))
    return SingularityError(f"every reachable pose of the {m.name} grid at z = {z:g} m is near-singular "
                            f"(best condition number of J^T J {worst:.3g})", condition_number=worst)
