"""Surface colour and lighting of ray-cast hits: albedo from vertex colours or a UV texture,
Lambert diffuse + Phong specular per light, shadows by occlusion rays, in linear light (sRGB
gamma 2.2 in and out).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import cv2
import numpy as np
import open3d as o3d

from ncf.render.scene import Light, Raycast, SceneObject

GAMMA = 2.2
_SHADOW_OFFSET = 0.5  # mm along the normal, so a shadow ray does not hit its own surface
_DEFAULT_ALBEDO = np.array([170.0, 170.0, 170.0])


def shade(
    scene: o3d.t.geometry.RaycastingScene,
    cast: Raycast,
    objects: Sequence[SceneObject],
    rays: np.ndarray,
    lights: Sequence[Light],
    ambient: np.ndarray | float,
    background: np.ndarray,
    shadow_stride: int = 1,
    floor_index: int | None = None,
) -> np.ndarray:
    """Colours the hits of ``cast`` (rays (H, W, 6)) and composites them over ``background``.

    Works in float32 on the hit pixels only; the gamma curves are lookup tables. With
    ``shadow_stride`` s > 1, shadow rays are cast from every s-th pixel per axis and the shadow
    factor is interpolated in between (soft shadow edges, s² fewer rays); pixels with no sampled
    neighbour cast their own ray. ``objects[floor_index]``, when given, is a floor square (see
    :func:`ncf.render.raycast.floor_square`), shaded in closed form: on a plane n·p is constant.

    Returns:
        (H, W, 3) uint8 sRGB image.
    """
    out = background.copy()
    ambient_rgb = np.broadcast_to(np.asarray(ambient, np.float32), (3,))
    on_floor = cast.instance == (-2 if floor_index is None else floor_index)
    on_objects = (cast.instance >= 0) & ~on_floor
    flat_out = out.reshape(-1, 3)
    if on_objects.any():
        idx, srgb = _shade_objects(
            scene, cast, objects, rays, lights, ambient_rgb, on_objects, shadow_stride
        )
        flat_out[idx] = srgb
    if on_floor.any():
        idx, srgb = _shade_floor(
            scene, cast, objects[floor_index], rays, lights, ambient_rgb, on_floor, shadow_stride
        )
        flat_out[idx] = srgb
    return out


def _shade_objects(
    scene: o3d.t.geometry.RaycastingScene,
    cast: Raycast,
    objects: Sequence[SceneObject],
    rays: np.ndarray,
    lights: Sequence[Light],
    ambient: np.ndarray,
    mask: np.ndarray,
    shadow_stride: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Flat pixel indices of ``mask`` and their (n, 3) uint8 colours: meshes, per-pixel normals."""
    idx = np.flatnonzero(mask)  # gathers by flat index are cheaper than boolean masks

    def gather(image: np.ndarray) -> np.ndarray:
        return np.take(image.reshape(mask.size, -1), idx, axis=0)

    view = np.take(rays[..., 3:].reshape(-1, 3), idx, axis=0)
    points = view * gather(cast.depth)
    instance = gather(cast.instance)[:, 0]
    triangle = gather(cast.triangle)[:, 0]
    bary = gather(cast.barycentric)
    weights = np.stack([1.0 - bary[:, 0] - bary[:, 1], bary[:, 0], bary[:, 1]], axis=-1)
    face_normals = gather(cast.normals)

    albedo = np.empty((len(points), 3), np.float32)
    normals = face_normals.copy()
    specular = np.empty(len(points), np.float32)
    shininess = np.empty(len(points), np.float32)
    for index in np.flatnonzero(np.bincount(instance)):
        sel = np.flatnonzero(instance == index)
        obj = objects[index]
        corners = obj.mesh.faces[triangle[sel]]  # (n, 3) vertex ids
        albedo[sel] = _albedo(obj, corners, triangle[sel], weights[sel])
        if obj.mesh.normals is not None:  # smooth shading; face normals are unit already
            n = np.einsum("nk,nkc->nc", weights[sel], obj.mesh.normals[corners].astype(np.float32))
            n = n @ np.asarray(obj.cam_R_obj, np.float32).T
            normals[sel] = n / np.maximum(_norm(n), 1e-12)[:, None]
        specular[sel] = obj.specular
        shininess[sel] = obj.shininess
    # Face the viewer: the face normal decides the side, the smooth normal follows it.
    facing = np.where(_dot(face_normals, view) > 0, -1.0, 1.0).astype(np.float32)
    face_normals *= facing[:, None]
    normals *= np.where(_dot(normals, face_normals) < 0, -1.0, 1.0).astype(np.float32)[:, None]

    to_eye = -view / _norm(view)[:, None]
    n_dot_v = _dot(normals, to_eye)
    origins = points + np.float32(_SHADOW_OFFSET) * face_normals
    diffuse_rgb = ambient[None, :].copy()
    specular_rgb = np.zeros((1, 3), np.float32)
    for light in lights:
        if light.position is not None:
            to_light = np.asarray(light.position, np.float32) - origins
            l_dir = to_light / _norm(to_light)[:, None]
            n_dot_l = _dot(normals, l_dir)
            l_dot_v = _dot(l_dir, to_eye)
        else:
            direction = _towards(light)
            to_light = np.broadcast_to(direction * np.float32(1e6), origins.shape)
            n_dot_l = normals @ direction
            l_dot_v = to_eye @ direction

        def segments(rows, to_light=to_light):
            return origins[rows], to_light[rows]

        lit = _shadow_factor(scene, mask, idx, segments, n_dot_l > 0, shadow_stride)
        diffuse_rgb, specular_rgb = _add_light(
            diffuse_rgb, specular_rgb, light, lit, n_dot_l, n_dot_v, l_dot_v, shininess, specular
        )
    return idx, _to_srgb(_TO_LINEAR[np.clip(albedo + 0.5, 0, 255).astype(np.uint8)], diffuse_rgb,
                         specular_rgb)  # fmt: skip


