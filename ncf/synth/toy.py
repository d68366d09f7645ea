"""A tiny but complete BOP dataset made from two procedural objects, for the demo and tests.

Two objects with known symmetries — a box (three 180° flips) and a cylinder (continuous about z,
plus a flip) — in a few 320×240 views, rendered with one light over a checkerboard. Every file
a BOP test split has is written: models and models_eval with models_info, camera.json,
scene_camera / scene_gt / scene_gt_info, rgb, depth, mask, mask_visib and
test_targets_bop19.json. The synthetic-data generator (``ncf synth``) is the real thing;
this is the smallest dataset that exercises the whole format.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d

from ncf import bop
from ncf.bop import images
from ncf.bop.ply import write_ply
from ncf.bop.records import TARGET_MIN_VISIB_FRACT
from ncf.geometry.mesh import Mesh, bounding_box, diameter
from ncf.geometry.transforms import random_rotation
from ncf.render.raycast import Light, SceneObject, render
from ncf.render.visibility import instance_visibility

TOY_K = np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
TOY_SIZE = (320, 240)  # width, height
TOY_DEPTH_SCALE = 0.1  # mm per stored unit
_COLORS = {1: (200, 60, 40), 2: (40, 110, 200)}


def toy_objects() -> dict[int, tuple[Mesh, bop.ModelInfo]]:
    """{obj_id: (mesh, model info)}: 1 = box 60×40×30 mm, 2 = cylinder r 20 mm × h 60 mm."""
    box = o3d.geometry.TriangleMesh.create_box(60.0, 40.0, 30.0).subdivide_midpoint(2)
    box.translate(-box.get_axis_aligned_bounding_box().get_center())
    cyl = o3d.geometry.TriangleMesh.create_cylinder(
        radius=20.0, height=60.0, resolution=48, split=6
    )
    flips = [np.diag(d) for d in ((1, -1, -1, 1), (-1, 1, -1, 1), (-1, -1, 1, 1))]
    out = {}
    for obj_id, (o3d_mesh, discrete, continuous) in {
        1: (box, flips, ()),
        2: (cyl, flips[:1], (bop.ContinuousSymmetry(np.array([0.0, 0, 1]), np.zeros(3)),)),
    }.items():
        o3d_mesh.compute_vertex_normals()
        vertices = np.asarray(o3d_mesh.vertices, np.float64)
        mesh = Mesh(
            vertices=vertices,
            faces=np.asarray(o3d_mesh.triangles, np.int64),
            normals=np.asarray(o3d_mesh.vertex_normals, np.float64),
            colors=np.tile(np.array(_COLORS[obj_id], np.uint8), (len(vertices), 1)),
        )
        lo, size = bounding_box(vertices)
        info = bop.ModelInfo(diameter(vertices), lo, size, np.asarray(discrete), continuous)
        out[obj_id] = (mesh, info)
    return out


def write_toy_dataset(root: str | Path, num_images: int = 3, seed: int = 0) -> Path:
    """Writes the toy dataset to ``root`` (created) and returns it; the split is ``test``."""
    root = Path(root)
    rng = np.random.default_rng(seed)
    objects = toy_objects()
    for folder in ("models", "models_eval"):
        for obj_id, (mesh, _) in objects.items():
            write_ply(root / folder / bop.model_filename(obj_id), mesh)
        bop.save_models_info(
            root / folder / "models_info.json", {i: o[1] for i, o in objects.items()}
        )
    width, height = TOY_SIZE
    bop.save_sensor_camera(root / "camera.json", bop.SensorCamera(TOY_K, width, height, 1.0))

    scene_dir = root / "test" / f"{1:06d}"
    cameras, gts, infos, targets = {}, {}, {}, []
    for im_id in range(num_images):
        poses = _toy_poses(rng)
        scene = [SceneObject(objects[obj_id][0], R, t) for obj_id, (R, t) in poses.items()]
        view = render(scene, TOY_K, width, height, [_LIGHT], ambient=0.3, background=_checkers())
        depth = np.round(view.depth / TOY_DEPTH_SCALE) * TOY_DEPTH_SCALE  # what the PNG stores
        images.write_rgb(scene_dir / "rgb" / f"{im_id:06d}.png", view.rgb)
        images.write_depth(scene_dir / "depth" / f"{im_id:06d}.png", depth, TOY_DEPTH_SCALE)
        cameras[im_id] = bop.CameraInfo(TOY_K, TOY_DEPTH_SCALE)
        gts[im_id], infos[im_id] = [], []
        for gt_id, (obj_id, pose) in enumerate(poses.items()):
            vis = instance_visibility(objects[obj_id][0], pose, TOY_K, width, height, depth)
            name = bop.mask_filename(im_id, gt_id)
            images.write_mask(scene_dir / "mask" / name, vis.mask)
            images.write_mask(scene_dir / "mask_visib" / name, vis.mask_visib)
            gts[im_id].append(bop.GroundTruth(obj_id, *pose))
            infos[im_id].append(vis.info)
            if vis.info.visib_fract >= TARGET_MIN_VISIB_FRACT:
                targets.append(bop.Target(1, im_id, obj_id, 1))
    bop.save_scene_camera(scene_dir / "scene_camera.json", cameras)
    bop.save_scene_gt(scene_dir / "scene_gt.json", gts)
    bop.save_scene_gt_info(scene_dir / "scene_gt_info.json", infos)
    bop.save_targets(root / "test_targets_bop19.json", targets)
    return root


def _toy_poses(rng: np.random.Generator) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """The box farther away, the cylinder in front of it and shifted so it partly occludes it."""
    z = rng.uniform(380.0, 450.0)
    box_t = np.array([rng.uniform(-25, 25), rng.uniform(-15, 15), z])
    shift = rng.uniform(25.0, 50.0) * rng.choice([-1.0, 1.0])
    cyl_t = box_t + np.array([shift, rng.uniform(-10, 10), -rng.uniform(60.0, 120.0)])
    return {1: (random_rotation(rng), box_t), 2: (random_rotation(rng), cyl_t)}


_LIGHT = Light(position=np.array([200.0, -300.0, 0.0]), intensity=0.9)


def _checkers() -> np.ndarray:
    h, w = TOY_SIZE[1], TOY_SIZE[0]
    yy, xx = np.mgrid[0:h, 0:w]
    board = np.where((xx // 20 + yy // 20) % 2 == 0, 170, 90).astype(np.uint8)
    return np.repeat(board[..., None], 3, axis=-1)
