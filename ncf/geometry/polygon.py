"""Convex polygons in the plane: hulls of point sets and whether two of them overlap."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """(K, 2) the corners of the convex hull of (N, 2) points, counter-clockwise."""
    points = np.asarray(points, np.float64)
    return points[ConvexHull(points).vertices]


def overlap(a: np.ndarray, b: np.ndarray, clearance: float = 0.0) -> bool:
    """Whether convex polygons ``a`` (K, 2) and ``b`` (L, 2) come closer than ``clearance``
    along every edge normal of the two (the separating axis theorem): polygons that only touch
    do not overlap at clearance 0; a positive clearance keeps a gap, a negative one allows that
    much interpenetration. Units are the points'."""
    for polygon in (a, b):
        edges = np.roll(polygon, -1, axis=0) - polygon
        axes = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        axes /= np.maximum(np.linalg.norm(axes, axis=1, keepdims=True), 1e-12)
        pa, pb = a @ axes.T, b @ axes.T  # (K, E), (L, E) projections on each axis
        gap = np.maximum(pb.min(0) - pa.max(0), pa.min(0) - pb.max(0))
        if (gap >= clearance).any():
            return False
    return True
