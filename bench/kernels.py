"""The hourglass's resampling as matmuls against PyTorch's kernels, forward and backward; and
the ImageNet backbone's depthwise convolutions in each precision and layout.

For each shape, the median time of ``upsample_bicubic`` (2× up, align_corners) against
``F.interpolate(mode="bicubic")`` and of ``avg_pool_half``'s matmuls against
``F.avg_pool2d(2)`` (the matmuls are forced at every size here, to show where
``MATMUL_POOL_SIDES`` come from), on bf16 inputs as under the training's autocast.

With ``--depthwise``: the depthwise convolutions of EfficientNet-Lite0 that take most of a
``zoom-lite0`` training step (their input shapes at batch 16, padded as "SAME" pads them),
forward and backward, in bfloat16 and float32, on channels-first and channels-last maps: why
:func:`ncf.models.pyramid.backbone_stages` runs the backbone in float32 channels-last.

    OMP_NUM_THREADS=1 .venv/bin/python bench/kernels.py [--repeats 20] [--depthwise]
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


#: (input shape, kernel, stride) of Lite0's depthwise convolutions in a 64 × 64 zoom's step.
DEPTHWISE = (((16, 32, 66, 66), 3, 1), ((16, 96, 33, 33), 3, 2), ((16, 144, 19, 19), 5, 2),
             ((16, 240, 9, 9), 3, 2), ((16, 480, 8, 8), 5, 1), ((16, 672, 8, 8), 5, 1),
             ((16, 672, 7, 7), 5, 2), ((16, 1152, 6, 6), 5, 1))  # fmt: skip


def depthwise(repeats: int) -> None:
    """Forward and backward (input and weight gradients) of each :data:`DEPTHWISE` shape."""
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads; depthwise convolution, "
          f"forward and backward, median of {repeats} (ms)")  # fmt: skip
    columns = [(dtype, layout) for dtype in (torch.bfloat16, torch.float32)
               for layout in (torch.contiguous_format, torch.channels_last)]  # fmt: skip
    names = [("bf16" if d == torch.bfloat16 else "fp32")
             + (" CF" if lay == torch.contiguous_format else " CL") for d, lay in columns]
    print(f"{'input (B, C, h, w)':>20} {'k':>2} {'s':>2} " + " ".join(f"{n:>9}" for n in names)
          + f" {'bf16 CF ÷ fp32 CL':>18}")  # fmt: skip
    for shape, kernel, stride in DEPTHWISE:
        times = []
        for dtype, layout in columns:
            x = torch.randn(*shape).to(dtype).contiguous(memory_format=layout).requires_grad_()
            w = torch.randn(shape[1], 1, kernel, kernel).to(dtype).requires_grad_()

            def step(x=x, w=w, stride=stride, groups=shape[1]) -> None:
                x.grad = w.grad = None
                out = F.conv2d(x, w, stride=stride, groups=groups)
                out.backward(torch.ones_like(out))

            times.append(seconds(step, repeats))
        print(f"{shape!s:>20} {kernel:>2} {stride:>2} "
              + " ".join(f"{1e3 * t:>9.2f}" for t in times)
              + f" {times[0] / times[3]:>18.1f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--depthwise", action="store_true",
                        help="the backbone's depthwise convolutions instead")  # fmt: skip
    args = parser.parse_args()
    if args.depthwise:
        depthwise(args.repeats)
        return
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
