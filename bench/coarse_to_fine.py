"""Coarse-to-fine against the dense grid with a trained network, on real test images.

For each image: the correspondences (|s| < δ) of the dense 10 mm grid and of coarse-to-fine
with 1 and 2 levels, the share of the dense ones that coarse-to-fine finds, the MLP queries and
the field time. The network's SDF beyond δ is untrained, so this measures the heuristic (sign
changes + |s| < δ) where it matters.

    .venv/bin/python bench/coarse_to_fine.py --run ncf/weights/pebble_ncf \\
        --dataset outputs/demo/data --split test --images 10 --depth-range 300,700
"""

from __future__ import annotations

import argparse

import numpy as np

from ncf.bop import BopDataset
from ncf.config import InferenceConfig
from ncf.methods.registry import load_estimator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True)
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--split", default="test")
    parser.add_argument("--images", type=int, default=10)
    parser.add_argument("--depth-range", default="300,700")
    args = parser.parse_args()
    near_far = tuple(float(v) for v in args.depth_range.split(","))
    estimators = {
        levels: load_estimator(args.run, config=InferenceConfig(levels=levels))
        for levels in (0, 1, 2)
    }
    dataset = BopDataset(args.dataset)
    scene = dataset.scene(args.split, dataset.scene_ids(args.split)[0])
    rows = {1: [], 2: []}
    dense_stats = []
    for im_id in scene.im_ids[: args.images]:
        rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
        found = {}
        for levels, est in estimators.items():
            obj_id = est.obj_ids[0]
            result = est.estimate(rgb, K, obj_id, depth_range=near_far,
                                  return_correspondences=True)[0]  # fmt: skip
            corr = result.correspondences
            found[levels] = (set(map(tuple, np.round(corr.pts_cam, 2))), result.num_queries,
                             result.timings["field"])  # fmt: skip
        dense, dense_queries, dense_time = found[0]
        dense_stats.append((len(dense), dense_queries, dense_time))
        for levels in (1, 2):
            points, queries, seconds = found[levels]
            share = len(points & dense) / max(len(dense), 1)
            rows[levels].append((share, dense_queries / queries, dense_time / seconds))
    counts = np.array(dense_stats)
    print(
        f"{args.images} images; dense: median {np.median(counts[:, 0]):.0f} correspondences, "
        f"{np.median(counts[:, 1]):.0f} queries, field {np.median(counts[:, 2]):.3f} s"
    )
    print("levels  dense correspondences found (median, min)  fewer queries  field speed-up")
    for levels, values in rows.items():
        v = np.array(values)
        print(
            f"{levels:>6}  {np.median(v[:, 0]):>22.1%} {v[:, 0].min():>7.1%}  "
            f"{np.median(v[:, 1]):>12.1f}x  {np.median(v[:, 2]):>13.1f}x"
        )


if __name__ == "__main__":
    main()
