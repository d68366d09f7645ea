"""Training query points and their ground truth (paper §4.4, docs/design.md).

Per image and GT instance, in the camera frame: near-surface points (surface samples plus
Gaussian noise), points in the bounding sphere and in the camera frustum; of these, a fixed
number inside and outside the model is kept. Targets: the object coordinates ȳ = R̄ᵀ(x − t̄) and
the signed distance — along the camera ray to the nearest surface crossing (the paper's) or the
ordinary 3D distance — negative inside. Occlusion is ignored on purpose: the network must learn
the whole surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from ncf.config import SampleConfig
from ncf.geometry.mesh import Mesh


@dataclass(frozen=True)
class QuerySamples:
    """pts_cam (N, 3) mm, coords_obj (N, 3) mm, sdf (N,) mm (negative inside)."""

    pts_cam: np.ndarray
    coords_obj: np.ndarray
    sdf: np.ndarray


class PosedModel:
    """An Open3D scene of the model at a pose, for distances and inside/outside tests."""

    def __init__(self, mesh: Mesh, R: np.ndarray, t: np.ndarray) -> None:
        self.mesh, self.R, self.t = mesh, np.asarray(R, np.float64), np.asarray(t, np.float64)
        self.vertices = mesh.vertices @ self.R.T + self.t
        self.scene = o3d.t.geometry.RaycastingScene(nthreads=1)
        self.scene.add_triangles(
            o3d.core.Tensor(self.vertices.astype(np.float32)),
            o3d.core.Tensor(mesh.faces.astype(np.uint32)),
        )

    def inside(self, pts: np.ndarray) -> np.ndarray:
        """(N,) bool (ray parity; the model must be closed)."""
        occupancy = self.scene.compute_occupancy(
            o3d.core.Tensor(pts.astype(np.float32)), nsamples=3
        )
        return occupancy.numpy() > 0.5

    def sdf_3d(self, pts: np.ndarray, inside: np.ndarray | None = None) -> np.ndarray:
        """(N,) the ordinary signed distance to the surface; ``inside`` (N,) bool if known."""
        distance = self.scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
        inside = self.inside(pts) if inside is None else inside
        return np.where(inside, -distance, distance).astype(np.float64)

    def sdf_ray(self, pts: np.ndarray, inside: np.ndarray | None = None) -> np.ndarray:
        """(N,) distance along the camera ray through x (both ways) to the nearest surface
        crossing, negative inside (+inf where the ray misses); ``inside`` (N,) bool if known."""
        d = pts / np.linalg.norm(pts, axis=1, keepdims=True)
        rays = np.concatenate([np.concatenate([pts, d], 1), np.concatenate([pts, -d], 1)])
        t_hit = self.scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)), nthreads=1)["t_hit"]
        t_hit = t_hit.numpy().reshape(2, len(pts)).min(axis=0).astype(np.float64)
        inside = self.inside(pts) if inside is None else inside
        return np.where(inside, -t_hit, t_hit)


def surface_points(mesh_vertices: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator):
    """(n, 3) points uniform on the surface (area-weighted triangles)."""
    tri = mesh_vertices[faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    pick = rng.choice(len(tri), n, p=area / area.sum())
    a, b = rng.random((2, n, 1))
    flip = (a + b) > 1
    a, b = np.where(flip, 1 - a, a), np.where(flip, 1 - b, b)
    t = tri[pick]
    return t[:, 0] + a * (t[:, 1] - t[:, 0]) + b * (t[:, 2] - t[:, 0])


def sample_queries(
    model: PosedModel,
    radius: float,
    K: np.ndarray,
    width: int,
    height: int,
    cfg: SampleConfig,
    rng: np.random.Generator,
) -> QuerySamples:
    """Query points for one instance (see the module docstring)."""
    centre = model.t
    near = surface_points(model.vertices, model.mesh.faces, cfg.near_surface, rng)
    near += rng.normal(0.0, cfg.surface_sigma, near.shape)
    direction = rng.normal(size=(cfg.in_sphere, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    sphere = centre + direction * radius * rng.random((cfg.in_sphere, 1)) ** (1 / 3)
    z_lo = max(centre[2] - cfg.frustum_margin * 2 * radius, 1.0)
    z_hi = centre[2] + cfg.frustum_margin * 2 * radius
    z = rng.uniform(z_lo, z_hi, cfg.in_frustum)
    uv = rng.uniform([0.0, 0.0], [width, height], (cfg.in_frustum, 2))
    frustum = np.c_[uv, np.ones(cfg.in_frustum)] @ np.linalg.inv(K).T * z[:, None]
    candidates = np.concatenate([near, sphere, frustum])
    # Inside/outside first, distances only for the points kept (a third of the candidates).
    inside = model.inside(candidates)
    inside_idx, outside_idx = np.flatnonzero(inside), np.flatnonzero(~inside)
    keep = np.concatenate(
        [
            rng.choice(inside_idx, cfg.inside, replace=len(inside_idx) < cfg.inside)
            if len(inside_idx) else np.zeros(0, int),
            rng.choice(outside_idx, cfg.outside, replace=len(outside_idx) < cfg.outside),
        ]
    )  # fmt: skip
    pts = candidates[keep]
    signed = model.sdf_ray if cfg.sdf == "ray" else model.sdf_3d
    sdf = signed(pts, inside[keep])
    coords = (pts - model.t) @ model.R  # ȳ = R̄ᵀ(x − t̄), as row vectors
    sdf_keep = np.where(np.isfinite(sdf), sdf, 1e4)  # a ray that misses the model: far outside
    return QuerySamples(pts_cam=pts, coords_obj=coords, sdf=sdf_keep)
