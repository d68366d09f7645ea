"""Why a split's estimates fail, in two numbers read from files `ncf` wrote (docs/training.md §4):

- ``boxes DATASET SPLIT DETECTIONS``: the detector's box recall at IoU ≥ 0.5 counting a box of
  *any* object (does it miss the objects or confuse them?), the boxes per image and their
  median score;
- ``distance DATASET SPLIT RESULTS_CSV``: each estimate's camera distance over its GT
  instance's (the nearest in distance of its object in the image): median and 10th–90th
  percentile (a 2D-3D method whose coordinates collapse puts the object too near).

    .venv/bin/python experiments/detection_diagnostics.py boxes ../shared/data/lmo test \\
        outputs/lmo_real/snapshots/threshold0.3/detector6000_lmo-test.json
    .venv/bin/python experiments/detection_diagnostics.py distance outputs/lmo_real/data \\
        test_synth outputs/lmo_real/snapshots/blfullgtboxes6250_lmosynth-test-synth.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset, load_targets
from ncf.bop.detections import by_image, load_detections
from ncf.bop.results import read_results
from ncf.eval.detections import RECALL_IOU, box_iou


def any_object_recall(dataset: Path, split: str, detections: Path) -> None:
    data = BopDataset(dataset)
    targets = [t for t in load_targets(data.targets_path(split)) if t.obj_id is not None]
    wanted = {(t.scene_id, t.im_id, t.obj_id) for t in targets}
    found = load_detections(detections)
    images = by_image(found)
    hits = same = total = 0
    for scene_id in data.scene_ids(split):
        scene = data.scene(split, scene_id)
        for im_id, gts in (scene.gt or {}).items():
            for gt, info in zip(gts, scene.gt_info[im_id], strict=True):
                if (scene_id, im_id, gt.obj_id) not in wanted:
                    continue
                total += 1
                ious = [(box_iou(info.bbox_obj, d.bbox), d.obj_id)
                        for d in images.get((scene_id, im_id), [])]  # fmt: skip
                hits += any(iou >= RECALL_IOU for iou, _ in ious)
                same += any(iou >= RECALL_IOU and obj == gt.obj_id for iou, obj in ious)
    scores = [d.score for d in found]
    print(f"{total} GT instances of the targets: found by a box of its object {same / total:.3f}, "
          f"by a box of any object {hits / total:.3f}")  # fmt: skip
    print(f"{len(found)} boxes in {len(images)} images, median score {np.median(scores):.2f}")


def distance_ratio(dataset: Path, split: str, results: Path) -> None:
    data = BopDataset(dataset)
    scenes = {s: data.scene(split, s) for s in data.scene_ids(split)}
    ratios = []
    for est in read_results(results):
        gts = [g for g in (scenes[est.scene_id].gt or {}).get(est.im_id, [])
               if g.obj_id == est.obj_id]  # fmt: skip
        if gts:
            z = float(est.cam_t_obj[2])
            ratios.append(z / min((g.cam_t_obj[2] for g in gts), key=lambda gz: abs(gz - z)))
    low, high = np.percentile(ratios, [10, 90])
    print(f"{len(ratios)} estimates: distance / GT distance median {np.median(ratios):.2f} "
          f"(10th–90th percentile {low:.2f}–{high:.2f})")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("boxes", "distance"))
    parser.add_argument("dataset", type=Path)
    parser.add_argument("split")
    parser.add_argument("file", type=Path, help="detections JSON (boxes) or results CSV")
    args = parser.parse_args()
    run = any_object_recall if args.what == "boxes" else distance_ratio
    run(args.dataset, args.split, args.file)


if __name__ == "__main__":
    main()
