"""The tabletop composition: scenes built like the photographs of BOP's real test sets.

Objects are set down on a textured table in stable resting poses (:mod:`ncf.geometry.resting`;
a share of the dataset models stand upright as modelled, since BOP model frames are z-up),
packed into a cluster where many touch their neighbours, among dense clutter: the dataset's
other models and procedural shapes of desk-object sizes, some set down between a target and the
camera. The camera looks at the cluster from a distance, elevation above the table and roll
drawn from ranges that can be measured on the target dataset's annotations
(:mod:`ncf.synth.statistics`). The lights are above the table, of varied number, colour
temperature and intensity; the materials vary in specular strength, shininess and albedo; the
camera adds exposure, white balance, defocus and motion blur, noise and JPEG compression
(:func:`ncf.synth.sensor.camera_effects`). Shadows of the objects fall on the table and on each
other. Every choice comes from the generator passed in.

Units: mm, angles in degrees where a name says so. The table frame has z up and the table at
z = 0.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ncf.config.bounds import POSITIVE, SHARE, Bounds, bounded
from ncf.geometry.mesh import Mesh
from ncf.geometry.polygon import convex_hull_2d, overlap
from ncf.geometry.resting import cached_resting_poses
from ncf.geometry.transforms import axis_angle_to_matrix
from ncf.render.raycast import Light, SceneObject, render
from ncf.synth.config import SynthConfig
from ncf.synth.scene import Placed, Table, View, camera_for_view, table_object
from ncf.synth.sensor import camera_effects
from ncf.synth.textures import PhotoPool, background

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TabletopConfig:
    """The knobs of the tabletop composition (``ncf synth --composition tabletop``).

    The defaults cover desk scenes seen by a hand-held camera at arm's length; the LM-O recipe
    narrows them to what LM-O's test annotations show.
    """

    distance_mm: tuple[float, float] = bounded((600.0, 1300.0), POSITIVE)
    """Camera distance to the point it looks at on the cluster, mm."""
    elevation_deg: tuple[float, float] = bounded((10.0, 80.0), Bounds(high=90.0))
    """Camera elevation above the table plane, degrees (90 = looking straight down)."""
    roll_deg: float = bounded(45.0, Bounds(high=180.0))
    """Largest camera roll either way about its optical axis, degrees."""
    targets: tuple[int, int] = (3, 8)
    """Target instances per image (at most one per model)."""
    clutter: tuple[int, int] = (6, 14)
    """Distractors per image: the dataset's other models (annotated) and procedural shapes."""
    clutter_size_mm: tuple[float, float] = bounded((40.0, 260.0), POSITIVE)
    """Largest extent of a procedural distractor, mm."""
    cluster_radius_mm: tuple[float, float] = (150.0, 400.0)
    """Radius of the disc of the table that the objects are set down in, mm, at most what the
    image frames."""
    touching_share: float = bounded(0.5, SHARE)
    """Share of objects set down against one already there (the rest anywhere in the disc)."""
    occluder_share: float = bounded(0.35, SHARE)
    """Share of distractors set down between a target and the camera."""
    upright_share: float = bounded(0.5, SHARE)
    """Share of dataset models standing as modelled (z up); the rest land on a stable face."""
    albedo_jitter: float = bounded(0.15, SHARE)
    """Per-channel gain of an object's colours is 1 ± this at most."""
    color_temperature_k: tuple[float, float] = bounded((2700.0, 7500.0), Bounds(1000.0, 15000.0))
    """Colour temperature of the lights, kelvin."""


@dataclass(frozen=True)
class TableCamera:
    """Where the camera is, in the table frame: ``eye`` (3,) mm looks at ``aim`` (3,) mm;
    cam_R_table (3, 3) and cam_t_table (3,) map table coordinates into the camera's; the objects
    go into the disc of ``radius`` about the table's origin."""

    cam_R_table: np.ndarray
    cam_t_table: np.ndarray
    eye: np.ndarray
    aim: np.ndarray
    radius: float
    """Radius of the disc of the table that the objects are set down in, mm."""


