"""The paper's 2D-3D baseline (BL-full / BL-visib, paper §4.2, eq. 6–7).

The same hourglass F and the same MLP sizes as NCF, but the MLP f_BL sees only the
pixel-aligned feature F(p) at a pixel p (no depth, no 3D point) and predicts the object
coordinates y of the surface seen at p and two logits for "the object is at p". Loss:
L = L_y + λ·L_q, with L_y the min over symmetries of the mask-weighted mean Huber on y (as L_y of
NCF with the mask in place of the near-surface indicator) and L_q the softmax cross-entropy. On a
full image (the reference camera) or on a zoom; with several objects, one head per object.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import LossConfig, ModelConfig
from ncf.models.field import CorrespondenceField, sample_features, select_object
from ncf.models.losses import LossTerms, symmetric_huber
from ncf.models.pyramid import image_encoder

PIXEL_CHANNELS = 5
"""Per object: 3 coordinates and 2 logits."""


@dataclass
class PixelOutput:
    """Per pixel: coords (B, N, 3) normalised object coordinates; logits (B, N, 2) for
    (background, object)."""

    coords: torch.Tensor
    logits: torch.Tensor

    def probability(self) -> torch.Tensor:
        """(B, N) q, the probability that the object is at the pixel."""
        return torch.softmax(self.logits.float(), dim=-1)[..., 1]


class Baseline(nn.Module):
    """Image (B, 3, H, W) in [-1, 1] and pixel coordinates (B, N, 2) of that image → one
    :class:`PixelOutput` per hourglass stack."""

    def __init__(self, cfg: ModelConfig, num_objects: int = 1) -> None:
        super().__init__()
        self.cfg, self.num_objects = cfg, num_objects
        self.encoder = image_encoder(cfg.encoder)
        self.field = CorrespondenceField(cfg.encoder.channels, cfg.field,
                                         out_channels=PIXEL_CHANNELS * num_objects)  # fmt: skip

    def query(self, maps: torch.Tensor, uv: torch.Tensor, obj: torch.Tensor | None = None
              ) -> PixelOutput:  # fmt: skip
        """The head on maps (B, C, h, w) at pixels uv (B, N, 2); obj (B,) object indices (None:
        object 0)."""
        out = self.field(sample_features(maps, uv, self.cfg.image_size))
        if self.num_objects > 1:
            if obj is None:
                obj = torch.zeros(len(uv), dtype=torch.long, device=uv.device)
            out = select_object(out, obj, PIXEL_CHANNELS)
        return PixelOutput(coords=out[:, :3].transpose(1, 2), logits=out[:, 3:].transpose(1, 2))

    def forward(self, image: torch.Tensor, uv: torch.Tensor, obj: torch.Tensor | None = None
                ) -> list[PixelOutput]:  # fmt: skip
        return [self.query(maps, uv, obj) for maps in self.encoder(image)]


def baseline_loss(
    outputs: list[PixelOutput], mask: torch.Tensor, coords_sym, cfg: LossConfig
) -> LossTerms:
    """The loss of one batch, summed over stacks (``LossTerms.sdf`` holds L_q).

    Args:
        outputs: per stack, predictions at (B, N) pixels.
        mask: (B, N) 1 where the object is at the pixel (full or visible mask), else 0.
        coords_sym: normalised GT coordinates of the surface seen at each pixel under each
            symmetry (anything where mask is 0).
    """
    weight = mask.float()
    coords_total = class_total = 0.0
    for out in outputs:
        coords_total = coords_total + symmetric_huber(
            out.coords, coords_sym, weight, cfg.huber_delta
        )
        class_total = class_total + F.cross_entropy(
            out.logits.reshape(-1, 2).float(), mask.reshape(-1).long()
        )
    return LossTerms(
        total=coords_total + cfg.sdf_weight * class_total, coords=coords_total, sdf=class_total
    )
