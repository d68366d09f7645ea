"""Where to query the field: the dense voxel grid of the paper, or coarse-to-fine over it.

Coarse-to-fine (beyond the paper): the fine grid's voxels (edge ``step``, docs/design.md) are
grouped into coarse voxels of edge ``step · 2^levels``. The field is evaluated at the coarse
centres; a coarse voxel is subdivided (into 8) only when it may hold fine voxels near the
surface: when its centre's |s| is below δ plus the largest distance from the centre to a fine
centre inside it (exact for a true SDF, which changes by at most the distance; for a field that
is a distance only up to a clamp, below the clamp), or when the sign
of s changes between it and one of its 26 neighbours (the surface passes between them — needed
because the trained SDF is clamped at δ and says nothing beyond it). Points the field marks as
outside the image are always subdivided. At the last level the fine voxels that survive are
evaluated, so the result is a subset of the dense grid's evaluations, equal to it wherever the
object is larger than a coarse voxel (:func:`safe_levels` picks the levels accordingly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_OFFSET = 1 << 20  # voxel indices are shifted to be non-negative before packing into int64
_NEIGHBOURS = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) != (0, 0, 0)
    ]
)

FieldFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""pts (n, 3) mm → (sdf (n,) mm, inside (n,) bool): the field at points, in any chunking."""


@dataclass
class GridSearch:
    """The fine-grid points that were evaluated at the last level and how many field
    evaluations all levels took together (the cost)."""

    points: np.ndarray
    """(M, 3) float32 fine voxel centres, mm, in the order of the fine grid."""
    index: np.ndarray
    """(M,) their positions in the fine grid."""
    evaluations: int


def safe_levels(step: float, smallest_half_size: float, levels: int) -> int:
    """The most levels ≤ ``levels`` whose coarse voxel edge step·2^l is at most the object's
    smallest bounding-box half size: a coarse voxel larger than the object can fall between its
    surface samples and miss it entirely (a thin ruler is then searched densely)."""
    while levels > 0 and step * (1 << levels) > smallest_half_size:
        levels -= 1
    return levels


def voxel_indices(points: np.ndarray, step: float, origin: np.ndarray) -> np.ndarray:
    """(N, 3) int64 index of the voxel of edge ``step`` (grid starting at ``origin``) that holds
    each point: the inverse of centre = origin + step · (index + 0.5)."""
    return np.floor((np.asarray(points, np.float64) - origin) / step).astype(np.int64)


def _pack(index: np.ndarray) -> np.ndarray:
    shifted = index + _OFFSET
    return (shifted[:, 0] << 42) | (shifted[:, 1] << 21) | shifted[:, 2]


@dataclass
class _Level:
    """The voxels of one coarse level that hold ``alive`` fine points: index (n, 3), for each
    alive fine point its voxel (parent (m,)), and the 26-neighbour table (n, 26), −1 if absent."""

    index: np.ndarray
    parent: np.ndarray
    neighbours: np.ndarray


def _level(fine_index: np.ndarray, alive: np.ndarray, level: int) -> _Level:
    coarse = fine_index[alive] >> level  # arithmetic shift = floor division by 2^level
    keys, first, parent = np.unique(_pack(coarse), return_index=True, return_inverse=True)
    index = coarse[first]
    neighbours = np.full((len(keys), len(_NEIGHBOURS)), -1, dtype=np.int64)
    for k, offset in enumerate(_NEIGHBOURS):
        wanted = _pack(index + offset)
        slot = np.searchsorted(keys, wanted).clip(max=len(keys) - 1)  # keys are sorted
        neighbours[:, k] = np.where(keys[slot] == wanted, slot, -1)
    return _Level(index, parent.ravel(), neighbours)


def _sign_changes(level: _Level, negative: np.ndarray) -> np.ndarray:
    """(n,) bool: voxels with a 26-neighbour (among those evaluated) of the other sign."""
    present = level.neighbours >= 0
    other = negative[level.neighbours.clip(min=0)]
    return (present & (other != negative[:, None])).any(axis=1)


class GridHierarchy:
    """The coarse levels over a fine grid, built once and reused for every image taken with
    the same camera and depth range (the top level's structure is the costly part)."""

    def __init__(self, fine_points: np.ndarray, step: float, origin: np.ndarray, levels: int):
        self.points = np.asarray(fine_points, dtype=np.float32)
        self.step, self.origin, self.levels = step, np.asarray(origin, np.float64), levels
        self.fine_index = voxel_indices(self.points, step, self.origin)
        everything = np.arange(len(self.points))
        self.top = _level(self.fine_index, everything, levels) if levels > 0 else None

    def search(self, field: FieldFn, delta: float, trusted: float = math.inf) -> GridSearch:
        """See :func:`coarse_to_fine`."""
        alive = np.arange(len(self.points))
        evaluations = 0
        for level in range(self.levels, 0, -1):
            if len(alive) == 0:
                break
            structure = self.top if level == self.levels else _level(self.fine_index, alive, level)
            edge = self.step * (1 << level)
            centres = (self.origin + edge * (structure.index + 0.5)).astype(np.float32)
            sdf, inside = field(centres)
            evaluations += len(centres)
            reach = delta + (edge - self.step) * math.sqrt(3.0) / 2.0
            active = ~inside | (np.abs(sdf) < min(reach, trusted))
            active |= _sign_changes(structure, sdf < 0)
            alive = alive[active[structure.parent]]
        evaluations += len(alive)
        return GridSearch(points=self.points[alive], index=alive, evaluations=evaluations)


def coarse_to_fine(
    fine_points: np.ndarray,
    step: float,
    origin: np.ndarray,
    field: FieldFn,
    delta: float,
    levels: int,
    trusted: float = math.inf,
) -> GridSearch:
    """Evaluates ``field`` on a hierarchy over the fine grid and returns the fine points whose
    coarse ancestors all may hold the surface (see the module docstring).

    Args:
        fine_points: (N, 3) centres of the fine voxels (e.g. :func:`frustum_grid`), mm.
        step: fine voxel edge, mm.
        origin: (3,) a corner of the fine grid (voxel centres at origin + step·(i + 0.5)).
        field: the field at points (called once per level).
        delta: the |s| below which a point is a correspondence, mm.
        levels: coarse levels above the fine grid (0: dense, every point evaluated).
        trusted: the largest |s| that is a distance: a network trained on SDFs clamped at δ
            (docs/design.md) says only "farther than δ" beyond it, so pass δ; inf for a true SDF.
    """
    return GridHierarchy(fine_points, step, origin, levels).search(field, delta, trusted)
