"""How good is the object distance a zoom takes from a 2D box?

For every instance of a split (visible ≥ 10 %), the distance implied by its GT box (the whole
silhouette's, bbox_obj, and the visible part's, bbox_visib) with the run's box ratio
(``ncf.methods.zoom.box_distance``), against the true distance of the bounding sphere's centre;
and the box centre's offset from the projected sphere centre in object radii (the zoom's
lateral error). Prints the median and 90th percentile of the relative distance error and of the
centre offset per object; the training jitter (±10 % distance, ±0.15 r centre) should cover
them.

    .venv/bin/python experiments/box_distance.py --run ncf/weights/pebble_ncf \\
        --dataset outputs/demo_training/data --split val_zoom
"""

from __future__ import annotations

import argparse

import numpy as np

from ncf.datasets.examples import InstanceSet
from ncf.geometry.camera import project
from ncf.geometry.mesh import bounding_sphere
from ncf.methods.zoom import box_distance
from ncf.runs import Run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True)
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--split", default="val_zoom")
    args = parser.parse_args()
    run = Run.read(args.run)
    data = InstanceSet(args.dataset, args.split, run.obj_ids, augment_images=False)
    print(f"{args.split}: {len(data)} instances; distance error of the box rule (relative), "
          "centre offset (radii); median / 90th percentile")  # fmt: skip
    print(f"{'obj':>4} {'box':>6} {'distance':>18} {'centre':>16}")
    for obj in data.objects:
        centre_obj, radius = bounding_sphere(obj.mesh.vertices)
        ratio = run.objects[obj.obj_id].box_ratio
        for kind in ("obj", "visib"):
            dist, off = [], []
            for e in data.examples:
                box = getattr(e, f"bbox_{kind}")
                if e.gt.obj_id != obj.obj_id or box is None or box[2] <= 0:
                    continue
                centre = e.gt.cam_R_obj @ centre_obj + e.gt.cam_t_obj
                truth = float(np.linalg.norm(centre))
                dist.append(box_distance(box, e.K, radius, ratio) / truth - 1.0)
                uv = project(centre[None], e.K)[0]
                pixels_per_mm = e.K[0, 0] / centre[2]
                middle = np.array([box[0] + box[2] / 2, box[1] + box[3] / 2])
                off.append(np.linalg.norm(middle - uv) / (pixels_per_mm * radius))
            d, o = np.abs(dist), np.array(off)
            print(f"{obj.obj_id:>4} {kind:>6} {np.median(d):>8.1%} / {np.percentile(d, 90):>6.1%}"
                  f" {np.median(o):>7.2f} / {np.percentile(o, 90):>5.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
