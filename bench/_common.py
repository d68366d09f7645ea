"""Helpers shared by the benchmarks."""

from __future__ import annotations

import time

import numpy as np
import torch


def matmul_rate(dtype: torch.dtype, device: str, n: int = 2048, repeats: int = 10) -> float:
    """GFLOP/s of an n × n matmul, median of ``repeats``: the machine's ceiling in the same run."""
    a = torch.randn(n, n, device=device, dtype=dtype)
    b = torch.randn(n, n, device=device, dtype=dtype)
    a @ b
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        a @ b
        if device == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return 2 * n**3 / np.median(times) / 1e9
