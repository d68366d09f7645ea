"""Inference time per object, broken down, against the machine's matmul rate in the same run.

For each preset and precision, dense (the paper's 10 mm grid) and coarse-to-fine: the median
time of features (hourglass), field (MLP, in chunks) and RANSAC (200 hypotheses) for one object
in a 640×480 LM camera image with the LM-O depth range (346–1500 mm), the number of query points,
the MLP's achieved FLOP rate as a share of a 2048² matmul in that precision, and the peak RSS of
a fresh process running that configuration alone.

The network has random weights, so the field's SDF is replaced — after the real MLP has run on
every query point, so its cost is real — by the exact ray SDF of the built-in pebble at 700 mm:
coarse-to-fine then refines what a perfect network would make it refine. The correspondences are
the exact ones, so RANSAC sees a realistic count.

Zoom mode (``--zoom``): per object in the same image, the detector (``detector`` preset, on the
whole image) and, through the detected box, the zoom's features, field (the pebble's exact SDF
planted the same way) and RANSAC — the whole per-object cost of object-centric NCF.

    .venv/bin/python bench/estimate.py [--presets small paper] [--repeats 3] [--levels 2]
    .venv/bin/python bench/estimate.py --zoom [--presets zoom zoom-large]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from _common import matmul_rate, planted_run

from ncf.config import InferenceConfig, preset
from ncf.datasets.queries import PosedModel
from ncf.methods.ncf import NcfEstimator
from ncf.methods.registry import load_estimator
from ncf.methods.zoom_ncf import ZoomNcfEstimator
from ncf.models.info import network_size
from ncf.synth.objects import builtin_objects

K = np.array([[572.4114, 0.0, 325.2611], [0.0, 573.57043, 242.04899], [0.0, 0.0, 1.0]])
WIDTH, HEIGHT, DEPTH_RANGE = 640, 480, (346.0, 1500.0)


class PlantedZoomEstimator(ZoomNcfEstimator):
    """Zoom mode: the real network's cost, the pebble's exact SDF and coordinates."""

    posed: PosedModel
    plant_seconds = 0.0

    def field(self, maps, zoom, pts_zoom, obj_id):
        _, _, inside = super().field(maps, zoom, pts_zoom, obj_id)
        began = time.perf_counter()
        pts_cam = np.asarray(pts_zoom, np.float64) @ zoom.R
        sdf = self.posed.sdf_ray(pts_cam).astype(np.float32)
        coords = (pts_cam - self.posed.t) @ self.posed.R
        self.plant_seconds += time.perf_counter() - began  # not the method's cost
        return sdf, coords, inside


def run_zoom(name: str, precision: str, levels: int, repeats: int) -> dict:
    """Detector + zoom NCF for the pebble at 700 mm in a 640×480 image (random weights,
    planted field), median seconds per stage."""
    from ncf.bop.detections import Detection
    from ncf.geometry.camera import project

    obj = builtin_objects()[1]
    posed = PosedModel(obj.mesh, np.eye(3), np.array([30.0, -20.0, 700.0]))
    config = InferenceConfig(levels=levels, precision=precision)
    with tempfile.TemporaryDirectory() as folder:
        loaded = load_estimator(planted_run(folder, name).path, device="cpu", config=config)
        detector = load_estimator(planted_run(Path(folder) / "d", "detector", method="detector")
                                  .path, device="cpu", config=config)  # fmt: skip
        estimator = PlantedZoomEstimator(loaded.model, loaded.run, loaded.device, config)
    estimator.posed = posed
    uv = project(posed.vertices, K)
    lo, hi = uv.min(0), uv.max(0)
    box = [Detection(0, 0, 1, (lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]))]
    rgb = np.random.default_rng(0).integers(0, 255, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    estimator.estimate(rgb, K, 1, boxes=box)  # warm-up
    detector.boxes(rgb)
    rows = []
    for _ in range(repeats):
        estimator.plant_seconds = 0.0
        began = time.perf_counter()
        detector.boxes(rgb)
        seconds = time.perf_counter() - began
        (result,) = estimator.estimate(rgb, K, 1, boxes=box)
        timings = dict(result.timings)
        timings["field"] -= estimator.plant_seconds
        timings["total"] += seconds - estimator.plant_seconds
        timings["detector"] = seconds
        rows.append(timings)
    median = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    return {
        **median,
        "queries": result.num_queries,
        "correspondences": result.num_correspondences,
        "translation_error_mm": float(np.linalg.norm(result.cam_t_obj - posed.t)),
        "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
    }


class PlantedEstimator(NcfEstimator):
    """The real network's cost, the pebble's exact SDF and coordinates."""

    posed: PosedModel
    plant_seconds = 0.0

    def field(self, maps, pts_cam, obj_id):
        _, _, inside = super().field(maps, pts_cam, obj_id)
        began = time.perf_counter()
        sdf = self.posed.sdf_ray(pts_cam.astype(np.float64)).astype(np.float32)
        coords = (pts_cam - self.posed.t) @ self.posed.R
        self.plant_seconds += time.perf_counter() - began  # not the method's cost
        return sdf, coords, inside


def run_one(name: str, precision: str, levels: int, repeats: int) -> dict:
    obj = builtin_objects()[1]
    posed = PosedModel(obj.mesh, np.eye(3), np.array([30.0, -20.0, 700.0]))
    config = InferenceConfig(levels=levels, precision=precision)
    with tempfile.TemporaryDirectory() as folder:
        loaded = load_estimator(planted_run(folder, name).path, device="cpu", config=config)
    estimator = PlantedEstimator(loaded.model, loaded.run, loaded.device, config)
    estimator.posed = posed
    rgb = np.random.default_rng(0).integers(0, 255, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    estimator.estimate(rgb, K, 1, depth_range=DEPTH_RANGE)  # warm-up
    rows = []
    for _ in range(repeats):
        estimator.plant_seconds = 0.0
        (result,) = estimator.estimate(rgb, K, 1, depth_range=DEPTH_RANGE)
        timings = dict(result.timings)
        timings["field"] -= estimator.plant_seconds
        timings["total"] -= estimator.plant_seconds
        rows.append(timings)
    median = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    return {
        **median,
        "queries": result.num_queries,
        "correspondences": result.num_correspondences,
        "translation_error_mm": float(np.linalg.norm(result.cam_t_obj - posed.t)),
        "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["small", "paper"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--levels", type=int, default=2, help="coarse-to-fine levels")
    parser.add_argument("--zoom", action="store_true", help="zoom mode with the detector")
    parser.add_argument("--one", nargs=3, help=argparse.SUPPRESS)  # preset precision levels
    args = parser.parse_args()
    if args.one:
        name, precision, levels = args.one
        run = run_zoom if args.zoom else run_one
        print(json.dumps(run(name, precision, int(levels), args.repeats)))
        return
    if args.zoom:
        zoom_table(args)
        return
    ceilings = {p: matmul_rate(torch.float32 if p == "fp32" else torch.bfloat16, "cpu")
                for p in ("fp32", "bf16")}  # fmt: skip
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; 2048² matmul: "
          f"fp32 {ceilings['fp32']:.0f} GFLOP/s, bf16 {ceilings['bf16']:.0f} GFLOP/s; "
          f"640×480, depth {DEPTH_RANGE[0]:.0f}–{DEPTH_RANGE[1]:.0f} mm, 10 mm grid")  # fmt: skip
    header = ("preset", "prec", "grid", "queries", "features", "field", "ransac", "total s",
              "MLP of matmul", "peak GB", "t err mm")  # fmt: skip
    widths = (6, 5, 7, 9, 9, 7, 7, 8, 14, 8, 9)
    print(" ".join(f"{h:>{w}}" for h, w in zip(header, widths, strict=True)))
    for name in args.presets:
        gflops_per_point = network_size(preset(name)).field_gflops_per_1k_points / 1000
        for precision in ("fp32", "bf16"):
            for levels in (0, args.levels):
                command = [sys.executable, __file__, "--one", name, precision, str(levels),
                           "--repeats", str(args.repeats)]  # fmt: skip
                out = subprocess.run(command, capture_output=True, text=True, check=True)
                r = json.loads(out.stdout.strip().splitlines()[-1])
                rate = r["queries"] * gflops_per_point / r["field"]
                grid = "dense" if levels == 0 else f"c2f×{levels}"
                print(f"{name:>6} {precision:>5} {grid:>7} {r['queries']:>9} {r['features']:>9.3f} "
                      f"{r['field']:>7.3f} {r['ransac']:>7.3f} {r['total']:>8.3f} "
                      f"{rate / ceilings[precision]:>13.0%} {r['peak_rss_gb']:>8.2f} "
                      f"{r['translation_error_mm']:>9.2f}", flush=True)  # fmt: skip


def zoom_table(args) -> None:
    presets = [p for p in args.presets if p.startswith("zoom")] or ["zoom"]
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; 640×480, one pebble "
          "at 700 mm, detector preset `detector`; seconds per object")  # fmt: skip
    header = ("preset", "prec", "grid", "queries", "detector", "features", "field", "ransac",
              "total s", "peak GB", "t err mm")  # fmt: skip
    widths = (10, 5, 7, 8, 9, 9, 7, 7, 8, 8, 9)
    print(" ".join(f"{h:>{w}}" for h, w in zip(header, widths, strict=True)))
    for name in presets:
        for precision in ("fp32", "bf16"):
            for levels in (0, args.levels):
                command = [sys.executable, __file__, "--zoom", "--one", name, precision,
                           str(levels), "--repeats", str(args.repeats)]  # fmt: skip
                out = subprocess.run(command, capture_output=True, text=True, check=True)
                r = json.loads(out.stdout.strip().splitlines()[-1])
                grid = "dense" if levels == 0 else f"c2f×{levels}"
                print(f"{name:>10} {precision:>5} {grid:>7} {r['queries']:>8} "
                      f"{r['detector']:>9.3f} {r['features']:>9.3f} {r['field']:>7.3f} "
                      f"{r['ransac']:>7.3f} {r['total']:>8.3f} {r['peak_rss_gb']:>8.2f} "
                      f"{r['translation_error_mm']:>9.2f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
