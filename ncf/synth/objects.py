"""The built-in object set: four procedural, watertight, coloured objects in mm.

| id | name    | shape                                   | symmetry                              |
|----|---------|-----------------------------------------|---------------------------------------|
| 1  | pebble  | lumpy asymmetric blob, painted patches  | none                                  |
| 2  | box     | 80 × 50 × 30 mm box, symmetric print    | discrete: 180° about x, y and z       |
| 3  | can     | r 33 mm × h 120 mm, printed bands       | continuous about z                    |
| 4  | ruler   | thin 160 × 28 × 5 mm plate, asymmetric  | none (the print breaks the box's)     |

Everything is deterministic (fixed seeds). Colours are per-vertex on finely tessellated meshes,
so the prints survive ray casting; each mesh is closed (ray parity and SDFs stay valid).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d

from ncf import bop
from ncf.bop.ply import write_ply
from ncf.geometry.mesh import Mesh, bounding_box, diameter


@dataclass(frozen=True)
class BuiltinObject:
    name: str
    mesh: Mesh
    info: bop.ModelInfo


@functools.cache
def builtin_objects() -> dict[int, BuiltinObject]:
    """{obj_id: BuiltinObject} for ids 1–4 (see the module table); built once per process, so
    treat the arrays as read-only."""
    flips = np.stack([np.diag(d) for d in ((1, -1, -1, 1), (-1, 1, -1, 1), (-1, -1, 1, 1))])
    z_axis = bop.ContinuousSymmetry(np.array([0.0, 0.0, 1.0]), np.zeros(3))
    made = {
        1: ("pebble", _pebble(), np.zeros((0, 4, 4)), ()),
        2: ("box", _box(), flips, ()),
        3: ("can", _can(), np.zeros((0, 4, 4)), (z_axis,)),
        4: ("ruler", _ruler(), np.zeros((0, 4, 4)), ()),
    }
    out = {}
    for obj_id, (name, mesh, discrete, continuous) in made.items():
        lo, size = bounding_box(mesh.vertices)
        info = bop.ModelInfo(diameter(mesh.vertices), lo, size, discrete, continuous)
        out[obj_id] = BuiltinObject(name, mesh, info)
    return out


def write_models(folder: str | Path, meshes: dict[int, Mesh], infos: dict[int, bop.ModelInfo]):
    """Writes ``obj_XXXXXX.ply`` files and ``models_info.json`` into ``folder``."""
    folder = Path(folder)
    for obj_id, mesh in meshes.items():
        write_ply(folder / bop.model_filename(obj_id), mesh)
    bop.save_models_info(folder / "models_info.json", infos)


# ------------------------------------------------------------------------------------ shapes


def _from_open3d(mesh: o3d.geometry.TriangleMesh, colors: np.ndarray, smooth: bool) -> Mesh:
    vertices = np.asarray(mesh.vertices, np.float64)
    centre = (vertices.min(0) + vertices.max(0)) / 2.0  # BOP: origin at the bounding-box centre
    normals = None
    if smooth:
        mesh.compute_vertex_normals()
        normals = np.asarray(mesh.vertex_normals, np.float64)
    return Mesh(
        vertices=vertices - centre,
        faces=np.asarray(mesh.triangles, np.int64),
        normals=normals,
        colors=np.clip(np.round(colors), 0, 255).astype(np.uint8),
    )


def _subdivided_box(size: tuple[float, float, float], iterations: int) -> o3d.geometry.TriangleMesh:
    box = o3d.geometry.TriangleMesh.create_box(*size)
    box = box.subdivide_midpoint(number_of_iterations=iterations)
    return box.translate(-np.asarray(size) / 2.0)


def _smooth_field(pts: np.ndarray, seed: int, scale: float) -> np.ndarray:
    """A smooth pseudo-random scalar field on R³ (sum of random plane waves), in [-1, 1]."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(6, 3))
    k *= (2 * np.pi / scale) / np.linalg.norm(k, axis=1, keepdims=True)
    phase = rng.uniform(0, 2 * np.pi, 6)
    return np.sin(pts @ k.T + phase).mean(1) * np.sqrt(2.0)


