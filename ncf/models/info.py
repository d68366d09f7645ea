"""Sizes of a preset: parameters and GFLOPs (features per image, MLP per 1,000 query points)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.utils.flop_counter import FlopCounterMode

from ncf.config import PRESETS, ModelConfig
from ncf.models.field import NCF
from ncf.models.zoom_field import ZoomNCF


@dataclass(frozen=True)
class NetworkSize:
    encoder_parameters: int
    field_parameters: int
    encoder_gflops_per_image: float
    field_gflops_per_1k_points: float


def network_size(cfg: ModelConfig) -> NetworkSize:
    """Counts with torch's FLOP counter (a multiply-add is 2 FLOPs) on one input image."""
    width, height = cfg.image_size
    model = (ZoomNCF(cfg) if cfg.zoom is not None else NCF(cfg)).eval()
    image = torch.zeros(1, 3, height, width)
    with torch.no_grad():
        with FlopCounterMode(display=False) as counter:
            maps = model.encoder(image)
        encoder_flops = counter.get_total_flops()
        with FlopCounterMode(display=False) as counter:
            if cfg.zoom is not None:
                uv = torch.full((1, 1000, 2), width / 2.0)
                zeros = torch.zeros(1, 1000), torch.zeros(1), torch.zeros(1, dtype=torch.long)
                model.query(maps[-1], uv, *zeros)
            else:
                points = torch.zeros(1, 1000, 3)
                points[..., 2] = 800.0
                model.query(maps[-1], points)
        field_flops = counter.get_total_flops()
    return NetworkSize(
        encoder_parameters=sum(p.numel() for p in model.encoder.parameters()),
        field_parameters=sum(p.numel() for p in model.field.parameters()),
        encoder_gflops_per_image=encoder_flops / 1e9,
        field_gflops_per_1k_points=field_flops / 1e9,
    )


def describe(preset: str) -> str:
    """The lines ``ncf info`` prints for a preset; KeyError naming the presets if unknown."""
    if preset not in PRESETS:
        raise KeyError(f"unknown {preset!r}; choose from {', '.join(PRESETS)}")
    cfg = PRESETS[preset]
    size = network_size(cfg)
    enc = cfg.encoder
    width, height = cfg.image_size
    if cfg.zoom is not None:
        camera = f"zoom {width}×{height} (the bounding sphere spans {cfg.zoom.fill:.0%})"
        inputs = enc.channels + 2
    else:
        camera = f"reference camera {width}×{height}, f = {cfg.camera.focal:g} px"
        inputs = enc.channels + 1
    widths = " → ".join(str(c) for c in (inputs, *cfg.field.hidden, 4))
    return "\n".join([
        f"preset {preset}: {camera}",
        f"  features F: {enc.stacks} stacks × depth {enc.depth}, {enc.channels} channels — "
        f"{size.encoder_parameters / 1e6:.2f} M parameters, "
        f"{size.encoder_gflops_per_image:.1f} GFLOPs per image",
        f"  field f_NCF: {widths} — {size.field_parameters / 1e6:.2f} M parameters, "
        f"{size.field_gflops_per_1k_points:.2f} GFLOPs per 1,000 query points",
    ])  # fmt: skip