@dataclass(frozen=True)
class _Item:
    """One object waiting to be set down: ``obj_id`` None for a procedural distractor;
    ``shape`` is the mesh it was scaled from (the same resting poses, computed once)."""

    obj_id: int | None
    mesh: Mesh
    texture: np.ndarray | None
    shape: Mesh
    target: bool = False


def compose_view(
    rng: np.random.Generator,
    config: SynthConfig,
    tabletop: TabletopConfig,
    models: dict[int, tuple[Mesh, float, np.ndarray | None]],
    target_ids: list[int],
    pool: list[Mesh],
    photos: PhotoPool | None,
) -> View:
    """One tabletop image with its depth and the placed dataset models.

    Args:
        config: image size, intrinsics, light count, noise, photo share and sampling of the
            renderer (its scatter-only fields are not used).
        models: {obj_id: (mesh, radius mm, texture or None)} of every dataset model.
        target_ids: the obj_ids that may be targets.
        pool: procedural distractor meshes (rescaled here to ``clutter_size_mm``).
    """
    K = camera_for_view(rng, config)
    camera = table_camera(rng, tabletop, K, config.width, config.height)
    radius = camera.radius
    R_cw, t_cw = camera.cam_R_table, camera.cam_t_table
    items = _choose_items(rng, tabletop, models, target_ids, pool)
    resting = _set_down(rng, tabletop, items, radius, camera.eye)
    placed = []
    for item, (R, t) in resting:
        colors, texture = _albedo(rng, tabletop, item)
        mesh = item.mesh if colors is None else dataclasses.replace(item.mesh, colors=colors)
        obj = SceneObject(
            mesh, R_cw @ R, R_cw @ t + t_cw, texture,
            specular=rng.uniform(0.0, 0.6), shininess=rng.uniform(5.0, 120.0),
        )  # fmt: skip
        placed.append(
            Placed(item.obj_id, obj, float(np.linalg.norm(item.mesh.vertices, axis=1).max()))
        )
    annotated = [p for p in placed if p.obj_id is not None]
    objects = [p.scene_object for p in annotated] + [
        p.scene_object for p in placed if p.obj_id is None
    ]
    table = Table(t_cw, R_cw @ _UP)
    floor = table_object(rng, config, table, photos)
    result = render(
        objects, K, config.width, config.height, _lights(rng, config, tabletop, radius, R_cw, t_cw),
        ambient=rng.uniform(0.05, 0.35) * _tint(rng, tabletop) ** 0.5,
        supersample=config.supersample, shadow_stride=config.shadow_stride, floor=floor,
    )  # fmt: skip
    rgb = result.rgb
    empty = result.instance < 0
    if empty.any():  # the table ends or the camera looks over it: a wall behind
        rgb[empty] = background(rng, config.height, config.width, photos, config.photo_share)[empty]
    rgb = camera_effects(rng, config, rgb)
    return View(
        rgb=rgb, depth=result.depth, K=K, annotated=annotated, instance=result.instance,
        table=table,
    )  # fmt: skip


def table_camera(
    rng: np.random.Generator, tabletop: TabletopConfig, K: np.ndarray, width: int, height: int
) -> TableCamera:
    """A camera at a random azimuth, at the distance, elevation and roll of the config, looking
    at a point of a cluster whose radius is drawn from the config but cut (by steps of 10 %) to
    what the image frames: the disc's rim projects within the image, as a photographer frames
    the objects on a desk."""
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    elevation = math.radians(rng.uniform(*tabletop.elevation_deg))
    distance = rng.uniform(*tabletop.distance_mm)
    roll = axis_angle_to_matrix(
        np.array([0.0, 0.0, 1.0]), math.radians(rng.uniform(-tabletop.roll_deg, tabletop.roll_deg))
    )
    radius = rng.uniform(*tabletop.cluster_radius_mm)
    offset, lift = _in_disc(rng, 0.25), rng.uniform(0.0, 60.0)
    direction = np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
         math.sin(elevation)]
    )  # fmt: skip
    right = np.cross(-direction, _UP)
    if np.linalg.norm(right) < 1e-6:  # straight down: any right will do
        right = np.array([math.cos(azimuth + math.pi / 2), math.sin(azimuth + math.pi / 2), 0.0])
    right /= np.linalg.norm(right)
    R = roll @ np.stack([right, np.cross(-direction, right), -direction])  # rows: camera axes
    circle = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
    rim = np.stack([np.cos(circle), np.sin(circle), np.zeros_like(circle)], axis=1)
    for _ in range(30):
        aim = np.array([*(offset * radius), lift])
        eye = aim + distance * direction
        t = -R @ eye
        if _frames(K @ (rim * radius @ R.T + t).T, width, height):
            break
        radius *= 0.9
    return TableCamera(R, t, eye, aim, radius)


