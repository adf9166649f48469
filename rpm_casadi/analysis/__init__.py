"""Dynamic performance analysis (Sect. 5): dynamic manipulability indices, ellipsoids and maps.

- :mod:`.ellipsoids`: the literal (Eqs. 39-43) and the forward-map ellipsoid of one part,
  from matrices, batched; where and why the two differ.
- :mod:`.indices`: the indices at a batch of poses of a mode, through one CasADi call.
- :mod:`.maps`: the indices over a (theta, x) or (theta, phi) grid at fixed z (Figs. 4, 5).
- :mod:`.summary`: extremes, reach, symmetry and the paper's isotropy claim of a map.
"""

from .ellipsoids import RANK_RTOL, EllipsoidPart, part_from_grams, part_from_matrices, part_grams, sym_eigh, sym_eigvals
from .indices import PARTS, DmeIndices, concat_indices, dme_function, dme_indices, part_rows
from .maps import (
                   CHUNK,
                   DEFAULT_GRID,
                   DEFAULT_RANGES,
                   DEFAULT_Z,
                   MAX_ANGLE,
                   MAX_GRID,
                   MAX_LENGTH,
                   DmeMap,
                   Grid,
                   GridLike,
                   MapGrid,
                   as_grid,
                   base_coordinates,
                   dme_map,
                   map_grid,
                   no_valid_cell_error,
                   second_coordinate,
)
from .summary import (
                   CLAIM_BAND,
                   MAP_FIELDS,
                   Extremum,
                   IsotropyTest,
                   extrema,
                   isotropy_test,
                   mirror_symmetric,
                   pose_text,
                   range_text,
                   summary_text,
                   symmetry_text,
)

__all__ = [
    "CHUNK", "CLAIM_BAND", "DEFAULT_GRID", "DEFAULT_RANGES", "DEFAULT_Z", "DmeIndices", "DmeMap", "EllipsoidPart",
    "Extremum", "Grid", "GridLike", "IsotropyTest", "MAP_FIELDS", "MAX_ANGLE", "MAX_GRID", "MAX_LENGTH", "MapGrid",
    "PARTS", "RANK_RTOL", "as_grid", "base_coordinates", "concat_indices", "dme_function", "dme_indices", "dme_map",
    "extrema", "isotropy_test", "map_grid", "mirror_symmetric", "no_valid_cell_error", "part_from_grams",
    "part_from_matrices", "part_grams", "part_rows", "pose_text", "range_text", "second_coordinate", "summary_text",
    "sym_eigh", "sym_eigvals", "symmetry_text",
]
