"""Depth error of a results CSV against the GT: median camera-Z error (mm), median relative
|ΔZ| / Z and median rotation error (degrees; not symmetry-aware) for one object.

    .venv/bin/ncf estimate --run ncf/weights/ruler_ncf --dataset outputs/demo/data \\
        --detections gt --out /tmp/ruler/results_ruler-test.csv [--zoom-depth-extent 1.0]
    .venv/bin/python experiments/depth_bias.py outputs/demo/data /tmp/ruler/results_ruler-test.csv 4
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="BOP dataset with the split's scene_gt.json")
    parser.add_argument("results", type=Path, help="BOP19 results CSV")
    parser.add_argument("obj_id", type=int)
    parser.add_argument("--split", default="test")
    args = parser.parse_args()
    gts = {}
    for path in sorted((args.dataset / args.split).glob("*/scene_gt.json")):
        for im_id, instances in json.loads(path.read_text()).items():
            for gt in instances:
                gts.setdefault((int(path.parent.name), int(im_id), gt["obj_id"]), gt)
    dz, rel, rot = [], [], []
    for row in csv.DictReader(open(args.results)):
        if int(row["obj_id"]) != args.obj_id:
            continue
        gt = gts[(int(row["scene_id"]), int(row["im_id"]), args.obj_id)]
        t, t_gt = np.array(row["t"].split(), float), np.array(gt["cam_t_m2c"], float)
        R = np.array(row["R"].split(), float).reshape(3, 3)
        R_gt = np.array(gt["cam_R_m2c"], float).reshape(3, 3)
        dz.append(t[2] - t_gt[2])
        rel.append(abs(t[2] - t_gt[2]) / t_gt[2])
        cos = np.clip((np.trace(R.T @ R_gt) - 1) / 2, -1, 1)
        rot.append(np.degrees(np.arccos(cos)))
    print(f"{len(dz)} estimates of object {args.obj_id}: ΔZ median {np.median(dz):+.0f} mm, "
          f"|ΔZ|/Z median {np.median(rel):.3f}, rotation error median "
          f"{np.median(rot):.0f}°")  # fmt: skip


if __name__ == "__main__":
    main()