def _frames(points: np.ndarray, width: int, height: int) -> bool:
    """Whether homogeneous image points (3, N) lie in front of the camera and within the image."""
    u, v, w = points
    return bool(
        (w > 0).all() and (u >= 0).all() and (u <= width * w).all() and (v >= 0).all()
        and (v <= height * w).all()
    )  # fmt: skip


def _in_disc(rng: np.random.Generator, radius: float) -> np.ndarray:
    """(2,) a point uniform in the disc of ``radius`` about the origin."""
    r, angle = radius * math.sqrt(rng.random()), rng.uniform(0.0, 2.0 * math.pi)
    return np.array([r * math.cos(angle), r * math.sin(angle)])


def _choose_items(
    rng: np.random.Generator,
    tabletop: TabletopConfig,
    models: dict[int, tuple[Mesh, float, np.ndarray | None]],
    target_ids: list[int],
    pool: list[Mesh],
) -> list[_Item]:
    """The targets first (they get the free table), then the clutter in random order."""
    count = rng.integers(tabletop.targets[0], tabletop.targets[1] + 1)
    targets = rng.choice(target_ids, size=min(count, len(target_ids)), replace=False)
    items = [
        _Item(int(i), models[int(i)][0], models[int(i)][2], models[int(i)][0], target=True)
        for i in targets
    ]
    others = [i for i in models if i not in {item.obj_id for item in items}]
    for _ in range(rng.integers(tabletop.clutter[0], tabletop.clutter[1] + 1)):
        pick = rng.integers(len(others) + len(pool)) if others or pool else None
        if pick is None:
            break
        if pick < len(others):
            obj_id = others.pop(pick)  # each dataset model at most once per image
            items.append(_Item(obj_id, models[obj_id][0], models[obj_id][2], models[obj_id][0]))
        else:
            shape = pool[pick - len(others)]
            items.append(_Item(None, _resized(rng, shape, tabletop), None, shape))
    return items


def _resized(rng: np.random.Generator, mesh: Mesh, tabletop: TabletopConfig) -> Mesh:
    extent = float(np.ptp(mesh.vertices, axis=0).max())
    scale = rng.uniform(*tabletop.clutter_size_mm) / max(extent, 1e-9)
    return dataclasses.replace(mesh, vertices=mesh.vertices * scale)


def _set_down(
    rng: np.random.Generator,
    tabletop: TabletopConfig,
    items: list[_Item],
    radius: float,
    eye: np.ndarray,
) -> list[tuple[_Item, tuple[np.ndarray, np.ndarray]]]:
    """table_R_obj, table_t_obj of each item that found room: resting on z = 0, its footprint
    (the convex hull of its vertices seen from above) overlapping no other."""
    footprints: list[np.ndarray] = []
    centres: list[np.ndarray] = []
    out = []
    for item in items:
        if item.obj_id is not None and rng.random() < tabletop.upright_share:
            R = axis_angle_to_matrix(_UP, rng.uniform(0.0, 2.0 * math.pi))
        else:
            R = cached_resting_poses(item.shape).sample(rng)
        posed = item.mesh.vertices @ R.T
        foot = convex_hull_2d(posed[:, :2])
        reach = float(np.linalg.norm(foot, axis=1).max())
        occluding = not item.target and rng.random() < tabletop.occluder_share
        for _ in range(40):
            xy = _position(rng, tabletop, radius, reach, centres, out, occluding, eye)
            candidate = foot + xy
            near = [
                f for f, c in zip(footprints, centres, strict=True)
                if np.linalg.norm(c[:2] - xy) < reach + c[2]
            ]  # fmt: skip
            if not any(overlap(candidate, f, clearance=0.5) for f in near):
                t = np.array([xy[0], xy[1], -posed[:, 2].min()])
                footprints.append(candidate)
                centres.append(np.array([xy[0], xy[1], reach]))
                out.append((item, (R, t)))
                break
    return out


