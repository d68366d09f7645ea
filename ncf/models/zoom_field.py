"""Zoom-mode NCF: the network on a zoom onto one object instance, one network for several objects.

The same F (stacked hourglass) and f_NCF (the re-concatenating MLP) as the full-image network,
on an S × S zoom (:mod:`ncf.geometry.zoom`). A query point is given by its zoom pixel (u, v) and
its zoom-frame depth relative to the estimated centre in object radii, (z − D) / r; the MLP also
sees the zoom's scale log(D / r), because the depth offset that an apparent size implies grows
with D / r (an object 10 % larger than expected in the zoom is 0.1 · D / r radii nearer). The
outputs are per object (4 channels each: the SDF through tanh and the normalised object
coordinates; 5 with a near-surface head); each query reads its own object's.
"""

from __future__ import annotations

import torch
from torch import nn

from ncf.config import ModelConfig
from ncf.models.field import (
    CorrespondenceField,
    FieldOutput,
    field_channels,
    field_output,
    in_image,
    sample_features,
    select_object,
)
from ncf.models.pyramid import image_encoder

SCALE_CENTRE = 2.5
"""log(D / r) is fed minus this (D / r ≈ 12, the middle of the usual range)."""


class ZoomNCF(nn.Module):
    """image (B, 3, S, S) in [-1, 1] + queries → one :class:`FieldOutput` per stack."""

    def __init__(self, cfg: ModelConfig, num_objects: int = 1) -> None:
        super().__init__()
        if cfg.zoom is None:
            raise ValueError("ZoomNCF needs a ModelConfig with a zoom")
        self.cfg, self.num_objects = cfg, num_objects
        self.channels = field_channels(cfg.loss)
        self.encoder = image_encoder(cfg.encoder)
        self.field = CorrespondenceField(cfg.encoder.channels + 2, cfg.field,
                                         out_channels=self.channels * num_objects)  # fmt: skip

    def query(self, maps: torch.Tensor, uv: torch.Tensor, depth: torch.Tensor,
              scale: torch.Tensor, obj: torch.Tensor) -> FieldOutput:  # fmt: skip
        """The field on maps (B, C, h, w) at zoom pixels uv (B, N, 2) with depth offsets
        (B, N) in object radii, zoom scales (B,) log(D / r) and object indices (B,)."""
        size = self.cfg.image_size
        features = sample_features(maps, uv, size)
        n = uv.shape[1]
        extra = torch.stack([depth, (scale - SCALE_CENTRE)[:, None].expand(-1, n)], dim=1)
        out = self.field(torch.cat([features, extra.to(features.dtype)], dim=1))
        out = select_object(out, obj, self.channels)  # (B, 4 or 5, N)
        return field_output(out, in_image(uv, size), self.cfg.loss.sdf_scale)

    def forward(self, image, uv, depth, scale, obj) -> list[FieldOutput]:
        return [self.query(maps, uv, depth, scale, obj) for maps in self.encoder(image)]
