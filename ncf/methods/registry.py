"""What differs between NCF and the 2D-3D baselines in training: data, network, loss, errors.

``METHODS[name]`` for name in ncf, bl-full, bl-visib; the training loop (train.py) is the same
for all three.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ncf.config import ModelConfig, SampleConfig
from ncf.datasets.instances import Batch, ObjectInstances, collate
from ncf.datasets.pixels import PixelBatch, PixelInstances, collate_pixels
from ncf.models.baseline import Baseline, baseline_loss
from ncf.models.field import NCF
from ncf.models.losses import LossTerms, ncf_loss, symmetric_targets


@dataclass(frozen=True)
class Method:
    name: str
    mask: str | None
    """None for NCF; full or visib: the GT mask the baseline learns."""

    def dataset(self, root: str, split: str, obj_id: int, model_cfg: ModelConfig,
                samples: SampleConfig, augment: bool, seed: int,
                roll_deg: float = 0.0) -> ObjectInstances:  # fmt: skip
        if self.mask is None:
            return ObjectInstances(root, split, obj_id, model_cfg, samples, augment, seed,
                                   roll_deg)  # fmt: skip
        return PixelInstances(
            root, split, obj_id, model_cfg, samples, augment, seed, roll_deg, mask=self.mask
        )

    def model(self, model_cfg: ModelConfig) -> torch.nn.Module:
        return NCF(model_cfg) if self.mask is None else Baseline(model_cfg)

    def collate(self, items: list[dict]) -> Batch | PixelBatch:
        return collate(items) if self.mask is None else collate_pixels(items)

    def loss(self, net, batch, targets, model_cfg: ModelConfig, precision: str) -> LossTerms:
        """Forward (bf16 autocast when asked) and the method's loss in fp32."""
        device_type = batch.image.device.type
        with torch.autocast(device_type, dtype=torch.bfloat16, enabled=precision == "bf16"):
            outputs = net(batch.image, batch.pts_cam if self.mask is None else batch.uv)
        if self.mask is None:
            for out in outputs:
                out.sdf, out.coords = out.sdf.float(), out.coords.float()
            return ncf_loss(outputs, batch.sdf, targets(batch.coords_mm), model_cfg.loss)
        for out in outputs:
            out.coords, out.logits = out.coords.float(), out.logits.float()
        return baseline_loss(outputs, batch.mask, targets(batch.coords_mm), model_cfg.loss)

    @torch.no_grad()
    def errors(self, model, batch, targets, model_cfg: ModelConfig) -> dict[str, list[float]]:
        """Per example, last stack: ``coord_error_mm`` — mean ‖ŷ − ȳ^S‖ over the points that
        have coordinates (near-surface points for NCF, mask pixels for the baseline) for the
        best symmetry S — and ``sdf_error_mm`` (NCF: mean |clamp(ŝ) − clamp(s)|) or
        ``mask_error`` (baseline: share of pixels with (q > 0.5) ≠ mask)."""
        if self.mask is None:
            out = model(batch.image, batch.pts_cam)[-1]
            weight = batch.sdf.abs() < model_cfg.loss.sdf_clamp
        else:
            out = model(batch.image, batch.uv)[-1]
            weight = batch.mask > 0.5
        pred_mm = out.coords.float() * targets.half + targets.centre  # (B, N, 3)
        sym_mm = symmetric_targets(batch.coords_mm, targets.R, targets.t)  # (B, S, N, 3)
        dist = (pred_mm[:, None] - sym_mm).norm(dim=-1)  # (B, S, N)
        per_sym = (dist * weight[:, None]).sum(-1) / weight.sum(-1).clamp_min(1)[:, None]
        errors = {"coord_error_mm": per_sym.min(dim=1).values.tolist()}
        if self.mask is None:
            clamp = model_cfg.loss.sdf_clamp
            sdf_pred = out.sdf.float().clamp(-clamp, clamp)
            errors["sdf_error_mm"] = (
                (sdf_pred - batch.sdf.clamp(-clamp, clamp)).abs().mean(-1).tolist()
            )
        else:
            wrong = (out.probability() > 0.5) != weight
            errors["mask_error"] = wrong.float().mean(-1).tolist()
        return errors


METHODS = {
    "ncf": Method("ncf", None),
    "bl-full": Method("bl-full", "full"),
    "bl-visib": Method("bl-visib", "visib"),
}
