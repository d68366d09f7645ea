"""BOP evaluation speed: 1,000 estimates (VSD + MSSD + MSPD) with LM-O-sized models.

A synthetic LM-O-like test split is made first (the LM-O models from ../shared/data/lmo when
present, else the built-in objects), 640 × 480 with depth; each of the first 1,000 targets gets
one estimate (the GT pose with 0–20 mm / 0–10° noise). Only ``ncf.eval.evaluate`` is timed.
The budget is 60 s for the 1,000 estimates on this machine.

    .venv/bin/python bench/evaluate.py [--estimates 1000]
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from ncf import bop
from ncf.bop.results import Estimate, write_results
from ncf.eval.evaluate import evaluate
from ncf.geometry import axis_angle_to_matrix
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.writer import synthesize

LMO_MODELS = Path(__file__).resolve().parents[2] / "shared" / "data" / "lmo" / "models"


def make_dataset(root: Path, estimates: int) -> Path:
    models = LMO_MODELS if LMO_MODELS.is_dir() else None
    config = SynthConfig(depth_range=(400.0, 1200.0), targets_per_image=(3, 4))
    images = max(estimates // 4, 1) + 20
    synthesize(
        SynthJob(out=root, split="test", num_images=images, config=config), models, workers=2
    )
    return root


def make_results(root: Path, count: int) -> Path:
    rng = np.random.default_rng(0)
    ds = bop.BopDataset(root)
    targets = ds.targets()[:count]
    bop.save_targets(root / "test_targets_bop19.json", targets)
    rows = []
    for t in targets:
        scene = ds.scene("test", t.scene_id)
        gt = next(g for g in scene.gt[t.im_id] if g.obj_id == t.obj_id)
        noise = axis_angle_to_matrix(rng.normal(size=3), np.radians(rng.uniform(0, 10)))
        t_noise = rng.normal(size=3) * rng.uniform(0, 20) / np.sqrt(3)
        rows.append(
            Estimate(t.scene_id, t.im_id, t.obj_id, float(rng.random()), noise @ gt.cam_R_obj,
                     gt.cam_t_obj + t_noise, 1.0)
        )  # fmt: skip
    path = root / "bench_lmo-test.csv"
    write_results(path, rows)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--estimates", type=int, default=1000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = make_dataset(Path(tmp) / "lmo", args.estimates)
        results = make_results(root, args.estimates)
        n = len(bop.load_targets(root / "test_targets_bop19.json"))
        start = time.perf_counter()
        ev = evaluate(root, "test", results)
        elapsed = time.perf_counter() - start
    source = "LM-O models" if LMO_MODELS.is_dir() else "built-in objects"
    print(
        f"{n} estimates ({source}, 640×480, VSD + MSSD + MSPD): {elapsed:.1f} s, "
        f"{1000 * elapsed / n:.1f} ms per estimate (budget: 60 s per 1,000 = 60 ms); "
        f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB"
    )
    sc = ev.scores
    print(
        f"AR {sc['bop19_average_recall']:.3f} (VSD {sc['bop19_average_recall_vsd']:.3f}, "
        f"MSSD {sc['bop19_average_recall_mssd']:.3f}, MSPD {sc['bop19_average_recall_mspd']:.3f})"
    )


if __name__ == "__main__":
    main()
