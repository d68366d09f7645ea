"""Object-centric NCF: the network on a zoomed crop, one network for several objects.

The same F (stacked hourglass) and f_NCF (the re-concatenating MLP) as the full-image network,
on an S × S zoom (:mod:`ncf.geometry.zoom`). A query point is given by its zoom pixel (u, v) and
its zoom-frame depth relative to the estimated centre, in object radii, (z − D) / r; the MLP
also sees the zoom's scale log(D / r), because the depth residual that an apparent size implies
is proportional to D / r. Outputs are per object (4 channels each: SDF through tanh, and the
normalised object coordinates); each query reads its own object's.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import EncoderConfig, FieldConfig, LossConfig
from ncf.models.field import CorrespondenceField, FieldOutput
from ncf.models.hourglass import StackedHourglass

SCALE_CENTRE = 2.5
"""log(D / r) is fed minus this (D / r ≈ 12, the middle of the usual range)."""


class ZoomNCF(nn.Module):
    """image (B, 3, S, S) in [-1, 1] + queries → one :class:`FieldOutput` per stack."""

    def __init__(self, encoder: EncoderConfig, field: FieldConfig, loss: LossConfig, size: int,
                 num_objects: int = 1) -> None:  # fmt: skip
        super().__init__()
        self.size, self.num_objects, self.loss_cfg = size, num_objects, loss
        self.encoder = StackedHourglass(encoder)
        self.field = CorrespondenceField(encoder.channels + 2, field, out_channels=4 * num_objects)

    def query(self, maps: torch.Tensor, uv: torch.Tensor, depth: torch.Tensor,
              scale: torch.Tensor, obj: torch.Tensor) -> FieldOutput:  # fmt: skip
        """The field on maps (B, C, h, w) at zoom pixels uv (B, N, 2) with depth offsets
        (B, N) in radii, zoom scales (B,) log(D / r) and object indices (B,)."""
        size = self.size
        grid = uv * (2.0 / size) - 1.0
        features = F.grid_sample(maps, grid[:, :, None, :], align_corners=False,
                                 padding_mode="zeros")[..., 0]  # fmt: skip
        n = uv.shape[1]
        extra = torch.stack([depth, (scale - SCALE_CENTRE)[:, None].expand(-1, n)], dim=1)
        out = self.field(torch.cat([features, extra.to(features.dtype)], dim=1))  # (B, 4K, N)
        out = out.view(out.shape[0], self.num_objects, 4, n)
        out = out[torch.arange(out.shape[0], device=out.device), obj]  # (B, 4, N)
        inside = (uv >= 0).all(-1) & (uv < size).all(-1)
        clamp_scale = self.loss_cfg.sdf_scale
        sdf = torch.tanh(out[:, 0]) * clamp_scale
        sdf = torch.where(inside, sdf, torch.full_like(sdf, clamp_scale))
        return FieldOutput(sdf=sdf, coords=out[:, 1:].transpose(1, 2), inside=inside)

    def forward(self, image, uv, depth, scale, obj) -> list[FieldOutput]:
        return [self.query(maps, uv, depth, scale, obj) for maps in self.encoder(image)]
