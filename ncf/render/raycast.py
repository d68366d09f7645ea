"""CPU rendering by ray casting with Open3D's RaycastingScene (Embree). Rays pass through pixel
centres (docs/design.md, conventions), so depth and masks agree with the BOP renderers' convention.

:func:`raycast` gives the geometric images (depth, instance ids, normals, hit triangles) that GT
masks, visibility and VSD are computed from; :func:`render` adds colour: vertex colours or a UV
texture, Lambert + Phong lighting from point and directional lights with cast shadows, over a
background, optionally supersampled for anti-aliasing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d

from ncf.geometry.camera import crop_resize_K
from ncf.geometry.mesh import Mesh
from ncf.render.scene import Light, Raycast, Render, SceneObject
from ncf.render.shading import shade

__all__ = ["Light", "ObjectRaycaster", "Raycast", "Render", "SceneObject", "camera_rays", "raycast",
           "render"]  # fmt: skip


def camera_rays(
    K: np.ndarray, width: int, height: int, window: tuple[int, int, int, int] | None = None
) -> np.ndarray:
    """Rays (origin, direction) through pixel centres, direction z = 1, so a hit's ray parameter
    equals its camera Z.

    Args:
        K: (3, 3) intrinsics; width, height: image size in pixels.
        window: optional (x0, y0, x1, y1) pixel range [x0, x1) × [y0, y1) within the image.

    Returns:
        (h, w, 6) float32 rays of the window (the whole image by default).
    """
    x0, y0, x1, y1 = window or (0, 0, width, height)
    K_inv = np.linalg.inv(np.asarray(K, np.float64))
    u = (np.arange(x0, x1) + 0.5)[None, :]
    v = (np.arange(y0, y1) + 0.5)[:, None]
    # For a pinhole K (last row 0 0 1) the third row of K⁻¹ is (0, 0, 1): direction z = 1.
    rays = np.zeros((y1 - y0, x1 - x0, 6), np.float32)
    rays[..., 3] = K_inv[0, 0] * u + K_inv[0, 1] * v + K_inv[0, 2]
    rays[..., 4] = K_inv[1, 0] * u + K_inv[1, 1] * v + K_inv[1, 2]
    rays[..., 5] = 1.0
    return rays


def build_scene(objects: Sequence[SceneObject]) -> o3d.t.geometry.RaycastingScene:
    """An Embree scene of the posed objects; geometry id i is objects[i]."""
    scene = o3d.t.geometry.RaycastingScene(nthreads=1)
    for i, obj in enumerate(objects):
        gid = scene.add_triangles(
            o3d.core.Tensor(obj.posed_vertices().astype(np.float32)),
            o3d.core.Tensor(obj.mesh.faces.astype(np.uint32)),
        )
        assert gid == i  # ids are consecutive from 0 in a new scene; render relies on it
    return scene


def raycast(
    meshes: Sequence[Mesh],
    poses: Sequence[tuple[np.ndarray, np.ndarray]],
    K: np.ndarray,
    width: int,
    height: int,
    window: tuple[int, int, int, int] | None = None,
) -> Raycast:
    """Casts one ray per pixel centre into the scene of ``meshes`` at ``poses``.

    Args:
        meshes: object-frame meshes, mm.
        poses: one (cam_R_obj (3, 3), cam_t_obj (3,) mm) per mesh.
        K: (3, 3) intrinsics in pixels; width, height: image size in pixels.
        window: optional (x0, y0, x1, y1): cast only the rays of these pixels.

    Returns:
        A :class:`Raycast` of the window (H × W images for the whole image).
    """
    objects = [SceneObject(m, R, t) for m, (R, t) in zip(meshes, poses, strict=True)]
    return _cast(build_scene(objects), camera_rays(K, width, height, window))


class ObjectRaycaster:
    """One mesh's scene, built once in the object frame and cast from any pose: the rays turn
    into the object frame instead of the mesh into the camera's. Building an Embree scene of a
    12k-triangle model costs ~25× casting 64 × 64 rays into it, so a training step that ray casts
    each example's object (the zoomed baselines) builds nothing."""

    def __init__(self, mesh: Mesh) -> None:
        self.scene = build_scene([SceneObject(mesh, np.eye(3), np.zeros(3))])

    def cast(self, cam_R_obj: np.ndarray, cam_t_obj: np.ndarray, K: np.ndarray, width: int,
             height: int) -> Raycast:  # fmt: skip
        """:func:`raycast` of the mesh alone at pose (cam_R_obj (3, 3), cam_t_obj (3,) mm)."""
        R = np.asarray(cam_R_obj, np.float64)
        rays = camera_rays(K, width, height)
        # x_obj = Rᵀ(x_cam − t): the origin goes to −Rᵀt, directions turn by Rᵀ (lengths kept,
        # so the ray parameter of a hit is still its camera Z).
        rays[..., :3] = -R.T @ np.asarray(cam_t_obj, np.float64)
        rays[..., 3:] = rays[..., 3:] @ R.astype(np.float32)
        hits = _cast(self.scene, rays)
        normals = (hits.normals.astype(np.float64) @ R.T).astype(np.float32)
        return Raycast(hits.depth, hits.instance, normals, hits.triangle, hits.barycentric)