def _pebble() -> Mesh:
    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=60)
    d = np.asarray(sphere.vertices)
    rng = np.random.default_rng(11)
    bumps = rng.normal(size=(5, 3))
    bumps /= np.linalg.norm(bumps, axis=1, keepdims=True)
    heights = np.array([0.35, 0.25, 0.2, -0.15, 0.3])
    radius = 1.0 + (heights * np.exp(-((d @ bumps.T - 1.0) ** 2) / 0.08)).sum(1)
    radius += 0.04 * _smooth_field(d, 12, 1.5)
    sphere.vertices = o3d.utility.Vector3dVector(d * radius[:, None] * [34.0, 26.0, 22.0])
    pts = np.asarray(sphere.vertices)
    field = _smooth_field(pts, 13, 40.0)
    palette = np.array([[196, 120, 48], [60, 120, 60], [230, 210, 160]], np.float64)
    band = np.digitize(field, [-0.3, 0.35])
    colors = palette[band]
    colors[np.abs(pts[:, 0] - 8.0) < 2.5] = [150, 30, 30]  # a painted stripe off the centre
    colors *= (1.0 + 0.08 * _smooth_field(pts, 14, 6.0))[:, None]
    return _from_open3d(sphere, colors, smooth=True)


def _box() -> Mesh:
    size = (80.0, 50.0, 30.0)
    box = _subdivided_box(size, iterations=5)
    pts = np.asarray(box.vertices)
    a = np.abs(pts)  # a print symmetric under the three flips
    colors = np.where((np.abs(a[:, 0] - 25) < 6)[:, None], [30, 70, 160], [235, 225, 205])
    colors = np.where(((a[:, 1] < 8) & (a[:, 0] < 18))[:, None], [200, 40, 40], colors)
    colors = colors.astype(np.float64) * (1.0 + 0.04 * _smooth_field(a, 21, 8.0))[:, None]
    return _from_open3d(box, colors, smooth=False)


def _can() -> Mesh:
    can = o3d.geometry.TriangleMesh.create_cylinder(
        radius=33.0, height=120.0, resolution=72, split=60
    )
    pts = np.asarray(can.vertices)
    z = pts[:, 2]
    colors = np.tile([190.0, 190.0, 195.0], (len(pts), 1))  # metal top and bottom
    side = np.abs(np.linalg.norm(pts[:, :2], axis=1) - 33.0) < 1e-6
    label = side & (z > -45) & (z < 40)  # bands depend on z only: rotation-invariant
    colors[label] = [200, 30, 40]
    colors[label & (np.abs(z - 5) < 9)] = [245, 240, 230]
    colors[label & (np.abs(z + 30) < 3)] = [240, 200, 40]
    return _from_open3d(can, colors, smooth=True)


def _ruler() -> Mesh:
    size = (160.0, 28.0, 5.0)
    plate = _subdivided_box(size, iterations=5)  # 5 mm × 0.9 mm cells on the faces
    pts = np.asarray(plate.vertices)
    colors = np.tile([240.0, 205.0, 60.0], (len(pts), 1))
    ticks = (np.mod(pts[:, 0] + 80.0, 20.0) < 5.5) & (pts[:, 1] > 4.0)  # ticks on one edge only
    colors[ticks] = [30, 30, 30]
    colors[(pts[:, 0] < -55) & (np.abs(pts[:, 1] + 3) < 7)] = [40, 80, 170]  # a logo at one end
    colors[pts[:, 2] < -2.4] = [120, 120, 120]  # plain grey back
    return _from_open3d(plate, colors, smooth=False)


def write_builtin_models(out: Path) -> str:
    """Writes the built-in objects as a BOP models folder; returns one line per object."""
    objs = builtin_objects()
    write_models(out, {i: o.mesh for i, o in objs.items()}, {i: o.info for i, o in objs.items()})
    return "\n".join(f"obj {i}: {o.name:7s} diameter {o.info.diameter:6.1f} mm -> {out}"
                     for i, o in objs.items())  # fmt: skip
