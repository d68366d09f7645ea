"""The 2D detection stage: CenterNet's idea on the stacked hourglass F (or on ImageNet features,
:mod:`ncf.models.pyramid`), one network for all objects of a dataset.

At stride 4 the head predicts, per object, a heatmap whose peaks are box centres, and per cell a
box size (log width, log height, pixels of the network's input) and the centre's sub-cell offset.
Loss (Zhou et al., "Objects as Points", 2019): the penalty-reduced focal loss on the heatmaps
(targets: a Gaussian around each box centre) plus L1 on size and offset at the centre cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import ModelConfig
from ncf.models.losses import LossTerms
from ncf.models.pyramid import image_encoder

STRIDE = 4
PRIOR = 0.1
"""The heatmap logits start at this probability (CenterNet's bias init), so the focal loss
does not begin with every cell a confident positive."""


@dataclass
class DetectorOutput:
    """heat (B, K, h, w) logits; size (B, 2, h, w) log(w, h) px; offset (B, 2, h, w) cells."""

    heat: torch.Tensor
    size: torch.Tensor
    offset: torch.Tensor


class Detector(nn.Module):
    """image (B, 3, H, W) in [-1, 1] → one :class:`DetectorOutput` per stack."""

    def __init__(self, cfg: ModelConfig, num_objects: int) -> None:
        super().__init__()
        self.cfg, self.num_objects = cfg, num_objects
        self.encoder = image_encoder(cfg.encoder)
        c = cfg.encoder.channels
        self.head = nn.Sequential(nn.Conv2d(c, c, 3, padding=1), nn.ReLU(),
                                  nn.Conv2d(c, num_objects + 4, 1))  # fmt: skip
        with torch.no_grad():
            self.head[-1].bias[:num_objects] = float(torch.logit(torch.tensor(PRIOR)))

    def decode_maps(self, maps: torch.Tensor) -> DetectorOutput:
        out = self.head(maps)
        k = self.num_objects
        return DetectorOutput(out[:, :k], out[:, k : k + 2], out[:, k + 2 :])

    def forward(self, image: torch.Tensor) -> list[DetectorOutput]:
        return [self.decode_maps(maps) for maps in self.encoder(image)]


def focal_loss(logits: torch.Tensor, target: torch.Tensor, alpha: float = 2.0,
               beta: float = 4.0) -> torch.Tensor:  # fmt: skip
    """CenterNet's penalty-reduced focal loss, normalised by the number of centres.

    Args:
        logits: (B, K, h, w); target: (B, K, h, w) in [0, 1], exactly 1 at the centres.
    """
    p = torch.sigmoid(logits.float()).clamp(1e-4, 1 - 1e-4)
    centre = target >= 1.0
    positive = -((1 - p) ** alpha) * torch.log(p) * centre
    negative = -((1 - target) ** beta) * (p**alpha) * torch.log(1 - p) * ~centre
    return (positive.sum() + negative.sum()) / centre.sum().clamp_min(1)


def detector_loss(outputs: list[DetectorOutput], heat: torch.Tensor, size: torch.Tensor,
                  offset: torch.Tensor, mask: torch.Tensor) -> LossTerms:  # fmt: skip
    """The loss of one batch, summed over stacks (``LossTerms.coords`` holds the heatmap term,
    ``LossTerms.sdf`` the box term).

    Args:
        heat: (B, K, h, w) target heatmaps; size, offset: (B, 2, h, w) targets at the centre
            cells; mask: (B, h, w) 1 at the centre cells.
    """
    heat_total = box_total = 0.0
    weight = mask[:, None].float()
    count = weight.sum().clamp_min(1)
    for out in outputs:
        heat_total = heat_total + focal_loss(out.heat, heat)
        box = (F.l1_loss(out.size.float(), size, reduction="none")
               + F.l1_loss(out.offset.float(), offset, reduction="none"))  # fmt: skip
        box_total = box_total + (box * weight).sum() / count
    return LossTerms(total=heat_total + box_total, coords=heat_total, sdf=box_total)
