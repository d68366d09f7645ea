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

from ncf.config import TrainConfig
from ncf.methods.base import Targets
from ncf.methods.registry import load_estimator, method_of


def split_errors(run: str, dataset: str, split: str, examples: int) -> str:
    """The run's mean errors (coordinates, SDF or mask) on the first examples of ``split``."""
    estimator = load_estimator(run, device="cpu")
    model_cfg = estimator.run.model
    method = method_of(estimator.run.method, model_cfg)
    cfg = TrainConfig(dataset, split, estimator.obj_ids, "")
    data = method.dataset(cfg, split, model_cfg, False, 1)
    targets = Targets.of(data, torch.device("cpu"))
    model = estimator.model.to(memory_format=torch.contiguous_format)
    errors: dict[str, list[float]] = {}
    count = min(examples, len(data))
    for start in range(0, count, 8):
        batch = method.collate([data[(0, i)] for i in range(start, min(start + 8, count))])
        for name, values in method.errors(model, batch, targets, model_cfg).items():
            errors.setdefault(name, []).extend(values)
    summary = ", ".join(f"{k} {np.mean(v):.2f}" for k, v in errors.items())
    return f"{split}: {count} instances, {summary}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True)
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--splits", nargs="+", default=["train_synth", "val_synth"])
    parser.add_argument("--examples", type=int, default=16)
    args = parser.parse_args()
    for split in args.splits:
        print(split_errors(args.run, args.dataset, split, args.examples), flush=True)


if __name__ == "__main__":
    main()