def _position(
    rng: np.random.Generator,
    tabletop: TabletopConfig,
    radius: float,
    reach: float,
    centres: list[np.ndarray],
    placed: list,
    occluding: bool,
    eye: np.ndarray,
) -> np.ndarray:
    """(2,) where to try to set an object of footprint radius ``reach`` down: in front of a
    target as seen from the eye, against a placed object, or anywhere in the cluster's disc."""
    target_at = [c for c, (item, _) in zip(centres, placed, strict=True) if item.target]
    if occluding and target_at:
        c = target_at[rng.integers(len(target_at))]
        toward = eye[:2] - c[:2]
        toward /= max(np.linalg.norm(toward), 1e-9)
        side = np.array([-toward[1], toward[0]])
        gap = c[2] + reach
        return c[:2] + toward * gap * rng.uniform(0.7, 1.6) + side * gap * rng.uniform(-0.6, 0.6)
    if centres and rng.random() < tabletop.touching_share:
        c = centres[rng.integers(len(centres))]
        angle = rng.uniform(0.0, 2.0 * math.pi)
        return c[:2] + (c[2] + reach) * rng.uniform(0.45, 1.0) * np.array(
            [math.cos(angle), math.sin(angle)]
        )
    return _in_disc(rng, radius)


def _albedo(
    rng: np.random.Generator, tabletop: TabletopConfig, item: _Item
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The item's vertex colours and texture with one random gain per channel applied."""
    gain = 1.0 + rng.uniform(-tabletop.albedo_jitter, tabletop.albedo_jitter, 3)
    colors = item.mesh.colors
    if colors is not None:
        colors = np.clip(colors * gain + 0.5, 0, 255).astype(np.uint8)
    texture = item.texture
    if texture is not None:
        texture = np.clip(texture * gain + 0.5, 0, 255).astype(np.uint8)
    return colors, texture


def _tint(rng: np.random.Generator, tabletop: TabletopConfig) -> np.ndarray:
    """(3,) an RGB colour of a light of random colour temperature, brightest channel 1."""
    return kelvin_to_rgb(rng.uniform(*tabletop.color_temperature_k))


def kelvin_to_rgb(kelvin: float) -> np.ndarray:
    """(3,) the linear RGB colour of a black body at ``kelvin`` (1000–15000 K), normalised to a
    largest channel of 1: Tanner Helland's fit of Mitchell Charity's black-body table, made
    linear (the fit is of sRGB values)."""
    t = float(np.clip(kelvin, 1000.0, 15000.0)) / 100.0
    red = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    green = (
        99.4708025861 * math.log(t) - 161.1195681661
        if t <= 66
        else (288.1221695283 * (t - 60) ** -0.0755148492)
    )
    blue = (
        255.0
        if t >= 66
        else (0.0 if t <= 19 else 138.5177312231 * math.log(t - 10) - 305.0447927307)
    )
    srgb = np.clip(np.array([red, green, blue]) / 255.0, 0.0, 1.0)
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return linear / linear.max()


def _lights(
    rng: np.random.Generator,
    config: SynthConfig,
    tabletop: TabletopConfig,
    radius: float,
    R_cw: np.ndarray,
    t_cw: np.ndarray,
) -> list[Light]:
    """Point lights above the table (ceiling lamps, a desk lamp) and now and then a directional
    one (a window), in the camera frame."""
    lights = []
    count = rng.integers(config.lights[0], config.lights[1] + 1)
    for share in rng.dirichlet(np.ones(count)) * rng.uniform(0.6, 1.6):
        tint = _tint(rng, tabletop)
        if rng.random() < 0.75:
            where = np.array([*_in_disc(rng, radius + 1500.0), rng.uniform(400.0, 2500.0)])
            lights.append(Light(position=R_cw @ where + t_cw, color=tint, intensity=share))
        else:
            travel = np.array([*_in_disc(rng, 1.0), -rng.uniform(0.3, 1.0)])
            travel /= np.linalg.norm(travel)
            lights.append(Light(direction=R_cw @ travel, color=tint, intensity=share))
    return lights
