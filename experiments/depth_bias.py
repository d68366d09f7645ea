"""Depth error of a results CSV against the GT: median camera-Z error (mm), median relative
|ΔZ| / Z and median rotation error (degrees; not symmetry-aware) for one object.

    .venv/bin/ncf estimate --run ncf/weights/ruler_ncf --dataset outputs/demo/data \\
        --detections gt --out /tmp/ruler/results_ruler-test.csv [--zoom-depth-extent 1.0]
    .venv/bin/python experiments/depth_bias.py outputs/demo/data /tmp/ruler/results_ruler-test.csv 4
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset
from ncf.bop.results import read_results
from ncf.eval.metrics import re


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="BOP dataset with the split's scene_gt.json")
    parser.add_argument("results", type=Path, help="BOP19 results CSV")
    parser.add_argument("obj_id", type=int)
    parser.add_argument("--split", default="test")
    args = parser.parse_args()
    dataset = BopDataset(args.dataset)
    gts = {}
    for scene_id in dataset.scene_ids(args.split):
        for im_id, instances in (dataset.scene(args.split, scene_id).gt or {}).items():
            for gt in instances:
                gts.setdefault((scene_id, im_id, gt.obj_id), gt)
    dz, rel, rot = [], [], []
    for est in read_results(args.results):
        if est.obj_id != args.obj_id:
            continue
        gt = gts[(est.scene_id, est.im_id, args.obj_id)]
        dz.append(est.cam_t_obj[2] - gt.cam_t_obj[2])
        rel.append(abs(dz[-1]) / gt.cam_t_obj[2])
        rot.append(re(est.cam_R_obj, gt.cam_R_obj))
    if not dz:
        parser.exit(2, f"{args.results}: no estimates of object {args.obj_id}\n")
    print(f"{len(dz)} estimates of object {args.obj_id}: ΔZ median {np.median(dz):+.0f} mm, "
          f"|ΔZ|/Z median {np.median(rel):.3f}, rotation error median "
          f"{np.median(rot):.0f}°")  # fmt: skip


if __name__ == "__main__":
    main()
