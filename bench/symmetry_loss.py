"""The symmetric coordinate loss (min over an object's symmetry transforms) against the plain
min over every symmetry at once, in the same run: median seconds of loss + backward for a
zoom-mode batch of a continuous-axis object (the can: 315 transforms), and the ratio.

A baseline's batch weighs only its mask pixels (``--weighted`` of the points, 0.5 for 1,024
mask and 1,024 other pixels); an NCF batch its near-surface points. Ours searches the argmin
without a graph, chunk by chunk, on the weighted points only, and differentiates that one
symmetry; the peer materialises the targets of all symmetries and differentiates their min.

    OMP_NUM_THREADS=1 .venv/bin/python bench/symmetry_loss.py [--batch 16] [--points 2048]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
import torch.nn.functional as F

from ncf.geometry.symmetry import symmetry_transforms
from ncf.models.losses import SymmetricTargets, symmetric_huber

DELTA = 0.1


def plain_min(pred: torch.Tensor, coords: torch.Tensor, R: torch.Tensor, t: torch.Tensor,
              weight: torch.Tensor) -> torch.Tensor:  # fmt: skip
    """The min over all S symmetries of the weighted mean Huber, targets (B, S, N, 3) at once."""
    targets = (coords[:, None] - t[None, :, None]) @ R[None]
    per_point = F.huber_loss(pred[:, None].expand_as(targets), targets, reduction="none",
                             delta=DELTA).sum(-1)  # fmt: skip
    return (per_point * weight[:, None]).mean(-1).min(dim=1).values.mean()


def median_seconds(fn, pred: torch.Tensor, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        pred.grad = None
        began = time.perf_counter()
        fn().backward()
        times.append(time.perf_counter() - began)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--points", type=int, default=2048)
    parser.add_argument("--weighted", type=float, default=0.5, help="share of weighted points")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    info = {"symmetries_continuous": [{"axis": [0.0, 0.0, 1.0], "offset": [0.0, 0.0, 0.0]}]}
    R, t = (torch.as_tensor(a, dtype=torch.float32) for a in symmetry_transforms(info))
    gen = torch.Generator().manual_seed(0)
    coords = torch.rand(args.batch, args.points, 3, generator=gen) * 2 - 1
    pred = (torch.rand(args.batch, args.points, 3, generator=gen) * 2 - 1).requires_grad_(True)
    weight = (torch.rand(args.batch, args.points, generator=gen) < args.weighted).float()
    targets = SymmetricTargets.of_transforms(coords, R, t)
    ours = median_seconds(lambda: symmetric_huber(pred, targets, weight, DELTA), pred,
                          args.repeats)  # fmt: skip
    peer = median_seconds(lambda: plain_min(pred, coords, R, t, weight), pred, args.repeats)
    print(f"{len(R)} symmetries, batch {args.batch} × {args.points} points, "
          f"{args.weighted:.0%} weighted, {torch.get_num_threads()} thread(s)")
    print(f"  ours (chunked argmin on the weighted points): {ours:.3f} s")
    print(f"  plain min over every symmetry at once:        {peer:.3f} s")
    print(f"  ratio: {peer / ours:.1f}× faster")


if __name__ == "__main__":
    main()