def _shade_floor(
    scene: o3d.t.geometry.RaycastingScene,
    cast: Raycast,
    floor: SceneObject,
    rays: np.ndarray,
    lights: Sequence[Light],
    ambient: np.ndarray,
    mask: np.ndarray,
    shadow_stride: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Like :func:`_shade_objects` for the floor plane, with scalar per-pixel terms only.

    On the plane {p : n·p = c} every dot product with the normal is a constant or a ratio of
    per-pixel scalars: n·(L − p) = n·L − c, |L − p|² = |L|² − 2z(L·d) + z²|d|², n·v = −c/|p|.
    """
    idx = np.flatnonzero(mask)
    R = np.asarray(floor.cam_R_obj, np.float32)
    normal = R[:, 2] if R[2, 2] < 0 else -R[:, 2]  # towards the camera
    c = np.float32(normal @ np.asarray(floor.cam_t_obj, np.float32))  # n·p on the floor (< 0)
    d = np.take(rays[..., 3:].reshape(-1, 3), idx, axis=0)  # ray directions, z = 1
    z = np.take(cast.depth.reshape(-1), idx)
    d_norm2 = _dot(d, d)
    p_norm = z * np.sqrt(d_norm2)

    # Albedo: the square's corners carry uv = (0,0), (s,0), (s,s), (0,s); recover the square's
    # coordinates (a, b) ∈ [0, 1]² from the barycentrics of triangle (0,1,2) or (0,2,3).
    bary = np.take(cast.barycentric.reshape(-1, 2), idx, axis=0)
    second = np.take(cast.triangle.reshape(-1), idx) == 1
    a = np.where(second, bary[:, 0], bary[:, 0] + bary[:, 1])
    b = np.where(second, bary[:, 0] + bary[:, 1], bary[:, 1])
    scale = floor.mesh.texture_uv[2].astype(np.float32)  # uv of the (+h, +h) corner
    linear = _TO_LINEAR[_sample_bilinear(floor.texture, np.stack([a * scale[0], b * scale[1]], -1))
                        .astype(np.uint8)]  # fmt: skip

    n_dot_v = -c / p_norm
    diffuse_rgb = ambient[None, :].copy()
    specular_rgb = np.zeros((1, 3), np.float32)
    offset = np.float32(_SHADOW_OFFSET) * normal
    for light in lights:
        if light.position is not None:
            L = np.asarray(light.position, np.float32)
            l_dot_d = d @ L
            dist = np.sqrt(np.maximum(L @ L - 2 * z * l_dot_d + z * z * d_norm2, 1e-12))
            n_dot_l = (normal @ L - c) / dist
            l_dot_v = (p_norm * p_norm - z * l_dot_d) / (dist * p_norm)

            def segments(rows, L=L):
                origins = d[rows] * z[rows, None] + offset
                return origins, L - origins
        else:
            towards = _towards(light)
            n_dot_l = np.full(len(idx), normal @ towards, np.float32)
            l_dot_v = -z * (d @ towards) / p_norm

            def segments(rows, towards=towards):
                origins = d[rows] * z[rows, None] + offset
                return origins, np.broadcast_to(towards * np.float32(1e6), origins.shape)

        lit = _shadow_factor(scene, mask, idx, segments, n_dot_l > 0, shadow_stride)
        diffuse_rgb, specular_rgb = _add_light(
            diffuse_rgb, specular_rgb, light, lit, n_dot_l, n_dot_v, l_dot_v,
            np.float32(floor.shininess), np.float32(floor.specular),
        )  # fmt: skip
    return idx, _to_srgb(linear, diffuse_rgb, specular_rgb)


def _add_light(
    diffuse_rgb, specular_rgb, light, lit, n_dot_l, n_dot_v, l_dot_v, shininess, specular
):
    """Adds one light's Lambert and Phong terms; (n,) scalars in, (n, 3) sums out.

    Phong's r·v with r = 2(n·l)n − l is 2(n·l)(n·v) − l·v: no per-pixel vectors needed.
    """
    r_dot_v = np.clip(2.0 * n_dot_l * n_dot_v - l_dot_v, 0.0, None)
    phong = r_dot_v**shininess * specular * lit
    diffuse = np.clip(n_dot_l, 0.0, None) * lit
    strength = _strength(light)
    return diffuse_rgb + diffuse[:, None] * strength, specular_rgb + phong[:, None] * strength


def _towards(light: Light) -> np.ndarray:
    """(3,) float32 unit vector towards a directional light."""
    return (-np.asarray(light.direction, np.float64) / np.linalg.norm(light.direction)).astype(
        np.float32
    )


def _strength(light: Light) -> np.ndarray:
    return (np.float32(light.intensity) * np.asarray(light.color, np.float32))[None, :]


def _to_srgb(linear: np.ndarray, diffuse: np.ndarray, specular: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 sRGB of albedo (linear) × diffuse light + specular light."""
    radiance = linear * diffuse + specular
    index = np.clip(radiance * (_LUT_SIZE - 1) + 0.5, 0, _LUT_SIZE - 1).astype(np.int32)
    return _TO_SRGB[index]


def _shadow_factor(
    scene: o3d.t.geometry.RaycastingScene,
    mask: np.ndarray,
    idx: np.ndarray,
    segments: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    facing: np.ndarray,
    stride: int,
) -> np.ndarray:
    """(n,) float32 in [0, 1]: how much of the light reaches each pixel idx of ``mask``.

    ``segments(rows)`` gives the (origins, to_light) of those rows; only rows facing the light
    cast a ray. With stride > 1, rays are cast on a coarse grid within ``mask`` and interpolated.
    """
    n = len(idx)
    lit = np.zeros(n, np.float32)
    if stride <= 1:
        rows = np.flatnonzero(facing)
        lit[rows] = _unoccluded(scene, *segments(rows))
        return lit
    h, w = mask.shape
    index = np.full(h * w, -1, np.int64)
    index[idx] = np.arange(n)
    coarse = index.reshape(h, w)[::stride, ::stride]
    sampled = (coarse >= 0) & facing[np.maximum(coarse, 0)]
    value = np.zeros(coarse.shape, np.float32)
    value[sampled] = _unoccluded(scene, *segments(coarse[sampled]))
    # Normalised interpolation: average only over the sampled neighbours.
    weight = cv2.resize(sampled.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    total = cv2.resize(value, (w, h), interpolation=cv2.INTER_LINEAR)
    weight, total = weight.reshape(-1)[idx], total.reshape(-1)[idx]
    known = weight > 1e-3
    lit[known] = total[known] / weight[known]
    alone = np.flatnonzero(~known & facing)
    lit[alone] = _unoccluded(scene, *segments(alone))
    lit[~facing] = 0.0
    return lit


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("nc,nc->n", a, b)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


_LUT_SIZE = 4096
_TO_LINEAR = ((np.arange(256, dtype=np.float64) / 255.0) ** GAMMA).astype(np.float32)
_TO_SRGB = np.round(255.0 * np.linspace(0.0, 1.0, _LUT_SIZE) ** (1.0 / GAMMA)).astype(np.uint8)


def _albedo(
    obj: SceneObject, corners: np.ndarray, faces: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """(n, 3) float32 sRGB albedo in [0, 255] at hits with barycentric ``weights`` (n, 3)."""
    mesh = obj.mesh
    if obj.texture is not None and (
        mesh.texture_uv is not None or mesh.texture_uv_face is not None
    ):
        if mesh.texture_uv_face is not None:
            uv_face = mesh.texture_uv_face.astype(np.float32).reshape(-1, 3, 2)
            uv_corners = np.take(uv_face, faces, axis=0)
        else:
            uv_corners = np.take(mesh.texture_uv.astype(np.float32), corners, axis=0)
        uv = np.einsum("nk,nkc->nc", weights, uv_corners)
        return _sample_bilinear(obj.texture, uv)
    if mesh.colors is not None:
        return np.einsum("nk,nkc->nc", weights, mesh.colors[corners].astype(np.float32))
    return np.broadcast_to(_DEFAULT_ALBEDO.astype(np.float32), (len(corners), 3))


def _sample_bilinear(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Texture (h, w, 3) at uv (n, 2) with v = 0 at the bottom row (the PLY/OpenGL convention),
    repeating outside [0, 1]; bilinear between texel centres."""
    h, w = texture.shape[:2]
    n = len(uv)
    cols = 1024  # cv2.remap maps must be < 32767 on each side: lay the samples out in rows
    maps = np.zeros((2, -(-n // cols) * cols), np.float32)
    maps[0, :n] = np.mod(uv[:, 0], 1.0) * w - 0.5
    maps[1, :n] = (1.0 - np.mod(uv[:, 1], 1.0)) * h - 0.5
    map_x, map_y = maps.reshape(2, -1, cols)
    sampled = cv2.remap(texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return sampled.reshape(-1, 3)[:n].astype(np.float32)


def _unoccluded(
    scene: o3d.t.geometry.RaycastingScene, origins: np.ndarray, to_light: np.ndarray
) -> np.ndarray:
    """(n,) float32 1 where the segment origin → origin + to_light is free, else 0."""
    rays = np.concatenate([origins, to_light], axis=-1).astype(np.float32, copy=False)
    blocked = scene.test_occlusions(o3d.core.Tensor(rays), tnear=0.0, tfar=1.0, nthreads=1)
    return 1.0 - blocked.numpy().astype(np.float32)
