"""EfficientNet-Lite0 (Tan & Le, ICML 2019; the "Lite" variant of TensorFlow's model garden: no
squeeze-and-excitation, ReLU6, a fixed 32-channel stem and 1280-channel head), to start image
features from ImageNet weights instead of from scratch.

The layers are named as the published PyTorch weights name them (``_conv_stem``, ``_blocks.N
._expand_conv``, ``_bn0`` ... ``_fc``), so that their state dict loads as it is
(:mod:`ncf.models.pretrained` fetches it). Convolutions pad as TensorFlow's "SAME" (the weights
were trained so): a stride-2 convolution of an even-sized input pads one more pixel on the
bottom and right than on the top and left. Inputs: (B, 3, H, W) RGB in [-1, 1], the
normalisation the weights were trained with (mean 0.5, std 0.5) and ``image_tensor``'s.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

BLOCKS = (  # (repeats, kernel, stride, expansion, channels in, channels out)
    (1, 3, 1, 1, 32, 16),
    (2, 3, 2, 6, 16, 24),
    (2, 5, 2, 6, 24, 40),
    (3, 3, 2, 6, 40, 80),
    (3, 5, 1, 6, 80, 112),
    (4, 5, 2, 6, 112, 192),
    (1, 3, 1, 6, 192, 320),
)
STEM, HEAD, CLASSES = 32, 1280, 1000
BN_EPS, BN_MOMENTUM = 1e-3, 0.01


class SameConv2d(nn.Conv2d):
    """nn.Conv2d with TensorFlow's "SAME" padding: output size ceil(input / stride)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pads = []
        for size, k, s, d in zip(x.shape[:-3:-1], self.kernel_size[::-1], self.stride[::-1],
                                 self.dilation[::-1], strict=True):  # fmt: skip
            total = max((math.ceil(size / s) - 1) * s + (k - 1) * d + 1 - size, 0)
            pads += [total // 2, total - total // 2]
        if any(pads):
            x = F.pad(x, pads)
        return F.conv2d(x, self.weight, self.bias, self.stride, 0, self.dilation, self.groups)


def _bn(channels: int) -> nn.BatchNorm2d:
    return nn.BatchNorm2d(channels, eps=BN_EPS, momentum=BN_MOMENTUM)


class MBConv(nn.Module):
    """Inverted residual: 1×1 expansion, k×k depthwise, 1×1 projection; the input added back
    when the block keeps the size and the channels."""

    def __init__(self, kernel: int, stride: int, expansion: int, cin: int, cout: int) -> None:
        super().__init__()
        mid = cin * expansion
        if expansion != 1:
            self._expand_conv = SameConv2d(cin, mid, 1, bias=False)
            self._bn0 = _bn(mid)
        self._depthwise_conv = SameConv2d(mid, mid, kernel, stride, groups=mid, bias=False)
        self._bn1 = _bn(mid)
        self._project_conv = SameConv2d(mid, cout, 1, bias=False)
        self._bn2 = _bn(cout)
        self.residual = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = x
        if hasattr(self, "_expand_conv"):
            y = F.relu6(self._bn0(self._expand_conv(y)))
        y = F.relu6(self._bn1(self._depthwise_conv(y)))
        y = self._bn2(self._project_conv(y))
        return y + x if self.residual else y


class EfficientNetLite0(nn.Module):
    """The classifier; :meth:`features` gives the maps of its stages for an encoder."""

    def __init__(self, classes: int = CLASSES) -> None:
        super().__init__()
        self._conv_stem = SameConv2d(3, STEM, 3, 2, bias=False)
        self._bn0 = _bn(STEM)
        blocks = []
        for repeats, kernel, stride, expansion, cin, cout in BLOCKS:
            for i in range(repeats):
                blocks.append(MBConv(kernel, stride if i == 0 else 1, expansion,
                                     cin if i == 0 else cout, cout))  # fmt: skip
        self._blocks = nn.ModuleList(blocks)
        self._conv_head = SameConv2d(BLOCKS[-1][-1], HEAD, 1, bias=False)
        self._bn1 = _bn(HEAD)
        self._fc = nn.Linear(HEAD, classes)

    def features(self, image: torch.Tensor) -> list[torch.Tensor]:
        """The output of each stage of ``BLOCKS`` (strides 2, 4, 8, 16, 16, 32, 32), in order."""
        x = F.relu6(self._bn0(self._conv_stem(image)))
        out, index = [], 0
        for repeats, *_ in BLOCKS:
            for _ in range(repeats):
                x = self._blocks[index](x)
                index += 1
            out.append(x)
        return out

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) in [-1, 1] → (B, classes) logits."""
        x = self.features(image)[-1]
        x = F.relu6(self._bn1(self._conv_head(x)))
        return self._fc(x.mean(dim=(2, 3)))
