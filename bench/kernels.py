"""The hourglass's resampling as matmuls against PyTorch's kernels, forward and backward.

For each shape, the median time of ``upsample_bicubic`` (2× up, align_corners) against
``F.interpolate(mode="bicubic")`` and of ``avg_pool_half``'s matmuls against
``F.avg_pool2d(2)`` (the matmuls are forced at every size here, to show where
``MATMUL_POOL_SIDES`` come from), on bf16 inputs as under the training's autocast.

    OMP_NUM_THREADS=1 .venv/bin/python bench/kernels.py [--repeats 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
import torch.nn.functional as F

from ncf.models.hourglass import pool_by_matmuls, upsample_bicubic

SHAPES = ((16, 64, 4, 4), (16, 64, 8, 8), (16, 32, 16, 16), (16, 32, 32, 32), (4, 256, 30, 40),
          (4, 256, 64, 64), (4, 128, 120, 160))  # fmt: skip


def seconds(step, repeats: int) -> float:
    """Median seconds of ``step()`` over ``repeats`` calls after one warm-up."""
    step()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        step()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def forward_backward(function, x: torch.Tensor):
    def step() -> None:
        x.grad = None
        out = function(x)
        out.backward(torch.ones_like(out))

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; bf16 inputs, forward "
          f"and backward, median of {args.repeats} (ms)")  # fmt: skip
    print(f"{'shape (B, C, h, w)':>22} {'bicubic':>9} {'matmuls':>9} {'×':>6} "
          f"{'avg pool':>9} {'matmuls':>9} {'×':>6}")  # fmt: skip
    for shape in SHAPES:
        x = torch.randn(*shape).bfloat16().requires_grad_()
        up = tuple(2 * s for s in shape[-2:])
        theirs = seconds(forward_backward(
            lambda v, up=up: F.interpolate(v, size=up, mode="bicubic", align_corners=True), x),
            args.repeats)  # fmt: skip
        ours = seconds(forward_backward(lambda v, up=up: upsample_bicubic(v, up), x),
                       args.repeats)  # fmt: skip
        pool = seconds(forward_backward(lambda v: F.avg_pool2d(v, 2, stride=2), x), args.repeats)
        pooled = seconds(forward_backward(pool_by_matmuls, x), args.repeats)
        print(f"{shape!s:>22} {1e3 * theirs:>9.2f} {1e3 * ours:>9.2f} {theirs / ours:>6.1f} "
              f"{1e3 * pool:>9.2f} {1e3 * pooled:>9.2f} {pool / pooled:>6.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
