"""The training step as it was before the speed work of 2026-12-25 (commit 5c6e7e1): the peer
that a faster step is measured against in the same run (``bench/train.py --legacy``,
``bench/train_profile.py --levers``).

Only what changed the step's speed and not its function is restored here:
- the field's 1×1 layers let autocast cast their strided float32 input again in every layer
  (now: one cast and one contiguous copy, :class:`ncf.models.field.CorrespondenceField`);
- the hourglass upsamples with PyTorch's bicubic kernel and pools with its average-pooling
  kernel (now: two matmuls each, :func:`ncf.models.hourglass.upsample_bicubic` and
  :func:`ncf.models.hourglass.avg_pool_half`);
- Adam runs its multi-tensor ("foreach") implementation (now: the fused one);
- the ImageNet backbone (presets ``*-lite0``) runs under the step's autocast, in bfloat16 on
  channels-first maps (now, on a CPU: float32 on channels-last maps,
  :func:`ncf.models.pyramid.backbone_stages`).
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn.functional as F

import ncf.models.field as field_module
import ncf.models.hourglass as hourglass_module
import ncf.models.pyramid as pyramid_module

_FORWARD = field_module.CorrespondenceField.forward
_UPSAMPLE = hourglass_module.upsample_bicubic
_POOL = hourglass_module.avg_pool_half
_STAGES = pyramid_module.backbone_stages


def _field_forward(self, x: torch.Tensor) -> torch.Tensor:
    xt = x.transpose(1, 2)
    width = xt.shape[-1]
    y = xt
    for i, layer in enumerate(self.layers):
        weight = layer.weight[..., 0]
        if i == 0:
            y = F.linear(y, weight, layer.bias)
        else:
            y = F.linear(y, weight[:, :-width], layer.bias) + F.linear(xt, weight[:, -width:])
        if i < len(self.layers) - 1:
            y = F.leaky_relu(y, self.slope)
    return y.transpose(1, 2)


def _upsample(x: torch.Tensor, size) -> torch.Tensor:
    return F.interpolate(x, size=tuple(size), mode="bicubic", align_corners=True)


def _pool(x: torch.Tensor) -> torch.Tensor:
    return F.avg_pool2d(x, 2, stride=2)


def _stages(backbone, image: torch.Tensor) -> list[torch.Tensor]:
    stages = backbone.features(image)
    return [stages[i] for i in pyramid_module.STAGES]


@contextlib.contextmanager
def legacy_step(active: bool = True):
    """Inside, the network's forward (and so its backward) runs as it did at 5c6e7e1."""
    if not active:
        yield
        return
    field_module.CorrespondenceField.forward = _field_forward
    hourglass_module.upsample_bicubic = _upsample
    hourglass_module.avg_pool_half = _pool
    pyramid_module.backbone_stages = _stages
    try:
        yield
    finally:
        field_module.CorrespondenceField.forward = _FORWARD
        hourglass_module.upsample_bicubic = _UPSAMPLE
        hourglass_module.avg_pool_half = _POOL
        pyramid_module.backbone_stages = _STAGES


def legacy_optimizer(model: torch.nn.Module, lr: float) -> torch.optim.Optimizer:
    """Adam as the recipe made it at 5c6e7e1 (PyTorch's default: foreach on CPU)."""
    return torch.optim.Adam(model.parameters(), lr=lr, foreach=True)
