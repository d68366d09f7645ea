"""Where a training step's time goes: data preparation, forward, loss, backward, optimizer.

For one method's training recipe on real examples of a BOP split, the median seconds of each
phase of a step over ``--steps`` steps (after a warm-up), its share of the step, the FLOPs of
the forward and of the backward (torch's FLOP counter) and their rates against a large square
matmul's rate in the same precision, measured first in the same run (the ceiling). The forward
ends where the network returns (a forward hook), so "loss" is what the method computes on its
outputs. The data preparation is what one process does per batch without DataLoader workers.

With ``--levers``, the step (data and model, median) of the recipe as it is against the same
step with one lever changed at a time, in the same run, the levers taking turns in
``--rounds`` rounds (a shared machine's load falls on all alike): the step as it was at 5c6e7e1
(bench/legacy.py), fp32 instead of bf16, the network in channels_last, the network through
``torch.compile``.

    OMP_NUM_THREADS=1 .venv/bin/python bench/train_profile.py --data outputs/lmo_real/data \\
        --split val_synth --obj-ids 1,5,6,8,9,10,11,12 [--method ncf] [--preset zoom] \\
        [--batch 16] [--precision auto] [--steps 40] [--rounds 4] [--levers]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from _common import matmul_rate
from legacy import legacy_optimizer, legacy_step
from torch.utils.flop_counter import FlopCounterMode

from ncf.config import TrainConfig, preset
from ncf.methods.base import Targets, resolve_precision
from ncf.methods.registry import METHOD_NAMES, method_of
from ncf.training.loop import make_optimizer

PHASES = ("data", "forward", "loss", "backward", "optimizer")


LEGACY = "5c6e7e1"
LEVERS = ("as is", LEGACY, "fp32", "channels_last", "torch.compile")


def stepper(cfg: TrainConfig, device: str, lever: str = "as is"):
    """(step, flops) for the recipe with ``lever``: ``step(times)`` trains one step on a random
    batch and appends each phase's seconds to ``times`` (warmed up: oneDNN has picked its
    kernels, torch.compile has compiled); ``flops()`` counts one step's GFLOPs of the forward
    (with the loss) and of the backward."""
    model_cfg = preset(cfg.preset)
    method = method_of(cfg.method, model_cfg)
    dataset = method.dataset(cfg, cfg.split, model_cfg, cfg.augment, cfg.seed)
    model_cfg = method.prepare(model_cfg, dataset, cfg)
    model = method.network(model_cfg, len(dataset.objects)).to(device)
    legacy = lever == LEGACY
    optimizer = legacy_optimizer(model, cfg.lr) if legacy else make_optimizer(model, cfg)
    net = model
    if lever == "channels_last":
        net = model.to(memory_format=torch.channels_last)
    elif lever == "torch.compile":
        net = torch.compile(model)
    targets = Targets.of(dataset, torch.device(device))
    rng = np.random.default_rng(0)
    marks: dict[str, float] = {}
    model.register_forward_hook(lambda *_: marks.__setitem__("forward", time.perf_counter()))

    def sync() -> None:
        if device == "cuda":
            torch.cuda.synchronize()

    def batch():
        keys = rng.integers(0, len(dataset), cfg.batch_size)
        return method.collate([dataset[(0, int(i))] for i in keys]).to(device)

    def step(times: dict[str, list[float]]) -> None:
        with legacy_step(legacy):
            timed_step(times)

    def timed_step(times: dict[str, list[float]]) -> None:
        start = time.perf_counter()
        items = batch()
        sync()
        began = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        terms = method.loss(net, items, targets, model_cfg, cfg.precision)
        sync()
        lossed = time.perf_counter()
        terms.total.backward()
        sync()
        backward = time.perf_counter()
        optimizer.step()
        sync()
        end = time.perf_counter()
        forward = marks.get("forward", lossed)  # a compiled network may run no hook
        for name, seconds in zip(PHASES, (began - start, forward - began, lossed - forward,
                                          backward - lossed, end - backward),
                                 strict=True):  # fmt: skip
            times.setdefault(name, []).append(seconds)
        marks.clear()

    def flops() -> dict[str, float]:
        optimizer.zero_grad(set_to_none=True)
        items = batch()
        with FlopCounterMode(display=False) as forward:
            terms = method.loss(model, items, targets, model_cfg, cfg.precision)
        with FlopCounterMode(display=False) as backward:
            terms.total.backward()
        optimizer.step()
        return {"forward": forward.get_total_flops() / 1e9,
                "backward": backward.get_total_flops() / 1e9}  # fmt: skip

    step({})
    return step, flops


def interleaved(steppers: dict, rounds: int, steps: int) -> dict[str, dict[str, list[float]]]:
    """Each stepper's phase times over ``rounds`` rounds of ``steps`` steps, taking turns, so
    that a shared machine's slow and fast minutes fall on all of them alike."""
    times: dict[str, dict[str, list[float]]] = {name: {} for name in steppers}
    for _ in range(rounds):
        for name, (step, _) in steppers.items():
            for _ in range(steps):
                step(times[name])
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a BOP dataset with the split")
    parser.add_argument("--split", default="val_synth")
    parser.add_argument("--obj-ids", default="1")
    parser.add_argument("--method", choices=METHOD_NAMES, default="ncf")
    parser.add_argument("--preset", default="zoom")
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--precision", choices=("fp32", "bf16", "auto"), default="auto")
    parser.add_argument("--steps", type=int, default=40, help="timed steps per lever")
    parser.add_argument("--rounds", type=int, default=4, help="turns the levers take")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--levers", action="store_true", help="the recipe against one lever "
                        "changed at a time (torch.compile takes minutes to compile)")
    args = parser.parse_args()
    precision = resolve_precision(args.precision, torch.device(args.device))
    obj_ids = tuple(int(v) for v in args.obj_ids.split(","))
    cfg = TrainConfig(args.data, args.split, obj_ids, "", preset=args.preset, method=args.method,
                      batch_size=args.batch, optimizer="adam", lr=1e-3, precision=precision,
                      roll_deg=180.0, jitter_scale=0.25)  # fmt: skip
    ceiling = matmul_rate(torch.float32 if precision == "fp32" else torch.bfloat16, args.device)
    levers = LEVERS if args.levers else LEVERS[:1]
    steppers = {}
    for lever in levers:
        changed = cfg if lever != "fp32" else dataclasses.replace(cfg, precision="fp32")
        steppers[lever] = stepper(changed, args.device, lever)
    gflop = steppers["as is"][1]()
    times = interleaved(steppers, args.rounds, max(args.steps // args.rounds, 1))
    medians = {name: float(np.median(values)) for name, values in times["as is"].items()}
    total = sum(medians.values())
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, {args.device}, "
          f"{precision}; 2048² matmul {ceiling:.0f} GFLOP/s; {args.method} {args.preset} batch "
          f"{args.batch} on {args.data} {args.split}: {total:.3f} s per step, "
          f"{args.batch / total:.1f} views/s (medians, {args.rounds} interleaved rounds)")
    print(f"{'phase':>10} {'s':>8} {'share':>7} {'GFLOP':>8} {'GFLOP/s':>8} {'of matmul':>9}")
    for name in PHASES:
        work = gflop.get(name)
        rate = "" if work is None else f"{work:>8.1f} {work / medians[name]:>8.0f} " \
            f"{work / medians[name] / ceiling:>9.0%}"
        print(f"{name:>10} {medians[name]:>8.4f} {medians[name] / total:>7.0%} {rate}")
    if args.levers:
        print(f"{'lever':>14} {'s/step':>8} {'views/s':>8} {'× as is':>8}")
        for lever in levers:
            seconds = sum(float(np.median(v)) for v in times[lever].values())
            print(f"{lever:>14} {seconds:>8.3f} {args.batch / seconds:>8.1f} "
                  f"{total / seconds:>8.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
