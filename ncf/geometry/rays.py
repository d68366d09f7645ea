"""The correspondences along each camera ray: keep those near the middle of their ray's run.

Beyond the paper. A field that cannot tell how deep the surface lies marks a thick run of
query points along a viewing ray as near the surface (|ŝ| < δ): the run brackets the surface,
and its ends are the points furthest from it. :func:`ray_median_band` keeps, per ray, the points
whose depth lies within ``band`` of the median depth of that ray's points — a robust estimate
of where the surface crosses the ray — so that RANSAC fits fewer points off the surface.

Rays are pixel cells of the camera (the frame's origin, looking along +z): the cell is one
voxel ``step`` wide at the points' median depth, so that each column of the query grid falls
into about one cell.
"""

from __future__ import annotations

import numpy as np


def ray_cells(points: np.ndarray, step: float) -> np.ndarray:
    """(N,) int64: the ray (pixel cell) of each (N, 3) camera-frame point (mm, z > 0), cells
    ``step`` mm wide at the points' median depth; equal labels share a ray."""
    points = np.asarray(points, np.float64)
    if not len(points):
        return np.zeros(0, np.int64)
    direction = points[:, :2] / points[:, 2:3]  # the ray's slope, x/z and y/z
    cell = step / float(np.median(points[:, 2]))
    key = np.floor(direction / cell).astype(np.int64)
    return np.unique(key, axis=0, return_inverse=True)[1].reshape(-1)


def ray_median_band(points: np.ndarray, step: float, band: float) -> np.ndarray:
    """(N,) bool: the (N, 3) camera-frame points (mm) whose depth lies within ``band`` mm of the
    median depth of the points on their ray (:func:`ray_cells`); every ray keeps at least its
    median point (of an even count, the nearer of the two middle ones)."""
    points = np.asarray(points, np.float64)
    if not len(points):
        return np.zeros(0, bool)
    ray = ray_cells(points, step)
    order = np.lexsort((points[:, 2], ray))  # by ray, then by depth along it
    counts = np.bincount(ray)  # labels are 0 … R − 1, so ray r starts at starts[r]
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    median_depth = points[order[starts + (counts - 1) // 2], 2]
    return np.abs(points[:, 2] - median_depth[ray]) <= band
