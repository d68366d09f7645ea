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
        [--precisions fp32 bf16] [--layouts contiguous channels_last] [--per-view 1024 4096]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from _common import matmul_rate
from torch.utils.flop_counter import FlopCounterMode

from ncf.config import TrainConfig, ZoomSampleConfig, preset
from ncf.methods.base import Targets, native_bf16
from ncf.methods.registry import METHOD_NAMES, method_of


def measure(method_name: str, name: str, precision: str, batch: int, data: str, split: str,
            obj_ids, steps: int, device: str = "cpu", layout: str = "contiguous",
            samples: ZoomSampleConfig | None = None) -> dict:  # fmt: skip
    """Median seconds of data preparation and of the model step for one batch, the network's
    weights in ``layout`` (contiguous or channels_last), zoom mode's examples drawn by
    ``samples``."""
    cfg = TrainConfig(data, split, obj_ids, "", preset=name, batch_size=batch,
                      zoom_samples=samples or ZoomSampleConfig())  # fmt: skip
    model_cfg = preset(name)
    method = method_of(method_name, model_cfg)
    dataset = method.dataset(cfg, split, model_cfg, True, 0)
    model_cfg = method.prepare(model_cfg, dataset, cfg)
    model = method.network(model_cfg, len(dataset.objects)).to(device)
    if layout == "channels_last":
        model = model.to(memory_format=torch.channels_last)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    targets = Targets.of(dataset, torch.device(device))
    rng = np.random.default_rng(0)

    def prepare():
        return method.collate([dataset[(0, int(i))] for i in rng.integers(0, len(dataset), batch)])

    def step(items) -> None:
        optimizer.zero_grad(set_to_none=True)
        method.loss(model, items.to(device), targets, model_cfg, precision).total.backward()
        optimizer.step()

    step(prepare())  # warm-up
    with FlopCounterMode(display=False) as counter:
        step(prepare())
    data_times, step_times = [], []
    for _ in range(steps):
        start = time.perf_counter()
        items = prepare()
        data_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        step(items)
        step_times.append(time.perf_counter() - start)
    return {"data": float(np.median(data_times)), "step": float(np.median(step_times)),
            "gflop": counter.get_total_flops() / 1e9}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="a BOP dataset with the split")
    parser.add_argument("--split", default="train_synth")
    parser.add_argument("--obj-ids", default="1")
    pose_methods = [name for name in METHOD_NAMES if name != "detector"]
    parser.add_argument("--methods", nargs="+", choices=pose_methods, default=["ncf"])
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
    print(" ".join(f"{h:>10}" for h in head), f"{'layout':>13}", flush=True)
    configurations = ((m, n, p, lay, b, v) for m in args.methods for n in args.presets
                      for p in precisions for lay in args.layouts for b in args.batch
                      for v in args.per_view)  # fmt: skip
    for method_name, name, precision, layout, batch, per_view in configurations:
        samples = ZoomSampleConfig(per_view=per_view, mask_pixels=per_view,
                                   other_pixels=per_view)  # fmt: skip
        r = measure(method_name, name, precision, batch, args.data, args.split, obj_ids,
                    args.steps, args.device, layout, samples)  # fmt: skip
        views = batch / (r["data"] + r["step"])
        rate = r["gflop"] / r["step"] / ceilings[precision]
        share = r["data"] / (r["data"] + r["step"])
        print(f"{method_name:>10} {name:>10} {precision:>10} {batch:>10} {per_view:>10} "
              f"{r['data']:>10.3f} {r['step']:>10.3f} {views:>10.1f} {r['gflop']:>10.1f} "
              f"{rate:>10.0%} {share:>10.0%} {layout:>13}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
