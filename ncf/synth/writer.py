"""``ncf synth``: a complete BOP dataset of synthetic images, in parallel, resumable, reproducible.

Layout written (docs/evaluation.md §2): ``models/`` and ``models_eval/`` (uniformly resampled)
with a computed ``models_info.json``, ``camera.json``, and ``SPLIT/SCENE/`` folders of at most
``scene_size`` images with rgb, depth (uint16 PNG × depth_scale), mask/, mask_visib/,
scene_camera.json, scene_gt.json and scene_gt_info.json (calc_gt_info: 3× canvas, δ = 15 mm, on
the depth as stored); test splits also get their BOP'19 targets (``test_targets_bop19.json``;
another test split SPLIT, e.g. ``test5``, gets ``SPLIT_targets_bop19.json``).

Reproducible: image (scene, im) draws from its own generator seeded by (seed, split, scene, im),
so the bytes do not depend on the number of workers. Resumable: a scene is finished when its
scene_gt_info.json (written last, atomically) lists all its images; an interrupted scene is
redone from scratch. The settings are stored in ``synth_config.json`` and a resumed run must use
the same ones.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import shutil
import zlib
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from ncf import bop
from ncf.bop import images
from ncf.bop.files import atomic_path
from ncf.bop.ply import read_ply
from ncf.bop.records import TARGET_MIN_VISIB_FRACT, VISIBILITY_DELTA_MM
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh, bounding_box, diameter, resample_uniform
from ncf.render.visibility import instance_visibility
from ncf.synth.config import scaled_K
from ncf.synth.job import BUILTIN_MODELS, SynthJob, check_settings
from ncf.synth.objects import builtin_objects, write_models
from ncf.synth.scene import distractor_pool, generate_view
from ncf.synth.tabletop import compose_view
from ncf.synth.textures import PhotoPool, default_photo_paths, photo_paths


def load_source_models(models_dir: Path | None) -> tuple[dict[int, Mesh], dict[int, bop.ModelInfo]]:
    """Meshes and model info from a models folder (symmetries from its models_info.json when
    present), or the built-in objects when ``models_dir`` is None. Diameters and boxes are
    recomputed from the vertices.

    Raises:
        DataError: missing or empty folder, a file that is not a triangle mesh.
    """
    if models_dir is None:
        objects = builtin_objects()
        return {i: o.mesh for i, o in objects.items()}, {i: o.info for i, o in objects.items()}
    models_dir = Path(models_dir)
    if not models_dir.is_dir():
        raise DataError(models_dir, None, "models folder not found")
    paths = sorted(models_dir.glob("obj_*.ply"))
    if not paths:
        hint = ""
        if (models_dir / "models").is_dir():  # a dataset root given for its models folder
            hint = f"; did you mean {models_dir / 'models'}?"
        raise DataError(models_dir, None, f"no obj_XXXXXX.ply models in the folder{hint}")
    given = {}
    if (models_dir / "models_info.json").is_file():
        given = bop.load_models_info(models_dir / "models_info.json")
    meshes, infos = {}, {}
    for path in paths:
        try:
            obj_id = int(path.stem.split("_")[1])
        except (IndexError, ValueError):
            raise DataError(path, None, "model files must be named obj_XXXXXX.ply") from None
        mesh = read_ply(path)
        if len(mesh.faces) == 0:
            raise DataError(path, "face", "not a triangle mesh (no faces)")
        lo, size = bounding_box(mesh.vertices)
        old = given.get(obj_id)
        infos[obj_id] = bop.ModelInfo(
            diameter(mesh.vertices),
            lo,
            size,
            old.symmetries_discrete if old else np.zeros((0, 4, 4)),
            old.symmetries_continuous if old else (),
        )
        meshes[obj_id] = mesh
    return meshes, infos


def write_models_folders(out: Path, meshes: dict[int, Mesh], infos: dict[int, bop.ModelInfo]):
    """models/ (as given) and models_eval/ (resampled to diameter/50 spacing), same models_info."""
    meshes = {i: _with_texture_copied(m, out / "models") for i, m in meshes.items()}
    write_models(out / "models", meshes, infos)
    resampled = {i: resample_uniform(m, infos[i].diameter / 50.0) for i, m in meshes.items()}
    write_models(out / "models_eval", resampled, infos)


def _with_texture_copied(mesh: Mesh, folder: Path) -> Mesh:
    """The mesh with its texture image copied into ``folder`` (so the PLY names it relatively)."""
    if mesh.texture_file is None or not Path(mesh.texture_file).is_file():
        return dataclasses.replace(mesh, texture_file=None)
    target = folder / Path(mesh.texture_file).name
    if Path(mesh.texture_file).resolve() != target.resolve():
        with atomic_path(target) as tmp:
            shutil.copyfile(mesh.texture_file, tmp)
    return dataclasses.replace(mesh, texture_file=target)


def synthesize(
    job: SynthJob,
    models_dir: Path | None,
    workers: int = 1,
    progress: Callable[[int], None] = lambda _done: None,
) -> dict[str, int]:
    """Writes (or completes) the dataset of ``job``; returns counts of scenes/images written.

    Args:
        models_dir: a folder of obj_XXXXXX.ply, or None for the built-in objects.
        workers: processes rendering in parallel.
        progress: called with the number of images finished (including resumed ones).
    """
    out = Path(job.out)
    meshes, infos = load_source_models(models_dir)
    if job.obj_ids is not None:
        unknown = sorted(set(job.obj_ids) - set(meshes))
        if unknown:
            raise DataError(models_dir or "builtin", "obj_ids", f"unknown ids {unknown}")
    if job.backgrounds is not None:
        photo_paths(job.backgrounds)  # fail early on a bad folder
    check_settings(out, job, BUILTIN_MODELS if models_dir is None else str(models_dir))
    write_models_folders(out, meshes, infos)
    cfg = job.config
    bop.save_sensor_camera(
        out / "camera.json", bop.SensorCamera(scaled_K(cfg), cfg.width, cfg.height, job.depth_scale)
    )
    scenes = _plan(job)
    finished = {sid for sid, ims in scenes.items() if _scene_complete(out, job, sid, ims)}
    done = sum(len(scenes[sid]) for sid in finished)
    progress(done)
    todo = [(sid, ims) for sid, ims in scenes.items() if sid not in finished]
    written = {"scenes": 0, "images": 0, "resumed_images": done}
    pool = _start_workers(workers, job) if workers > 1 and todo else None
    try:
        for scene_id, im_ids in todo:
            scene_dir = out / job.split / f"{scene_id:06d}"
            if scene_dir.exists():
                # A killed run leaves its unfinished scene's files, and the temporary files of
                # the writes it was in, behind: redo the scene from an empty folder.
                shutil.rmtree(scene_dir)
            jobs = [(scene_id, im_id) for im_id in im_ids]
            results = {}
            stream = pool.imap_unordered(_render_one, jobs) if pool else _serial(job, jobs)
            for im_id, record in stream:
                results[im_id] = record
                done += 1
                progress(done)
            _write_scene_json(scene_dir, results)
            written["scenes"] += 1
            written["images"] += len(results)
    finally:
        if pool is not None:
            pool.terminate()
            pool.join()
    if job.split.startswith("test"):
        _write_targets(out, job, scenes)
    return written


_SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _start_workers(workers: int, job: SynthJob):
    """A pool of single-threaded worker processes: one per core beats threads fighting over
    the cores (BLAS, OpenCV and Embree would each start a thread per core in every worker)."""
    saved = {k: os.environ.get(k) for k in _SINGLE_THREAD_ENV}
    os.environ.update({k: "1" for k in _SINGLE_THREAD_ENV})  # inherited by spawned workers
    try:
        context = multiprocessing.get_context("spawn")
        return context.Pool(workers, _init_worker, (job, True))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _plan(job: SynthJob) -> dict[int, list[int]]:
    return {
        s: list(range(min(job.scene_size, job.num_images - s * job.scene_size)))
        for s in range((job.num_images + job.scene_size - 1) // job.scene_size)
    }


def _scene_complete(out: Path, job: SynthJob, scene_id: int, im_ids: list[int]) -> bool:
    path = out / job.split / f"{scene_id:06d}" / "scene_gt_info.json"
    if not path.is_file():
        return False
    try:
        return set(bop.load_scene_gt_info(path)) == set(im_ids)
    except DataError:
        return False


# ------------------------------------------------------------------------------ per image

_WORKER: dict = {}


def _init_worker(job: SynthJob, single_thread: bool = False) -> None:
    """Loads what every image needs once per process: the models as written, the photo pool."""
    if single_thread:
        cv2.setNumThreads(1)
    out = Path(job.out)
    infos = bop.load_models_info(out / "models" / "models_info.json")
    models = {}
    for obj_id, info in infos.items():
        mesh = read_ply(out / "models" / bop.model_filename(obj_id))
        texture = None
        if mesh.texture_file is not None and Path(mesh.texture_file).is_file():
            texture = images.read_rgb(mesh.texture_file)
        models[obj_id] = (mesh, info.diameter / 2.0, texture)
    paths = photo_paths(job.backgrounds) if job.backgrounds else default_photo_paths()
    _WORKER.update(
        job=job,
        models=models,
        targets=sorted(job.obj_ids or models),
        photos=PhotoPool(paths),
        pools={},
    )


def _serial(job: SynthJob, jobs: list[tuple[int, int]]):
    if _WORKER.get("job") is not job:
        _init_worker(job)
    for item in jobs:
        yield _render_one(item)


def _rng(job: SynthJob, scene_id: int, im_id: int) -> np.random.Generator:
    return np.random.default_rng([job.seed, zlib.crc32(job.split.encode()), scene_id, im_id])


def _render_one(item: tuple[int, int]) -> tuple[int, tuple]:
    """Renders and writes one image (rgb, depth, masks); returns its JSON records."""
    scene_id, im_id = item
    job: SynthJob = _WORKER["job"]
    if scene_id not in _WORKER["pools"]:
        _WORKER["pools"] = {scene_id: distractor_pool(_rng(job, scene_id, 1 << 30))}
    scene = (_WORKER["models"], _WORKER["targets"], _WORKER["pools"][scene_id], _WORKER["photos"])
    rng = _rng(job, scene_id, im_id)
    if job.composition == "tabletop":
        view = compose_view(rng, job.config, job.tabletop, *scene)
    else:
        view = generate_view(rng, job.config, *scene)
    cfg = job.config
    scene_dir = Path(job.out) / job.split / f"{scene_id:06d}"
    images.write_rgb(scene_dir / "rgb" / f"{im_id:06d}.{job.rgb_format}", view.rgb)
    # Visibility is computed on the depth as stored, so it can be recomputed from the files.
    depth = (np.round(view.depth.astype(np.float64) / job.depth_scale) * job.depth_scale).astype(
        np.float32
    )
    # Beyond what uint16 × depth_scale can hold, a sensor returns nothing: store 0 (missing).
    depth[depth > np.iinfo(np.uint16).max * job.depth_scale] = 0.0
    images.write_depth(scene_dir / "depth" / f"{im_id:06d}.png", depth, job.depth_scale)
    gts, infos = [], []
    for gt_id, placed in enumerate(view.annotated):
        obj = placed.scene_object
        pose = (obj.cam_R_obj, obj.cam_t_obj)
        vis = instance_visibility(
            obj.mesh, pose, view.K, cfg.width, cfg.height, depth, VISIBILITY_DELTA_MM
        )
        name = bop.mask_filename(im_id, gt_id)
        images.write_mask(scene_dir / "mask" / name, vis.mask)
        images.write_mask(scene_dir / "mask_visib" / name, vis.mask_visib)
        gts.append(bop.GroundTruth(placed.obj_id, obj.cam_R_obj, obj.cam_t_obj))
        infos.append(vis.info)
    return im_id, (bop.CameraInfo(view.K, job.depth_scale), gts, infos)


def _write_scene_json(scene_dir: Path, results: dict[int, tuple]) -> None:
    ids = sorted(results)
    bop.save_scene_camera(scene_dir / "scene_camera.json", {i: results[i][0] for i in ids})
    bop.save_scene_gt(scene_dir / "scene_gt.json", {i: results[i][1] for i in ids})
    bop.save_scene_gt_info(scene_dir / "scene_gt_info.json", {i: results[i][2] for i in ids})


def _write_targets(out: Path, job: SynthJob, scenes: dict[int, list[int]]) -> None:
    targets = []
    for scene_id in sorted(scenes):
        scene = bop.BopScene(out / job.split / f"{scene_id:06d}")
        for im_id in scene.im_ids:
            counts: dict[int, int] = {}
            for gt, info in zip(scene.gt[im_id], scene.gt_info[im_id], strict=True):
                if info.visib_fract >= TARGET_MIN_VISIB_FRACT:
                    counts[gt.obj_id] = counts.get(gt.obj_id, 0) + 1
            targets += [bop.Target(scene_id, im_id, o, n) for o, n in sorted(counts.items())]
    bop.save_targets(out / f"{job.split}_targets_bop19.json", targets)
