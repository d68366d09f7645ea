"""A run's weights stored in float16 (the shipped runs: half the bytes)."""

from __future__ import annotations

from pathlib import Path

import torch
from safetensors import safe_open
from safetensors.torch import save_file

from ncf.bop.files import atomic_path
from ncf.runs.folder import WEIGHTS, _load_safetensors

FLOAT16_MAX = float(torch.finfo(torch.float16).max)


def store_weights_in_float16(path: str | Path) -> int:
    """Rewrites RUN/weights.safetensors with its float32 tensors as float16, atomically,
    keeping its metadata: half the bytes, each value rounded to 11 significant bits (a relative
    change ≤ 2⁻¹¹; an absolute one ≤ 2⁻²⁵ below float16's normal range, 6.1·10⁻⁵). Inference
    loads them into the model's float32 parameters as before, so the field changes by that
    rounding only. A tensor float16 cannot hold (a value beyond ±65504) stays float32, as do
    integer tensors. Returns the bytes saved (0 for a file already stored so)."""
    file = Path(path) / WEIGHTS
    weights = _load_safetensors(file, "weights")
    with safe_open(str(file), "pt") as f:
        metadata = f.metadata()
    halved = {key: v.half() if _fits_float16(v) else v for key, v in weights.items()}
    saved = sum(
        (v.element_size() - h.element_size()) * v.numel()
        for v, h in zip(weights.values(), halved.values(), strict=True)
    )
    if saved:
        with atomic_path(file) as tmp:
            save_file(halved, str(tmp), metadata=metadata)
    return saved


def _fits_float16(value: torch.Tensor) -> bool:
    return value.dtype == torch.float32 and (
        value.numel() == 0 or bool(value.abs().max() <= FLOAT16_MAX)
    )
