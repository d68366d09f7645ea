"""Where to query the field: the dense voxel grid of the paper, or coarse-to-fine over it.

Coarse-to-fine (beyond the paper): the fine grid's voxels (edge ``step``, DESIGN.md §2) are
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


def _sign_changes(keys: np.ndarray, index: np.ndarray, negative: np.ndarray) -> np.ndarray:
    """(n,) bool: voxels with a 26-neighbour (among those evaluated) of the other sign."""
    order = np.argsort(keys)
    sorted_keys = keys[order]
    changed = np.zeros(len(keys), dtype=bool)
    for offset in _NEIGHBOURS:
        neighbour_keys = _pack(index + offset)
        slot = np.searchsorted(sorted_keys, neighbour_keys).clip(max=len(keys) - 1)
        found = sorted_keys[slot] == neighbour_keys
        other = order[slot]
        differs = found & (negative[other] != negative)
        changed |= differs  # the partner is marked by the same test from its side
    return changed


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
            (DESIGN.md §2) says only "farther than δ" beyond it, so pass δ; inf for a true SDF.
    """
    fine_points = np.asarray(fine_points, dtype=np.float32)
    fine_index = voxel_indices(fine_points, step, np.asarray(origin, np.float64))
    alive = np.arange(len(fine_points))
    evaluations = 0
    for level in range(levels, 0, -1):
        if len(alive) == 0:
            break
        coarse = fine_index[alive] >> level  # arithmetic shift = floor division by 2^level
        keys, first, parent = np.unique(_pack(coarse), return_index=True, return_inverse=True)
        index = coarse[first]
        edge = step * (1 << level)
        centres = (np.asarray(origin) + edge * (index + 0.5)).astype(np.float32)
        sdf, inside = field(centres)
        evaluations += len(centres)
        reach = delta + (edge - step) * math.sqrt(3.0) / 2.0
        active = ~inside | (np.abs(sdf) < min(reach, trusted)) | _sign_changes(keys, index, sdf < 0)
        alive = alive[active[parent.ravel()]]
    evaluations += len(alive)
    return GridSearch(points=fine_points[alive], index=alive, evaluations=evaluations)
