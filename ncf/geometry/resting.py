"""How a rigid object comes to rest on a plane: its stable faces and how likely each is.

A convex-hull facet is a stable resting face when the centre of mass projects inside it. The
quasi-static model of a dropped object (Wiegley, Goldberg et al., "A complete algorithm for
designing passive fences", 1996) rests it on the facet that the gravity direction from the
centre of mass meets, so a facet's probability is the solid angle it subtends at the centre of
mass; the solid angle of an unstable facet is given to the stable ones in proportion (the object
topples on, and one level of toppling is not followed here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ncf.geometry.mesh import Mesh
from ncf.geometry.transforms import axis_angle_to_matrix

_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class RestingPoses:
    """The stable ways an object rests on the plane z = 0 of a table frame (z up).

    Attributes:
        rotations: (K, 3, 3) table_R_obj that turn a stable facet's outward normal to −z; any
            rotation about z after it rests the object on the same facet.
        probabilities: (K,) how often a dropped object lands on each facet, summing to 1.
        normals: (K, 3) the facets' outward normals in the object frame.
    """

    rotations: np.ndarray
    probabilities: np.ndarray
    normals: np.ndarray

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """(3, 3) table_R_obj: a facet drawn by probability, turned by a uniform yaw about z."""
        k = rng.choice(len(self.probabilities), p=self.probabilities)
        yaw = axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), rng.uniform(0.0, 2.0 * np.pi))
        return yaw @ self.rotations[k]


def centre_of_mass(mesh: Mesh) -> np.ndarray:
    """(3,) centre of mass of the solid of uniform density that the mesh bounds, mm.

    From the signed volumes of the tetrahedra between the origin and each face; a mesh that
    does not enclose a volume consistently (open scans, flipped faces: less than half the volume
    of its convex hull) gets its convex hull's centre of mass instead.
    """
    vertices = np.asarray(mesh.vertices, np.float64)
    hull = ConvexHull(vertices)
    volume, centre = _solid(vertices, np.asarray(mesh.faces, np.int64))
    if volume > 0.5 * hull.volume:
        return centre
    return _solid(vertices, _outward(vertices, hull))[1]


def _solid(vertices: np.ndarray, faces: np.ndarray) -> tuple[float, np.ndarray]:
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    volumes = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    total = float(volumes.sum())
    if abs(total) < 1e-12:
        return 0.0, vertices.mean(0)
    return total, (volumes[:, None] * (a + b + c)).sum(0) / (4.0 * total)


def _outward(vertices: np.ndarray, hull: ConvexHull) -> np.ndarray:
    """The hull's triangles ordered so that their normals point out of the hull."""
    faces = hull.simplices.copy()
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0
    faces[inward] = faces[inward][:, [0, 2, 1]]
    return faces


def resting_poses(mesh: Mesh, min_probability: float = 0.01) -> RestingPoses:
    """The stable facets of ``mesh``'s convex hull and their landing probabilities.

    Args:
        mesh: object-frame mesh, mm; a flat one (no volume) rests as modelled.
        min_probability: facets less likely than this (slivers of a scanned surface) are dropped
            before the probabilities are normalised.
    """
    vertices = np.asarray(mesh.vertices, np.float64)
    try:
        hull = ConvexHull(vertices)
    except QhullError:  # flat (a sheet, a decal): it lies as modelled
        return RestingPoses(np.eye(3)[None], np.ones(1), _DOWN[None].copy())
    com = centre_of_mass(mesh)
    faces = _outward(vertices, hull)
    angles = _solid_angles(vertices[faces] - com)  # as seen from the centre of mass
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]
    # One facet = the hull triangles in one plane (Qhull splits polygons into triangles, their
    # planes equal to rounding).
    size = float(np.ptp(vertices, axis=0).max())
    keys = np.round(np.column_stack([normals, offsets / size]) * 1e6).astype(np.int64)
    _, first, facet = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    facet = facet.reshape(-1)
    feet = com - (normals @ com + offsets)[:, None] * normals  # com projected on each plane
    holds = _inside(feet, vertices[faces], normals)
    stable = np.zeros(facet.max() + 1, bool)
    np.logical_or.at(stable, facet, holds)
    weights = np.bincount(facet, weights=angles)
    total = angles.sum()
    weights, stable_normals = weights[stable], normals[first][stable]
    weights = weights / total
    keep = weights >= min_probability if (weights >= min_probability).any() else weights > 0
    weights = weights[keep] / weights[keep].sum()
    stable_normals = stable_normals[keep]
    rotations = np.stack([_turn_onto(n, _DOWN) for n in stable_normals])
    return RestingPoses(rotations, weights, stable_normals)


_CACHE: dict[int, tuple[Mesh, RestingPoses]] = {}


def cached_resting_poses(mesh: Mesh) -> RestingPoses:
    """:func:`resting_poses`, computed once per mesh object in this process (the cache holds
    the mesh, so its id is not reused while the entry lives)."""
    hit = _CACHE.get(id(mesh))
    if hit is None or hit[0] is not mesh:
        if len(_CACHE) >= 512:
            _CACHE.clear()
        hit = _CACHE[id(mesh)] = (mesh, resting_poses(mesh))
    return hit[1]


def _solid_angles(corners: np.ndarray) -> np.ndarray:
    """(F,) solid angles (sr) of triangles (F, 3, 3) seen from the origin (Van Oosterom and
    Strackee, 1983)."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
    numerator = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
    denominator = (
        la * lb * lc
        + np.einsum("ij,ij->i", a, b) * lc
        + np.einsum("ij,ij->i", a, c) * lb
        + np.einsum("ij,ij->i", b, c) * la
    )
    return 2.0 * np.arctan2(numerator, denominator)


def _inside(points: np.ndarray, triangles: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(T,) whether each of (T, 3) points lies inside its triangle of (T, 3, 3), edges included;
    point and triangle in the plane of the (T, 3) normal."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    area = np.einsum("ij,ij->i", np.cross(b - a, c - a), normals)
    signs = np.stack(
        [
            np.einsum("ij,ij->i", np.cross(q - p, points - p), normals)
            for p, q in ((a, b), (b, c), (c, a))
        ]
    ) * np.sign(area)
    return np.all(signs >= -1e-9 * np.abs(area), axis=0)


def _turn_onto(v: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3, 3) the shortest rotation taking unit vector ``v`` onto unit vector ``target``."""
    axis = np.cross(v, target)
    sine, cosine = np.linalg.norm(axis), float(v @ target)
    if sine < 1e-12:
        if cosine > 0:
            return np.eye(3)
        other = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        return axis_angle_to_matrix(np.cross(v, other), np.pi)
    return axis_angle_to_matrix(axis, float(np.arctan2(sine, cosine)))
