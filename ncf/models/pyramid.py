"""Image features that start from ImageNet: EfficientNet-Lite0's stages merged into one map.

A documented deviation from the paper, whose feature extractor is a stacked hourglass trained
from scratch: photographs share little with renders at the pixel level, and features learnt on
a million photographs carry over to them (docs/network.md). The stages at strides 4, 8, 16 and
32 are projected to ``channels`` by 1×1 convolutions and merged top-down (upsampled, added:
Lin et al.'s feature pyramid, CVPR 2017), then smoothed by a 3×3 convolution, GroupNorm and
ReLU at stride 4. The backbone's batch-norm statistics stay those of ImageNet (frozen, its
scales and shifts still learn): batches of 16 are too small to estimate them.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import EncoderConfig, ModelConfig
from ncf.errors import DataError
from ncf.models.efficientnet import EfficientNetLite0
from ncf.models.hourglass import StackedHourglass, group_norm
from ncf.models.pretrained import IMAGENET_MISSING, load_pretrained, pretrained_path

#: The stages of :data:`ncf.models.efficientnet.BLOCKS` taken, at strides 4, 8, 16, 32.
STAGES = (1, 2, 4, 6)
STAGE_CHANNELS = (24, 40, 112, 320)
_CLASSIFIER = ("_conv_head", "_bn1", "_fc")


class LiteFeaturePyramid(nn.Module):
    """image (B, 3, H, W) in [-1, 1] → [features (B, channels, ⌈H/4⌉, ⌈W/4⌉)]: one map, in a
    list as the stacked hourglass returns one per stack."""

    def __init__(self, channels: int, groups: int = 32) -> None:
        super().__init__()
        self.backbone = EfficientNetLite0()
        for name in _CLASSIFIER:  # the classifier is not used: no weights kept for it
            delattr(self.backbone, name)
        self.lateral = nn.ModuleList(nn.Conv2d(c, channels, 1) for c in STAGE_CHANNELS)
        self.smooth = nn.Sequential(
            nn.Conv2d(channels, channels, 3, padding=1, bias=False),
            group_norm(channels, groups),
            nn.ReLU(),
        )
        self.train()  # a new module is in training mode without passing through train()

    def forward(self, image: torch.Tensor) -> list[torch.Tensor]:
        picked = backbone_stages(self.backbone, image)
        x = self.lateral[-1](picked[-1])
        for lateral, feature in zip(self.lateral[-2::-1], picked[-2::-1], strict=True):
            x = lateral(feature) + F.interpolate(x, size=feature.shape[-2:], mode="nearest")
        return [self.smooth(x)]

    def train(self, mode: bool = True) -> LiteFeaturePyramid:
        super().train(mode)
        for module in self.backbone.modules():
            if isinstance(module, nn.BatchNorm2d):
                module.eval()
        return self

    def load_imagenet(self, path: Path | None = None) -> None:
        """The backbone's weights from ImageNet (``ncf pretrained``); DataError naming the file
        when it has not been fetched."""
        full = load_pretrained(EfficientNetLite0(), path)
        missing, unexpected = self.backbone.load_state_dict(full.state_dict(), strict=False)
        assert not missing and all(k.split(".")[0] in _CLASSIFIER for k in unexpected)


def backbone_stages(backbone: EfficientNetLite0, image: torch.Tensor) -> list[torch.Tensor]:
    """The backbone's maps at strides 4, 8, 16 and 32 (:data:`STAGES`) of ``image`` (B, 3, H,
    W), contiguous. On a CPU the backbone runs in float32 on channels-last activations whatever
    the autocast around it: oneDNN's depthwise convolutions, most of the backbone's time, run
    (forward and backward) 1.3–50× slower in bfloat16 on channels-first maps, and slower in any
    other form (bench/kernels.py --depthwise); the maps are the same function, computed without
    bfloat16's rounding. Elsewhere (CUDA) the autocast around it applies."""
    if image.device.type != "cpu":
        stages = backbone.features(image)
        return [stages[i] for i in STAGES]
    with torch.autocast("cpu", enabled=False):
        stages = backbone.features(image.float().contiguous(memory_format=torch.channels_last))
    return [stages[i].contiguous() for i in STAGES]


def image_encoder(cfg: EncoderConfig) -> nn.Module:
    """The feature extractor F of ``cfg.backbone``: image (B, 3, H, W) in [-1, 1] → a list of
    (B, cfg.channels, ⌈H/4⌉, ⌈W/4⌉) maps (one per hourglass stack; one for the pyramid)."""
    if cfg.backbone == "efficientnet-lite0":
        return LiteFeaturePyramid(cfg.channels, cfg.norm_groups)
    return StackedHourglass(cfg)


def require_imagenet(cfg: ModelConfig) -> None:
    """DataError naming the weights file when a network of ``cfg`` starts from ImageNet and the
    weights have not been fetched."""
    if cfg.encoder.backbone == "efficientnet-lite0" and not pretrained_path().is_file():
        raise DataError(pretrained_path(), None, IMAGENET_MISSING)


def start_from_imagenet(model: nn.Module, path: Path | None = None) -> bool:
    """Loads the ImageNet weights into every :class:`LiteFeaturePyramid` of ``model`` (a new
    network before training); whether there was one."""
    found = [m for m in model.modules() if isinstance(m, LiteFeaturePyramid)]
    for module in found:
        module.load_imagenet(path)
    return bool(found)
