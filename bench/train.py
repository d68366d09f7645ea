"""Training throughput per method, preset and precision, against the machine's matmul rate.

For each method, preset and precision (fp32; bf16 autocast where the device computes it
natively, or as asked with --precisions) and zoom-mode query points (or baseline pixels) per
view: the median time of a training step (data preparation of the batch, forward of all
stacks, the loss, backward, Adam) on real examples of a BOP split (each method's own
dataset: full-image examples, or zoom examples with cached query points or pixels), the
training views per second that gives on this many threads, the FLOPs of the model
step (torch's FLOP counter) and its FLOP rate as a share of a large square matmul's rate in that
precision, measured here first; and the data preparation's share of the step — what a DataLoader
worker must keep up with.

    OMP_NUM_THREADS=1 .venv/bin/python bench/train.py --data outputs/demo_training/data \\
        [--methods ncf bl-full] [--presets tiny zoom] [--batch 4 16] [--steps 5] [--obj-ids 1] \\
        [--precisions fp32 bf16] [--layouts contiguous channels_last] [--per-view 1024 4096] \
        [--legacy --rounds 4]

With ``--legacy``, each configuration's step as it was at 5c6e7e1 (bench/legacy.py) is timed
beside the step as it is, the two taking turns in ``--rounds`` rounds, and every row gets its
views/s as a ratio to the legacy step at the recipe's batch (``--recipe-batch``, 16).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from _common import matmul_rate
from legacy import legacy_optimizer, legacy_step
from torch.utils.flop_counter import FlopCounterMode

from ncf.config import TrainConfig, ZoomSampleConfig, preset
from ncf.methods.base import Targets, native_bf16
from ncf.methods.registry import METHOD_NAMES, method_of
from ncf.training.loop import make_optimizer


def stepper(method_name: str, name: str, precision: str, batch: int, data: str, split: str,
            obj_ids, device: str = "cpu", layout: str = "contiguous",
            samples: ZoomSampleConfig | None = None, legacy: bool = False):  # fmt: skip
    """(prepare, step, gflop) of one configuration, warmed up: ``prepare()`` draws a batch,
    ``step(items)`` trains on it; the network's weights in ``layout`` (contiguous or
    channels_last), zoom mode's examples drawn by ``samples``; ``legacy``: the step as it was
    at 5c6e7e1 (bench/legacy.py; run ``step`` inside ``legacy_step()``)."""
    cfg = TrainConfig(data, split, obj_ids, "", preset=name, batch_size=batch, optimizer="adam",
                      lr=1e-4, zoom_samples=samples or ZoomSampleConfig())  # fmt: skip
    model_cfg = preset(name)
    method = method_of(method_name, model_cfg)
    dataset = method.dataset(cfg, split, model_cfg, True, 0)
    model_cfg = method.prepare(model_cfg, dataset, cfg)
    model = method.network(model_cfg, len(dataset.objects)).to(device)
    if layout == "channels_last":
        model = model.to(memory_format=torch.channels_last)
    optimizer = legacy_optimizer(model, cfg.lr) if legacy else make_optimizer(model, cfg)
    targets = Targets.of(dataset, torch.device(device))
    rng = np.random.default_rng(0)

    def prepare():
        return method.collate([dataset[(0, int(i))] for i in rng.integers(0, len(dataset), batch)])

    def step(items) -> None:
        optimizer.zero_grad(set_to_none=True)
        method.loss(model, items.to(device), targets, model_cfg, precision).total.backward()
        optimizer.step()

    with legacy_step(legacy):
        step(prepare())  # warm-up
        with FlopCounterMode(display=False) as counter:
            step(prepare())
    return prepare, step, counter.get_total_flops() / 1e9


def measure(steppers: dict, steps: int, rounds: int) -> dict:
    """Median seconds of data preparation and of the model step per stepper (name →
    (prepare, step, gflop, legacy)), over ``rounds`` rounds in which they take turns, so that a
    shared machine's load falls on all of them alike."""
    times = {name: ([], []) for name in steppers}
    for _ in range(rounds):
        for name, (prepare, step, _, legacy) in steppers.items():
            with legacy_step(legacy):
                for _ in range(max(steps // rounds, 1)):
                    start = time.perf_counter()
                    items = prepare()
                    times[name][0].append(time.perf_counter() - start)
                    start = time.perf_counter()
                    step(items)
                    times[name][1].append(time.perf_counter() - start)
    return {name: {"data": float(np.median(data)), "step": float(np.median(step)),
                   "gflop": steppers[name][2]}
            for name, (data, step) in times.items()}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a BOP dataset with the split")
    parser.add_argument("--split", default="train_synth")
    parser.add_argument("--obj-ids", default="1")
    parser.add_argument("--methods", nargs="+", choices=METHOD_NAMES, default=["ncf"],
                        help="a detector's views are its training images")
    parser.add_argument("--presets", nargs="+", default=["tiny", "small", "zoom", "zoom-large"])
    parser.add_argument("--batch", nargs="+", type=int, default=[4, 16])
    parser.add_argument("--steps", type=int, default=5, help="timed steps per configuration")
    parser.add_argument("--device", default="cpu")
    parser.add_argument(
        "--precisions",
        nargs="+",
        choices=("fp32", "bf16"),
        help="default: fp32, and bf16 where the device computes it natively "
        "(emulated bf16 is 8-12x slower: minutes per configuration)",
    )
    parser.add_argument(
        "--layouts",
        nargs="+",
        choices=("contiguous", "channels_last"),
        default=["contiguous"],
        help="the network's weight layout in training",
    )
    parser.add_argument("--per-view", nargs="+", type=int, default=[ZoomSampleConfig.per_view],
                        help="zoom-mode NCF query points per view (the baselines: this many "
                             "pixels in the mask and as many elsewhere)")  # fmt: skip
    parser.add_argument("--legacy", action="store_true",
                        help="also each configuration's step as it was at 5c6e7e1 "
                             "(bench/legacy.py), the two taking turns")  # fmt: skip
    parser.add_argument("--recipe-batch", type=int, default=16,
                        help="with --legacy, each row's views/s also as a ratio to the legacy "
                             "step at this batch (the recipe's)")  # fmt: skip
    parser.add_argument("--rounds", type=int, default=1, help="turns the steppers take")
    args = parser.parse_args()
    if min(args.per_view) < 1:
        parser.error(f"--per-view must be at least 1, got {min(args.per_view)}")
    precisions = args.precisions or (
        ["fp32", "bf16"] if native_bf16(torch.device(args.device)) else ["fp32"]
    )
    obj_ids = tuple(int(v) for v in args.obj_ids.split(","))
    ceilings = {p: matmul_rate(torch.float32 if p == "fp32" else torch.bfloat16, args.device)
                for p in precisions}  # fmt: skip
    rates = ", ".join(f"{p} {ceilings[p]:.0f} GFLOP/s" for p in precisions)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {args.device}; "
          f"2048² matmul: {rates}; {args.data} {args.split}, objects {args.obj_ids}",
          flush=True)  # fmt: skip
    head = ("method", "preset", "prec", "batch", "per view", "data s", "step s", "views/s",
            "GFLOP/step", "of matmul", "data share")  # fmt: skip
    print(" ".join(f"{h:>10}" for h in head), f"{'layout':>13} {'code':>8} {'× recipe':>8}",
          flush=True)  # fmt: skip
    groups = ((m, n, p, lay, v) for m in args.methods for n in args.presets for p in precisions
              for lay in args.layouts for v in args.per_view)  # fmt: skip
    codes = (False, True) if args.legacy else (False,)
    for method_name, name, precision, layout, per_view in groups:
        samples = ZoomSampleConfig(per_view=per_view, mask_pixels=per_view,
                                   other_pixels=per_view)  # fmt: skip
        batches = sorted({*args.batch, args.recipe_batch} if args.legacy else set(args.batch))
        steppers = {(batch, legacy): (*stepper(method_name, name, precision, batch, args.data,
                                               args.split, obj_ids, args.device, layout,
                                               samples, legacy), legacy)
                    for batch in batches for legacy in codes}  # fmt: skip
        results = measure(steppers, args.steps, args.rounds)
        views = {key: key[0] / (r["data"] + r["step"]) for key, r in results.items()}
        recipe = views.get((args.recipe_batch, True))
        for (batch, legacy), r in results.items():
            rate = r["gflop"] / r["step"] / ceilings[precision]
            share = r["data"] / (r["data"] + r["step"])
            ratio = f"{views[batch, legacy] / recipe:>8.2f}" if recipe else f"{'':>8}"
            print(f"{method_name:>10} {name:>10} {precision:>10} {batch:>10} {per_view:>10} "
                  f"{r['data']:>10.3f} {r['step']:>10.3f} {views[batch, legacy]:>10.1f} "
                  f"{r['gflop']:>10.1f} {rate:>10.0%} {share:>10.0%} {layout:>13} "
                  f"{'5c6e7e1' if legacy else 'now':>8} {ratio}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
