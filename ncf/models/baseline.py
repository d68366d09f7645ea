"""The paper's 2D-3D baseline (BL-full / BL-visib, paper §4.2, eq. 6–7, DESIGN.md §2).

The same hourglass F and the same MLP sizes as NCF, but the MLP f_BL sees only the
pixel-aligned feature F(p) at a pixel p (no depth, no 3D point) and predicts the object
coordinates y of the surface seen at p and two logits for "the object is at p". Loss:
L = L_y + λ·L_q, with L_y the min over symmetries of the mask-weighted mean Huber on y (as L_y of
NCF with the mask in place of the near-surface indicator) and L_q the softmax cross-entropy.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import LossConfig, ModelConfig
from ncf.models.field import CorrespondenceField, sample_features
from ncf.models.hourglass import StackedHourglass
from ncf.models.losses import LossTerms, symmetric_huber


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
    """Image (B, 3, H, W) in [-1, 1] and reference-camera pixel coordinates (B, N, 2) → one
    :class:`PixelOutput` per hourglass stack."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = StackedHourglass(cfg.encoder)
        self.field = CorrespondenceField(cfg.encoder.channels, cfg.field, out_channels=5)

    def query(self, maps: torch.Tensor, uv: torch.Tensor) -> PixelOutput:
        out = self.field(sample_features(maps, uv, self.cfg.camera))
        return PixelOutput(coords=out[:, :3].transpose(1, 2), logits=out[:, 3:].transpose(1, 2))

    def forward(self, image: torch.Tensor, uv: torch.Tensor) -> list[PixelOutput]:
        return [self.query(maps, uv) for maps in self.encoder(image)]


def baseline_loss(
    outputs: list[PixelOutput], mask: torch.Tensor, coords_sym: torch.Tensor, cfg: LossConfig
) -> LossTerms:
    """The loss of one batch, summed over stacks (``LossTerms.sdf`` holds L_q).

    Args:
        outputs: per stack, predictions at (B, N) pixels.
        mask: (B, N) 1 where the object is at the pixel (full or visible mask), else 0.
        coords_sym: (B, S, N, 3) normalised GT coordinates of the surface seen at each pixel
            under each symmetry (anything where mask is 0).
    """
    weight = mask.to(coords_sym.dtype)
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
