"""How fast does a preset memorise a small fixed set of training examples?

A diagnostic for the training: N examples of one object (no augmentation, fixed query points),
Adam, batches cycling over them; prints the coordinate and SDF errors on those same examples
(`ncf.training.validation.validate`) four times. With the tiny preset on the demo's pebble
renders we measured 8 images → 10.5 mm after 200 steps, 16 → 14.1 mm after 400, 64 → 22.8 mm
after 400 (23.2 mm with ``--camera-of small``, the object twice as large), against ≈ 31 mm for
predicting the
object's centre.

    .venv/bin/python experiments/memorization.py --dataset outputs/demo_training/data \\
        --split train_synth --obj-id 1 --images 16 --steps 400 [--preset tiny] [--lr 1e-3]
"""

from __future__ import annotations

import argparse
import dataclasses

import torch

from ncf.config import TrainConfig, preset
from ncf.methods.base import Targets
from ncf.methods.registry import method_of
from ncf.runs import Run
from ncf.training.validation import validate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--split", default="train_synth")
    parser.add_argument("--obj-id", type=int, default=1)
    parser.add_argument("--images", type=int, default=16)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument(
        "--camera-of",
        default=None,
        help="use this preset's reference camera (image size and focal length)",
    )
    args = parser.parse_args()
    torch.manual_seed(0)
    cfg = preset(args.preset)
    method = method_of("ncf", cfg)
    if args.camera_of:
        cfg = dataclasses.replace(cfg, camera=preset(args.camera_of).camera)
    run = TrainConfig(dataset=args.dataset, split=args.split, obj_ids=(args.obj_id,), out="",
                      val_examples=args.images, val_poses=0)  # fmt: skip
    data = method.dataset(run, args.split, cfg, False, 1)
    cfg = method.prepare(cfg, data, run)
    model = method.network(cfg, 1)
    targets = Targets.of(data, torch.device("cpu"))
    folder = Run("", "ncf", cfg, {}, {})
    items = [data[(0, i)] for i in range(args.images)]
    optimizer = torch.optim.Adam(model.parameters(), lr=args.lr)
    for step in range(args.steps):
        start = (step * run.batch_size) % args.images
        batch = method.collate(items[start : start + run.batch_size])
        optimizer.zero_grad()
        method.loss(model, batch, targets, cfg, "fp32").total.backward()
        optimizer.step()
        if (step + 1) % max(args.steps // 4, 1) == 0:
            errors = validate(model, method, data, folder, targets, cfg, run,
                              torch.device("cpu"))  # fmt: skip
            print(f"{args.images} images, step {step + 1}: " + ", ".join(
                f"{k} {v:.2f}" for k, v in errors.items()), flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
