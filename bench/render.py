"""Synthetic-data throughput: images per second of ``ncf synth`` at 640 × 480.

Each image has one target and five distractors (built-in objects + procedural shapes), the
default lights, backgrounds, tables, noise and blur, and everything BOP needs is written (jpg
rgb, depth PNG, masks, calc_gt_info). "images/s" is timed from the moment the models folders are
written to the last image, so it includes starting the worker processes; "steady" is timed from
the first finished image to the last. The last column compares with bare ray casting of the same
number of pixels on one thread (primary rays only, no shading or files).

    .venv/bin/python bench/render.py [--images 100] [--workers 1 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from ncf.render.raycast import SceneObject, build_scene, camera_rays
from ncf.synth.config import LM_K, SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.objects import builtin_objects
from ncf.synth.writer import synthesize


def images_per_second(images: int, workers: int) -> float:
    config = SynthConfig(targets_per_image=(1, 1), distractors_per_image=(5, 5))
    stamps: dict[str, float] = {}

    def progress(done: int) -> None:
        now = time.perf_counter()
        stamps.setdefault("start", now)  # called with 0 once the models are written
        if done == 1:
            stamps["first"] = now
        stamps["end"] = now

    with tempfile.TemporaryDirectory() as tmp:
        job = SynthJob(out=Path(tmp) / "ds", split="train_synth", num_images=images, config=config)
        synthesize(job, None, workers=workers, progress=progress)
    overall = images / (stamps["end"] - stamps["start"])
    steady = (images - 1) / (stamps["end"] - stamps["first"])
    return overall, steady


def raycast_ceiling(repeats: int = 20) -> float:
    """Images per second of casting 640 × 480 primary rays at six objects, one thread."""
    import open3d as o3d

    objects = builtin_objects()
    scene = build_scene(
        [
            SceneObject(objects[1 + i % 4].mesh, np.eye(3), np.array([i * 60.0 - 150, 0, 800]))
            for i in range(6)
        ]
    )
    rays = o3d.core.Tensor(camera_rays(LM_K, 640, 480))
    scene.cast_rays(rays, nthreads=1)
    start = time.perf_counter()
    for _ in range(repeats):
        scene.cast_rays(rays, nthreads=1)
    return repeats / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=100)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    ceiling = raycast_ceiling()
    print(f"640×480, 1 target + 5 distractors, {args.images} images per run")
    print(
        f"{'workers':>7} {'images/s':>9} {'steady images/s':>16} {'ms/image/worker':>16} "
        f"{'vs bare ray casting':>20}"
    )
    for workers in args.workers:
        overall, steady = images_per_second(args.images, workers)
        print(
            f"{workers:>7} {overall:>9.1f} {steady:>16.1f} {1000 * workers / steady:>16.0f} "
            f"{steady / ceiling:>19.1%}"
        )
    print(f"bare primary-ray casting, 1 thread: {ceiling:.1f} images/s")


if __name__ == "__main__":
    main()
