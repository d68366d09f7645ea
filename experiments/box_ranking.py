"""Which of a detector's boxes to look through: poses through each of an object's best K boxes,
then one results CSV per way of choosing among them, each scored by ``ncf evaluate``.

The detector's best box per target finds fewer real LM-O instances (IoU ≥ 0.5) than its every
peak does; this asks whether the pose found through a box says which box holds the object.
The rankings:

- ``box``: the detector's order (what ``ncf estimate`` does with ``--box-candidates 1``);
- ``inliers``: the pose with the most RANSAC inliers (``--box-candidates K``);
- ``fraction``: the most inliers per correspondence;
- ``inliers-score``: inliers times the box's detector score;
- ``oracle``: the pose nearest a GT instance of the object (translation): the ceiling of any
  ranking of these K candidates, not a method (it reads the GT).

Run from the repository root (one core, ~1 min per candidate per 40 images):

    OMP_NUM_THREADS=1 .venv/bin/python experiments/box_ranking.py --run POSE_RUN \
        --detections DETECTIONS.json --dataset path/to/lmo --split test --candidates 3 \
        --out outputs/box_ranking
    for f in outputs/box_ranking/*.csv; do .venv/bin/ncf evaluate --dataset path/to/lmo \
        --results $f --errors mssd,mspd --out outputs/box_ranking/eval; done

``DETECTIONS.json``: every peak (``ncf detect --threshold 0``).
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import defaultdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ncf.bop import BopDataset
from ncf.bop.results import Estimate, write_results
from ncf.config import InferenceConfig
from ncf.inference.detections import FileDetections
from ncf.inference.split import split_targets
from ncf.methods.registry import load_estimator
from ncf.methods.zoom import distinct_best

RANKINGS = ("box", "inliers", "fraction", "inliers-score", "oracle")


def ranking_key(name: str, gt_origins: np.ndarray):
    """The sort key (lower first) of a (estimate, detection) pair for ranking ``name``."""
    if name == "box":
        return lambda pair: -pair[1].score
    if name == "inliers":
        return lambda pair: -pair[0].num_inliers
    if name == "fraction":
        return lambda pair: -pair[0].num_inliers / max(pair[0].num_correspondences, 1)
    if name == "inliers-score":
        return lambda pair: -pair[0].num_inliers * pair[1].score
    if name == "oracle":
        def distance(pair):
            if not pair[0].has_pose or not len(gt_origins):
                return np.inf
            return float(np.min(np.linalg.norm(gt_origins - pair[0].cam_t_obj, axis=1)))

        return distance
    raise ValueError(name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="the zoom-mode pose run")
    parser.add_argument("--detections", required=True, help="BOP detections JSON, every peak")
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--candidates", type=int, default=3)
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args()

    dataset = BopDataset(args.dataset)
    estimator = load_estimator(args.run, config=InferenceConfig(levels=1, precision="auto"))
    source = FileDetections(args.detections, dataset, set(estimator.obj_ids))
    targets = [t for t in split_targets(dataset, args.split, None) if t.obj_id in estimator.obj_ids]
    rows: dict[str, list[Estimate]] = defaultdict(list)
    scene = None
    for target in tqdm(sorted(targets, key=lambda t: (t.scene_id, t.im_id)), desc="targets"):
        if scene is None or scene.scene_id != target.scene_id:
            scene = dataset.scene(args.split, target.scene_id)
        rgb, K = scene.load_rgb(target.im_id), scene.camera[target.im_id].K
        wanted = max(target.inst_count or 1, 1)
        boxes, _ = source.detect(target.scene_id, target.im_id, rgb, K)
        boxes = [b for b in boxes if b.obj_id == target.obj_id][: wanted * args.candidates]
        pairs = [(estimator.estimate(rgb, K, target.obj_id, boxes=[box])[0], box)
                 for box in boxes]  # fmt: skip
        origins = np.array([gt.cam_t_obj for gt in scene.gt[target.im_id]
                            if gt.obj_id == target.obj_id]).reshape(-1, 3)  # fmt: skip
        radius = estimator.planner.spheres[target.obj_id][1]
        for name in RANKINGS:
            ranked = [pair[0] for pair in sorted(pairs, key=ranking_key(name, origins))]
            # the ranking's order as the score, so that distinct_best keeps it
            scored = [dataclasses.replace(e, score=float(len(ranked) - rank) if e.has_pose else 0.0)
                      for rank, e in enumerate(ranked)]  # fmt: skip
            kept = distinct_best(scored, wanted, radius)
            rows[name] += [Estimate(target.scene_id, target.im_id, target.obj_id,
                                    float(e.score), e.cam_R_obj, e.cam_t_obj, -1.0)
                           for e in kept if e.has_pose]  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    for name in RANKINGS:
        path = args.out / f"{name.replace('-', '')}_{Path(args.dataset).name}-{args.split}.csv"
        write_results(path, rows[name])
        print(f"wrote {path} ({len(rows[name])} estimates)")


if __name__ == "__main__":
    main()
