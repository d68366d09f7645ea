"""The scatter composition (``ncf synth``'s default): where the objects, distractors, lights and
camera are, and one image of them; the types every composition shares (:class:`View`,
:class:`Table`). The tabletop composition is :mod:`ncf.synth.tabletop`.

A view holds one or more target objects (dataset models) at poses drawn in a depth range, with a
rotation uniform on SO(3) or from azimuth/elevation ranges; some partly out of view. Distractors
(the dataset's other models and procedural shapes with random colours and textures) are placed
so that a controlled share of the targets is occluded, from slightly to heavily. Behind them is
a procedural texture or photo crop, or a textured table that the objects rest on and that
receives their shadows. Lights
(1–3, point or directional, random colour and intensity), camera intrinsics (fixed or jittered),
sensor noise and blur are random. Every random choice comes from the generator passed in, so one
seed per image makes the image reproducible on any worker.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np
import open3d as o3d

from ncf.geometry.mesh import Mesh
from ncf.geometry.transforms import axis_angle_to_matrix, random_rotation
from ncf.render.raycast import Light, Render, SceneObject, floor_square, render
from ncf.synth.config import SynthConfig, scaled_K
from ncf.synth.sensor import sensor
from ncf.synth.textures import PhotoPool, background, procedural, random_color


@dataclass(frozen=True)
class Placed:
    """One object in a view: its mesh, pose and appearance; ``obj_id`` is None for a
    procedural distractor (not annotated)."""

    obj_id: int | None
    scene_object: SceneObject
    radius: float


@dataclass(frozen=True)
class View:
    """A generated image and the ground truth of its annotated objects.

    Attributes:
        rgb: (H, W, 3) uint8 after noise and blur.
        depth: (H, W) float32 mm of everything in the scene (0 = background at infinity).
        K: (3, 3) intrinsics of this image.
        annotated: the placed dataset models, in the order of scene_gt.
        instance: (H, W) int32 index into the view's objects (annotated first), −1 background.
        table: the plane the objects stand on, camera frame, for the tabletop composition.
    """

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    annotated: list[Placed]
    instance: np.ndarray
    table: Table | None = None


def distractor_pool(rng: np.random.Generator, count: int = 12) -> list[Mesh]:
    """Procedural distractor meshes (boxes, spheres, cylinders, cones, tori) with random vertex-
    colour textures, 20–140 mm; reuse them across the views of a scene."""
    pool = []
    for _ in range(count):
        kind = rng.integers(5)
        size = rng.uniform(20.0, 140.0)
        if kind == 0:
            mesh = o3d.geometry.TriangleMesh.create_box(*(size * rng.uniform(0.3, 1.0, 3)))
            mesh = mesh.subdivide_midpoint(3)
        elif kind == 1:
            mesh = o3d.geometry.TriangleMesh.create_sphere(size / 2, resolution=24)
        elif kind == 2:
            mesh = o3d.geometry.TriangleMesh.create_cylinder(
                size * rng.uniform(0.1, 0.4), size, resolution=32, split=8
            )
        elif kind == 3:
            mesh = o3d.geometry.TriangleMesh.create_cone(size * rng.uniform(0.2, 0.5), size, 32, 8)
        else:
            mesh = o3d.geometry.TriangleMesh.create_torus(
                size / 2, size * rng.uniform(0.08, 0.2), radial_resolution=32, tubular_resolution=16
            )
        vertices = np.asarray(mesh.vertices, np.float64)
        vertices -= (vertices.min(0) + vertices.max(0)) / 2
        pool.append(
            Mesh(
                vertices,
                np.asarray(mesh.triangles, np.int64),
                colors=_vertex_texture(rng, vertices),
            )
        )
    return pool


def _vertex_texture(rng: np.random.Generator, vertices: np.ndarray) -> np.ndarray:
    """(M, 3) uint8: a random colour pattern (flat, stripes or noise) evaluated at the vertices."""
    a, b = random_color(rng), random_color(rng)
    kind = rng.integers(3)
    if kind == 0:
        mix = np.zeros(len(vertices))
    elif kind == 1:
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        mix = (np.sin(vertices @ direction * 2 * np.pi / rng.uniform(8, 40)) > 0).astype(float)
    else:
        k = rng.normal(size=(4, 3)) * (2 * np.pi / rng.uniform(15, 60))
        mix = 0.5 + 0.5 * np.sin(vertices @ k.T + rng.uniform(0, 6.3, 4)).mean(1) * 1.4
    colors = a * (1 - np.clip(mix, 0, 1)[:, None]) + b * np.clip(mix, 0, 1)[:, None]
    return np.clip(np.round(colors), 0, 255).astype(np.uint8)


def _rotation(rng: np.random.Generator, config: SynthConfig, t: np.ndarray) -> np.ndarray:
    """cam_R_obj: uniform on SO(3), or the object seen from a random azimuth/elevation."""
    if config.azimuth_range is None or config.elevation_range is None:
        return random_rotation(rng)
    az = rng.uniform(*config.azimuth_range)
    el = rng.uniform(*config.elevation_range)
    eye = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    forward = -eye  # camera z axis in the object frame: from the eye towards the origin
    up = np.array([0.0, 0.0, 1.0])
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-6:  # looking straight down or up
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    R_view = np.stack([right, down, forward])  # rows: camera axes in the object frame
    R_roll = axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), rng.uniform(-math.pi, math.pi))
    # Turn the optical axis onto the ray through the object's centre.
    ray = t / np.linalg.norm(t)
    axis = np.cross([0.0, 0.0, 1.0], ray)
    angle = math.atan2(np.linalg.norm(axis), ray[2])
    R_align = axis_angle_to_matrix(axis, angle) if np.linalg.norm(axis) > 1e-9 else np.eye(3)
    return R_align @ R_roll @ R_view


def _target_translation(
    rng: np.random.Generator, config: SynthConfig, K: np.ndarray, radius: float
) -> np.ndarray:
    z = rng.uniform(*config.depth_range)
    w, h = config.width, config.height
    if rng.random() < config.partial_view_share:
        r_px = K[0, 0] * radius / z  # put the centre within a radius of a random border
        side = rng.integers(4)
        offset = rng.uniform(-0.6, 0.3) * r_px
        u, v = rng.uniform(0, w), rng.uniform(0, h)
        u, v = [(offset, v), (w - offset, v), (u, offset), (u, h - offset)][side]
    else:
        margin = 0.1
        u, v = rng.uniform(margin * w, (1 - margin) * w), rng.uniform(margin * h, (1 - margin) * h)
    return z * (np.linalg.inv(K) @ np.array([u, v, 1.0]))


def _free(t: np.ndarray, radius: float, placed: list[Placed]) -> bool:
    return all(np.linalg.norm(t - p.scene_object.cam_t_obj) > radius + p.radius for p in placed)


def _appearance(rng: np.random.Generator) -> dict:
    return {"specular": rng.uniform(0.0, 0.5), "shininess": rng.uniform(5.0, 80.0)}


def place_objects(
    rng: np.random.Generator,
    config: SynthConfig,
    K: np.ndarray,
    models: dict[int, tuple[Mesh, float, np.ndarray | None]],
    target_ids: list[int],
    pool: list[Mesh],
    table: Table | None = None,
) -> list[Placed]:
    """Targets first, then distractors: occluders in front of a share of the targets, the rest
    anywhere in the frustum. Bounding spheres never intersect. With a ``table``, targets and the
    other distractors rest on it and nothing sinks into it.

    Args:
        models: {obj_id: (mesh, radius mm, texture or None)} of every dataset model.
        target_ids: the obj_ids that may be targets.
        pool: procedural distractor meshes.
    """
    placed: list[Placed] = []
    count = rng.integers(config.targets_per_image[0], config.targets_per_image[1] + 1)
    chosen = rng.choice(target_ids, size=min(count, len(target_ids)), replace=False)
    for obj_id in chosen:
        mesh, radius, texture = models[int(obj_id)]
        for _ in range(30):
            t = _target_translation(rng, config, K, radius)
            R = _rotation(rng, config, t)
            t = _snap(table, mesh, R, t, rest=True)
            if _in_view(t, K, config) and _free(t, radius, placed):
                obj = SceneObject(mesh, R, t, texture, **_appearance(rng))
                placed.append(Placed(int(obj_id), obj, radius))
                break
    targets = list(placed)
    others = [i for i in models if i not in {p.obj_id for p in placed}]
    candidates: list[tuple[int | None, Mesh, float, np.ndarray | None]] = [
        (i, models[i][0], models[i][1], models[i][2]) for i in others
    ] + [(None, m, float(np.linalg.norm(m.vertices, axis=1).max()), None) for m in pool]
    count = rng.integers(config.distractors_per_image[0], config.distractors_per_image[1] + 1)
    for _ in range(count):
        obj_id, mesh, radius, texture = candidates[rng.integers(len(candidates))]
        if obj_id is not None and any(p.obj_id == obj_id for p in placed):
            continue  # each dataset model at most once per view
        occluding = targets and rng.random() < config.occluded_share
        for _ in range(30):
            R = random_rotation(rng)
            if occluding:
                t = _occluder_translation(rng, targets[rng.integers(len(targets))], radius)
            else:
                t = _target_translation(rng, config, K, radius)
            t = _snap(table, mesh, R, t, rest=not occluding)
            if t[2] > radius + 50.0 and _free(t, radius, placed):
                obj = SceneObject(mesh, R, t, texture, **_appearance(rng))
                placed.append(Placed(obj_id, obj, radius))
                break
    return placed


def _occluder_translation(rng: np.random.Generator, target: Placed, radius: float) -> np.ndarray:
    """A position between the camera and ``target``, shifted sideways by 0–1.3 × the sum of the
    radii (as seen from the camera): from heavy to slight occlusion."""
    t = target.scene_object.cam_t_obj
    ray = t / np.linalg.norm(t)
    gap = target.radius + radius
    depth = np.linalg.norm(t) - gap - rng.uniform(10.0, 250.0)
    side = np.cross(ray, rng.normal(size=3))
    side /= np.linalg.norm(side)
    shift = rng.uniform(0.0, 1.3) * gap * depth / np.linalg.norm(t)
    return ray * depth + side * shift


def _lights(rng: np.random.Generator, config: SynthConfig, centre: np.ndarray) -> list[Light]:
    lights = []
    total = rng.uniform(0.7, 1.4)
    count = rng.integers(config.lights[0], config.lights[1] + 1)
    for share in rng.dirichlet(np.ones(count)) * total:
        tint = np.clip(1.0 + rng.normal(0.0, 0.08, 3), 0.75, 1.0)
        direction = rng.normal(size=3)
        direction[2] = -abs(direction[2]) - 0.3  # from the camera's side of the scene
        direction /= np.linalg.norm(direction)
        if rng.random() < 0.6:
            position = centre + direction * rng.uniform(400.0, 2000.0)
            lights.append(Light(position=position, color=tint, intensity=share))
        else:
            lights.append(Light(direction=-direction, color=tint, intensity=share))
    return lights


@dataclass(frozen=True)
class Table:
    """A supporting plane: the points x with (x − point)·normal = 0; normal faces the camera."""

    point: np.ndarray
    normal: np.ndarray


def sample_table(rng: np.random.Generator, config: SynthConfig) -> Table:
    """A table seen from above: tilted 25°–75° from facing the camera, rolled up to ±20°."""
    tilt = rng.uniform(math.radians(25.0), math.radians(75.0))
    normal = np.array([0.0, -math.sin(tilt), -math.cos(tilt)])  # up in the image, to the camera
    roll = axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), rng.uniform(-0.35, 0.35))
    near, far = config.depth_range
    point = np.array([0.0, 0.0, rng.uniform(near + 0.3 * (far - near), far)])
    return Table(point, roll @ normal)


def _height(table: Table, mesh: Mesh, R: np.ndarray, t: np.ndarray) -> float:
    """Lowest signed distance of the posed mesh above the table, mm."""
    return float(((mesh.vertices @ R.T + t - table.point) @ table.normal).min())


def _snap(table: Table | None, mesh: Mesh, R: np.ndarray, t: np.ndarray, rest: bool) -> np.ndarray:
    """t moved along the table normal so the mesh touches the table (``rest``) or, for objects
    in the air, only so that it does not sink into it."""
    if table is None:
        return t
    height = _height(table, mesh, R, t)
    if rest or height < 0:
        return t - height * table.normal
    return t


def _in_view(t: np.ndarray, K: np.ndarray, config: SynthConfig) -> bool:
    u, v, w = K @ t
    if w <= 0:
        return False
    near, far = config.depth_range
    return (
        -0.1 * config.width < u / w < 1.1 * config.width
        and -0.1 * config.height < v / w < 1.1 * config.height
        and 0.8 * near < t[2] < 1.2 * far
    )


def table_object(
    rng: np.random.Generator, config: SynthConfig, table: Table, photos: PhotoPool | None
) -> SceneObject:
    """The table as a large textured square."""
    half = table.point[2] * 2.0 * max(config.width / config.K[0, 0], config.height / config.K[1, 1])
    half += 1000.0
    axis = np.cross([0.0, 0.0, 1.0], table.normal)
    angle = math.atan2(np.linalg.norm(axis), table.normal[2])
    R = axis_angle_to_matrix(axis, angle) @ axis_angle_to_matrix([0.0, 0, 1], rng.uniform(0, 6.3))
    size = 768
    if photos is not None and photos.paths and rng.random() < config.photo_share:
        texture = photos.crop(rng, size, size)
        tile = rng.uniform(1200.0, 3000.0)  # mm of table per repeat: photos should not repeat
    else:
        # Slightly blurred: there are no mipmaps, and fine patterns would alias far away.
        texture = cv2.GaussianBlur(procedural(rng, size, size), (0, 0), 1.0)
        tile = rng.uniform(400.0, 1200.0)
    square = floor_square(half)
    mesh = dataclasses.replace(square, texture_uv=square.texture_uv * (2.0 * half / tile))
    return SceneObject(
        mesh, R, table.point, texture, specular=rng.uniform(0.0, 0.2), shininess=10.0
    )


def camera_for_view(rng: np.random.Generator, config: SynthConfig) -> np.ndarray:
    K = scaled_K(config).copy()
    if config.jitter_camera:
        focal = rng.uniform(0.9, 1.1)
        K[0, 0] *= focal
        K[1, 1] *= focal  # keeps the aspect ratio
        K[0, 2] += rng.uniform(-0.05, 0.05) * config.width
        K[1, 2] += rng.uniform(-0.05, 0.05) * config.height
    return K


def generate_view(
    rng: np.random.Generator,
    config: SynthConfig,
    models: dict[int, tuple[Mesh, float, np.ndarray | None]],
    target_ids: list[int],
    pool: list[Mesh],
    photos: PhotoPool | None,
) -> View:
    """One synthetic image with its depth and the placed dataset models (see module docstring)."""
    K = camera_for_view(rng, config)
    table = sample_table(rng, config) if rng.random() < config.ground_plane_share else None
    placed = place_objects(rng, config, K, models, target_ids, pool, table)
    annotated = [p for p in placed if p.obj_id is not None]
    objects = [p.scene_object for p in annotated] + [
        p.scene_object for p in placed if p.obj_id is None
    ]
    floor = table_object(rng, config, table, photos) if table is not None else None
    centre = np.mean([p.scene_object.cam_t_obj for p in placed], axis=0) if placed else np.zeros(3)
    # A table usually fills the view: make the background only when some of it shows.
    back = None
    if table is None or config.supersample > 1:
        back = background(rng, config.height, config.width, photos, config.photo_share)
    result: Render = render(
        objects,
        K,
        config.width,
        config.height,
        _lights(rng, config, centre),
        ambient=rng.uniform(0.08, 0.35) * np.clip(1 + rng.normal(0, 0.05, 3), 0.8, 1.2),
        background=back,
        supersample=config.supersample,
        shadow_stride=config.shadow_stride,
        floor=floor,
    )
    rgb = result.rgb
    empty = result.instance < 0
    if back is None and empty.any():
        back = background(rng, config.height, config.width, photos, config.photo_share)
        rgb[empty] = back[empty]
    rgb = sensor(rng, config, rgb)
    return View(rgb=rgb, depth=result.depth, K=K, annotated=annotated, instance=result.instance)
