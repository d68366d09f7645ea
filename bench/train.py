"""Training speed per preset and precision, against the machine's matmul rate in the same run.

For each preset (tiny, small, paper) and precision (fp32, bf16 autocast): the median time of a
training step (forward of all stacks, the loss, backward, RMSProp) on a batch of 4 reference
images with the paper's 5,000 query points each; the FLOPs of one step counted by torch's FLOP
counter; and the achieved FLOP rate as a share of a large square matmul's rate in that
precision, measured here first. The step runs on random inputs; with ``--data`` the script also
times the preparation of one training example from that BOP dataset (read, remap, augment,
query points and their ray SDFs for NCF; pixels, mask and ray-cast coordinates for the
baseline) and prints a batch's worth of it as a share of the model step: that is what a
DataLoader worker must keep up with.

    .venv/bin/python bench/train.py [--presets tiny small paper] [--steps 3] [--device cpu]
        [--data DATASET --split train_synth --obj-id 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from _common import matmul_rate
from torch.utils.flop_counter import FlopCounterMode

from ncf.config import preset
from ncf.models.field import NCF
from ncf.models.losses import ncf_loss, symmetric_targets


def step_fn(name: str, precision: str, device: str, batch: int = 4, points: int = 5000):
    cfg = preset(name)
    model = NCF(cfg).to(device)
    optimizer = torch.optim.RMSprop(model.parameters(), lr=1e-4)
    image = torch.rand(batch, 3, cfg.camera.height, cfg.camera.width, device=device) * 2 - 1
    pts = torch.randn(batch, points, 3, device=device) * 40 + torch.tensor(
        [0.0, 0, 700], device=device
    )
    sdf = torch.randn(batch, points, device=device) * 5
    eye, zero = torch.eye(3, device=device)[None], torch.zeros(1, 3, device=device)
    coords = symmetric_targets(torch.rand(batch, points, 3, device=device) - 0.5, eye, zero)

    def step() -> None:
        optimizer.zero_grad(set_to_none=True)
        with torch.autocast(device, dtype=torch.bfloat16, enabled=precision == "bf16"):
            outputs = model(image, pts)
        for out in outputs:
            out.sdf, out.coords = out.sdf.float(), out.coords.float()
        ncf_loss(outputs, sdf, coords, cfg.loss).total.backward()
        optimizer.step()
        if device == "cuda":
            torch.cuda.synchronize()

    return step


def data_seconds(name: str, method: str, data: str, split: str, obj_id: int, count: int = 20):
    """Median seconds to prepare one training example (one process, one thread)."""
    from ncf.config import SampleConfig
    from ncf.methods.registry import METHODS

    dataset = METHODS[method].dataset(data, split, obj_id, preset(name), SampleConfig(), True, 0)
    dataset[0]  # the first item pays for imports and caches
    times = []
    for index in range(1, min(count, len(dataset) - 1) + 1):
        start = time.perf_counter()
        dataset[index]
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["tiny", "small", "paper"])
    parser.add_argument("--steps", type=int, default=3, help="timed steps per configuration")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--data", help="a BOP dataset to time the data preparation on")
    parser.add_argument("--split", default="train_synth")
    parser.add_argument("--obj-id", type=int, default=1)
    args = parser.parse_args()
    ceilings = {p: matmul_rate(torch.float32 if p == "fp32" else torch.bfloat16, args.device)
                for p in ("fp32", "bf16")}  # fmt: skip
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, {args.device}; "
        f"2048² matmul: fp32 {ceilings['fp32']:.0f} GFLOP/s, bf16 {ceilings['bf16']:.0f} GFLOP/s"
    )
    print(f"{'preset':>7} {'precision':>9} {'s/step':>8} {'images/s':>9} {'GFLOP/step':>11} "
          f"{'GFLOP/s':>8} {'of matmul':>10}")  # fmt: skip
    steps = {}
    for name in args.presets:
        for precision in ("fp32", "bf16"):
            step = step_fn(name, precision, args.device)
            with FlopCounterMode(display=False) as counter:
                step()
            flops = counter.get_total_flops() / 1e9
            times = []
            for _ in range(args.steps):
                start = time.perf_counter()
                step()
                times.append(time.perf_counter() - start)
            seconds = float(np.median(times))
            rate = flops / seconds
            print(f"{name:>7} {precision:>9} {seconds:>8.3f} {4 / seconds:>9.2f} {flops:>11.1f} "
                  f"{rate:>8.0f} {rate / ceilings[precision]:>9.0%}")  # fmt: skip
            steps[name, precision] = seconds
    if args.data:
        print(f"\ndata preparation on {args.data} ({args.split}, obj {args.obj_id}), one thread:")
        print(f"{'preset':>7} {'method':>8} {'s/example':>10} {'batch of 4 / bf16 step':>23}")
        for name in args.presets:
            for method in ("ncf", "bl-full"):
                seconds = data_seconds(name, method, args.data, args.split, args.obj_id)
                share = 4 * seconds / steps[name, "bf16"]
                print(f"{name:>7} {method:>8} {seconds:>10.4f} {share:>22.1f}×")


if __name__ == "__main__":
    main()