def _cast(scene: o3d.t.geometry.RaycastingScene, rays: np.ndarray) -> Raycast:
    hits = scene.cast_rays(o3d.core.Tensor(rays), nthreads=1)
    depth = hits["t_hit"].numpy()  # float32, +inf where nothing is hit
    miss = ~np.isfinite(depth)
    depth[miss] = 0.0
    instance = hits["geometry_ids"].numpy().view(np.int32)  # INVALID_ID = 2³² − 1 → −1
    instance[miss] = -1
    normals = hits["primitive_normals"].numpy()  # Open3D leaves (0, 0, 0) for a miss
    triangle = hits["primitive_ids"].numpy().astype(np.int64)
    triangle[miss] = -1
    return Raycast(depth, instance, normals, triangle, hits["primitive_uvs"].numpy())


def render(
    objects: Sequence[SceneObject],
    K: np.ndarray,
    width: int,
    height: int,
    lights: Sequence[Light],
    ambient: np.ndarray | float = 0.25,
    background: np.ndarray | None = None,
    supersample: int = 1,
    shadow_stride: int = 1,
    floor: SceneObject | None = None,
) -> Render:
    """Renders colour, depth and instance ids of ``objects`` seen by the camera K.

    Depth and instance ids are sampled at pixel centres; colour is shaded at
    ``supersample`` × ``supersample`` sub-pixel centres per pixel and averaged (anti-aliasing).

    Args:
        objects: the posed objects; objects[i] has instance id i.
        K: (3, 3) intrinsics; width, height: image size in pixels.
        lights: point or directional lights (camera frame, mm), cast shadows.
        ambient: ambient light, a scalar or an RGB triple (linear units).
        background: (H, W, 3) uint8 image behind the objects; mid grey when None.
        supersample: sub-pixel samples per axis (1 = none).
        shadow_stride: cast shadow rays from every n-th pixel per axis and interpolate (soft
            shadow edges, n² fewer rays); 1 = one per pixel.
        floor: a square of two triangles in its own z = 0 plane (:func:`floor_square`) that the
            objects stand on; it has instance id len(objects). It is intersected analytically
            and never shadows the objects (the lights are on the objects' side of it).

    Returns:
        A :class:`Render`.
    """
    scene = build_scene(objects)
    rays = camera_rays(K, width, height)
    everything = [*objects, floor] if floor is not None else list(objects)
    floor_at = len(objects) if floor is not None else None
    cast = _cast_with_floor(scene, rays, floor, len(objects))
    if background is None:
        background = np.full((height, width, 3), 128, np.uint8)
    s = int(supersample)
    if s == 1:
        rgb = shade(
            scene, cast, everything, rays, lights, ambient, background, shadow_stride, floor_at
        )
    else:
        K_s = crop_resize_K(K, scale=float(s))
        rays_s = camera_rays(K_s, width * s, height * s)
        cast_s = _cast_with_floor(scene, rays_s, floor, len(objects))
        back_s = np.repeat(np.repeat(background, s, axis=0), s, axis=1)
        fine = shade(
            scene, cast_s, everything, rays_s, lights, ambient, back_s, shadow_stride * s, floor_at
        ).astype(np.float32)
        rgb = fine.reshape(height, s, width, s, 3).mean(axis=(1, 3))
        rgb = np.clip(np.round(rgb), 0, 255).astype(np.uint8)
    return Render(rgb=rgb, depth=cast.depth, instance=cast.instance)


def floor_square(half_size: float) -> Mesh:
    """The mesh a floor must have: the square [−h, h]² at z = 0, faces (0, 1, 2) and (0, 2, 3),
    with texture coordinates 0..1 over it (scale them for tiling)."""
    h = float(half_size)
    return Mesh(
        vertices=np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]]),
        faces=np.array([[0, 1, 2], [0, 2, 3]]),
        texture_uv=np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
    )


def _cast_with_floor(
    scene: o3d.t.geometry.RaycastingScene,
    rays: np.ndarray,
    floor: SceneObject | None,
    floor_index: int,
) -> Raycast:
    """:func:`_cast`, plus the analytic intersection with the floor square where it is nearer."""
    cast = _cast(scene, rays)
    if floor is None:
        return cast
    R = np.asarray(floor.cam_R_obj, np.float32)
    normal = R[:, 2]
    point = np.asarray(floor.cam_t_obj, np.float32)
    dirs = rays[..., 3:].reshape(-1, 3)
    depth = cast.depth.reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.float32(point @ normal) / (dirs @ normal)  # ray parameter = camera Z (dir z = 1)
    ahead = np.flatnonzero((z > 0) & np.isfinite(z) & ((depth == 0) | (z < depth)))
    zs = z[ahead]
    # The hit in the floor's frame: x = Rᵀ(z·d − p) = z·(Rᵀd) − Rᵀp, in two of the three axes.
    local = (dirs[ahead] @ R[:, :2]) * zs[:, None] - (point @ R[:, :2])
    h = np.float32(np.abs(floor.mesh.vertices[:, 0]).max())
    inside = (np.abs(local[:, 0]) <= h) & (np.abs(local[:, 1]) <= h)
    on, local, zs = ahead[inside], local[inside], zs[inside]
    # Barycentrics in triangle (0, 1, 2) when x ≥ y, else in (0, 2, 3); corners (±h, ±h).
    a = (local[:, 0] + h) / (2 * h)
    b = (local[:, 1] + h) / (2 * h)
    first = a >= b
    facing = -normal if normal[2] > 0 else normal
    depth[on] = zs
    cast.instance.reshape(-1)[on] = floor_index
    cast.normals.reshape(-1, 3)[on] = facing
    cast.triangle.reshape(-1)[on] = ~first  # triangle 0 or 1
    bary = cast.barycentric.reshape(-1, 2)
    bary[on, 0] = np.where(first, a - b, a)  # weight of the triangle's second corner
    bary[on, 1] = np.where(first, b, b - a)  # weight of its third corner
    return cast
