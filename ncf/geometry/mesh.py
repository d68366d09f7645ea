"""Triangle meshes of object models (mm), and what is derived from their vertices."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in the object frame, millimetres.

    Attributes:
        vertices: (M, 3) float64 positions, mm.
        faces: (F, 3) int64 vertex indices.
        normals: (M, 3) float64 per-vertex normals, or None.
        colors: (M, 3) uint8 per-vertex RGB, or None.
        texture_uv: (M, 2) float64 per-vertex texture coordinates, or None.
        texture_uv_face: (F, 6) float64 per-face corner texture coordinates (u0 v0 u1 v1 u2 v2),
            or None.
        texture_file: path of the texture image, resolved against the PLY's folder, or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    colors: np.ndarray | None = None
    texture_uv: np.ndarray | None = None
    texture_uv_face: np.ndarray | None = None
    texture_file: Path | None = None

    def transformed(self, R: np.ndarray, t: np.ndarray) -> Mesh:
        """The mesh with vertices R·v + t and normals R·n (R (3, 3), t (3,) in mm)."""
        normals = None if self.normals is None else self.normals @ np.asarray(R).T
        return replace(self, vertices=self.vertices @ np.asarray(R).T + t, normals=normals)


def diameter(points: np.ndarray) -> float:
    """The largest distance between two points (BOP's model diameter), mm.

    Exact: the farthest pair lies on the convex hull, so only hull vertices are compared.

    Args:
        points: (M, 3) vertices, mm.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    try:
        pts = pts[ConvexHull(pts).vertices]
    except QhullError:  # flat or degenerate point sets have no 3D hull: compare all points
        pass
    best = 0.0
    for start in range(0, len(pts), 1024):
        block = pts[start : start + 1024]
        d2 = ((block[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
        best = max(best, float(d2.max()))
    return float(np.sqrt(best))


def bounding_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min_xyz (3,), size_xyz (3,)) of the axis-aligned bounding box, mm."""
    pts = np.asarray(points, dtype=np.float64)
    lo, hi = pts.min(0), pts.max(0)
    return lo, hi - lo


_MAX_SUBDIVIDED_FACES = 300_000  # bounds time and memory of the subdivision for long thin faces


def resample_uniform(mesh: Mesh, spacing: float) -> Mesh:
    """A mesh with roughly uniformly spaced vertices (BOP's ``models_eval``), mm.

    Edges are split until none is longer than ``spacing``, then vertices are merged per
    ``spacing``-sized voxel (averaged), which evens out the density of the vertices that the
    BOP errors (MSSD, MSPD, ADD) are computed on. Colours and texture coordinates are dropped.
    """
    import open3d as o3d

    o3d_mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices), o3d.utility.Vector3iVector(mesh.faces)
    )
    for _ in range(6):
        v = np.asarray(o3d_mesh.vertices)
        f = np.asarray(o3d_mesh.triangles)
        edges = np.linalg.norm(v[f] - v[np.roll(f, 1, axis=1)], axis=-1)
        if len(f) == 0 or edges.max() <= spacing or 4 * len(f) > _MAX_SUBDIVIDED_FACES:
            break
        o3d_mesh = o3d_mesh.subdivide_midpoint(number_of_iterations=1)
    o3d_mesh = o3d_mesh.simplify_vertex_clustering(
        voxel_size=spacing, contraction=o3d.geometry.SimplificationContraction.Average
    )
    o3d_mesh.remove_degenerate_triangles()
    o3d_mesh.remove_unreferenced_vertices()
    return Mesh(
        vertices=np.asarray(o3d_mesh.vertices, np.float64),
        faces=np.asarray(o3d_mesh.triangles, np.int64),
    )


def coordinate_normalization(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(centre (3,), half size (3,)) of the model's bounding box, mm: the network predicts
    (y − centre) / half. The one place this scale is defined."""
    lo, size = bounding_box(vertices)
    return lo + size / 2.0, size / 2.0


def bounding_sphere(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (3,), radius) mm of the sphere about the bounding-box centre that holds every
    vertex: what a zoom frames (the centre is what a 2D box's centre points at)."""
    lo, size = bounding_box(vertices)
    centre = lo + size / 2.0
    return centre, float(np.linalg.norm(np.asarray(vertices) - centre, axis=1).max())
