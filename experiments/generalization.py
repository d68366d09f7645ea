"""Does a trained NCF run generalise or memorise? Coordinate errors on training vs held-out images.

For each split: the first N instances of the run's object, no augmentation, the paper's query
points; over the near-surface points (|SDF| < δ): the mean coordinate error (mm) of the last
stack and the correlation of each predicted object coordinate with its ground truth (0: the
network predicts a constant — the object's centre; 1: it has the coordinates up to scale).
A training error well below the held-out one means the network is memorising its images.

    .venv/bin/python experiments/generalization.py --run RUN --dataset outputs/demo_training/data \\
        [--splits train_synth val_synth] [--examples 16]
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from ncf.config import SampleConfig
from ncf.inference.estimate import PoseEstimator
from ncf.methods.registry import METHODS


def split_errors(estimator: PoseEstimator, dataset: str, split: str, examples: int) -> str:
    data = METHODS["ncf"].dataset(dataset, split, estimator.obj_id, estimator.cfg,
                                  SampleConfig(), False, 1)  # fmt: skip
    predicted, truth = [], []
    for index in range(min(examples, len(data))):
        item = data[index]
        near = np.abs(item["sdf"]) < estimator.cfg.loss.sdf_clamp
        with torch.inference_mode():
            maps = estimator.model.encoder(torch.from_numpy(item["image"])[None])[-1]
        predicted.append(estimator.field(maps, item["pts_cam"][near])[1])
        truth.append(item["coords_mm"][near])
    p, t = np.concatenate(predicted), np.concatenate(truth)
    error = np.linalg.norm(p - t, axis=1).mean()
    corr = ", ".join(f"{np.corrcoef(p[:, k], t[:, k])[0, 1]:.2f}" for k in range(3))
    return f"{split}: {len(predicted)} instances, coordinate error {error:.1f} mm, corr {corr}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True)
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--splits", nargs="+", default=["train_synth", "val_synth"])
    parser.add_argument("--examples", type=int, default=16)
    args = parser.parse_args()
    estimator = PoseEstimator.load(args.run)
    for split in args.splits:
        print(split_errors(estimator, args.dataset, split, args.examples), flush=True)


if __name__ == "__main__":
    main()
