"""The feature extractor F: PIFu's stacked hourglass (HGFilter), docs/design.md.

stem (7×7 stride-2 conv, GroupNorm, ReLU) → residual block → 2×2 average pool (stride 4) →
residual blocks → ``stacks`` hourglasses of ``depth`` levels (average-pool down, bicubic up with
align_corners=True, plus the skip branch), each with a head (residual block, 1×1 conv + norm +
ReLU, 1×1 conv) whose output is one feature map; between stacks the next input is
input + 1×1(head features) + 1×1(stack output).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ncf.config import EncoderConfig


def _constant(build):
    """``build`` cached by its arguments, and run outside inference mode: a tensor made there
    (by an estimate that came first) could not take part in a later training step."""

    @functools.lru_cache(maxsize=64)
    @functools.wraps(build)
    def cached(*args):
        with torch.inference_mode(False), torch.no_grad():
            return build(*args)

    return cached


@_constant
def bicubic_matrix(size_in: int, size_out: int, device: str = "cpu") -> torch.Tensor:
    """(size_out, size_in) float32 matrix A such that A @ x resamples x (…, size_in) to
    size_out along that axis as ``F.interpolate(mode="bicubic", align_corners=True)`` does:
    PyTorch's own weights, read off by interpolating the unit vectors (so its cubic kernel and
    its clamping at the borders come with them)."""
    eye = torch.eye(size_in, dtype=torch.float64).reshape(size_in, 1, size_in, 1)
    columns = F.interpolate(eye.expand(-1, -1, -1, 4), size=(size_out, 4), mode="bicubic",
                            align_corners=True)[:, 0, :, 0]  # fmt: skip
    return columns.T.to(device=device, dtype=torch.float32).contiguous()


@_constant
def halving_matrix(size: int, device: str = "cpu") -> torch.Tensor:
    """(size // 2, size) float32 matrix that averages each pair of neighbours along an axis."""
    rows = torch.arange(size // 2)
    matrix = torch.zeros(size // 2, size)
    matrix[rows, 2 * rows] = matrix[rows, 2 * rows + 1] = 0.5
    return matrix.to(device)


def separable(x: torch.Tensor, rows: torch.Tensor, cols: torch.Tensor) -> torch.Tensor:
    """rows @ x @ colsᵀ for x (B, C, h, w), in float32 whatever the autocast, returned in x's
    dtype: a resampling of each map by one matrix per axis."""
    with torch.autocast(x.device.type, enabled=False):
        return (rows @ x.float() @ cols.T).to(x.dtype)


def upsample_bicubic(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """``F.interpolate(x, size, mode="bicubic", align_corners=True)`` for x (B, C, h, w), as two
    matmuls by :func:`bicubic_matrix`: the same numbers (1e-6 in float32), and on CPU 3–8×
    faster than PyTorch's kernel, forward and backward, on 4–32 px maps, 1.4–2× on 64–120 px
    ones (bench/kernels.py); the kernel was 7 % of a zoom training step."""
    device = str(x.device)
    return separable(x, bicubic_matrix(x.shape[-2], size[0], device),
                     bicubic_matrix(x.shape[-1], size[1], device))  # fmt: skip


def pool_by_matmuls(x: torch.Tensor) -> torch.Tensor:
    """``F.avg_pool2d(x, 2, stride=2)`` of x (B, C, h, w), h and w even, as two matmuls by
    :func:`halving_matrix` (the same numbers: each output is a mean of four inputs)."""
    device = str(x.device)
    return separable(x, halving_matrix(x.shape[-2], device), halving_matrix(x.shape[-1], device))


MATMUL_POOL_SIDES = (16, 48)
"""Maps whose larger side lies in this range are pooled by :func:`pool_by_matmuls`, others by
PyTorch's kernel: on CPU (bf16, forward and backward; bench/kernels.py) the matmuls are
1.9–2.0× faster on 16–40 px maps, 0.5–0.6× on 4–8 px ones (where PyTorch's kernel is cheap) and
level from 64 px on, where their cost grows with the side."""


def avg_pool_half(x: torch.Tensor) -> torch.Tensor:
    """``F.avg_pool2d(x, 2, stride=2)``, by :func:`pool_by_matmuls` where that is faster."""
    low, high = MATMUL_POOL_SIDES
    if low <= max(x.shape[-2:]) <= high:
        return pool_by_matmuls(x)
    return F.avg_pool2d(x, 2, stride=2)


def group_norm(channels: int, groups: int) -> nn.GroupNorm:
    """GroupNorm with the largest group count ≤ ``groups`` that divides ``channels``."""
    return nn.GroupNorm(math.gcd(channels, groups), channels)


class ResidualBlock(nn.Module):
    """Pre-activation block: three (norm → ReLU → 3×3 conv, no bias) with out/2, out/4, out/4
    channels, concatenated; the shortcut is norm → ReLU → 1×1 conv when the channels differ."""

    def __init__(self, c_in: int, c_out: int, groups: int) -> None:
        super().__init__()
        half, quarter = c_out // 2, c_out // 4
        self.norm1, self.conv1 = (
            group_norm(c_in, groups),
            nn.Conv2d(c_in, half, 3, 1, 1, bias=False),
        )
        self.norm2, self.conv2 = (
            group_norm(half, groups),
            nn.Conv2d(half, quarter, 3, 1, 1, bias=False),
        )
        self.norm3 = group_norm(quarter, groups)
        self.conv3 = nn.Conv2d(quarter, c_out - half - quarter, 3, 1, 1, bias=False)
        self.shortcut = (
            nn.Sequential(
                group_norm(c_in, groups), nn.ReLU(), nn.Conv2d(c_in, c_out, 1, bias=False)
            )
            if c_in != c_out
            else nn.Identity()
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out1 = self.conv1(F.relu(self.norm1(x)))
        out2 = self.conv2(F.relu(self.norm2(out1)))
        out3 = self.conv3(F.relu(self.norm3(out2)))
        return torch.cat([out1, out2, out3], dim=1) + self.shortcut(x)


class Hourglass(nn.Module):
    """One hourglass of ``depth`` recursion levels at constant width."""

    def __init__(self, depth: int, channels: int, groups: int) -> None:
        super().__init__()
        self.skip = ResidualBlock(channels, channels, groups)
        self.down = ResidualBlock(channels, channels, groups)
        self.inner = (
            Hourglass(depth - 1, channels, groups)
            if depth > 1
            else ResidualBlock(channels, channels, groups)
        )
        self.up = ResidualBlock(channels, channels, groups)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        low = self.up(self.inner(self.down(avg_pool_half(x))))
        up = upsample_bicubic(low, x.shape[-2:])
        return self.skip(x) + up


class StackedHourglass(nn.Module):
    """F: (B, 3, H, W) image in [-1, 1] → list of ``stacks`` maps (B, C, H/4, W/4)."""

    def __init__(self, cfg: EncoderConfig) -> None:
        super().__init__()
        g, c = cfg.norm_groups, cfg.channels
        self.stem = nn.Sequential(
            nn.Conv2d(3, cfg.stem_channels, 7, stride=2, padding=3),
            group_norm(cfg.stem_channels, g),
            nn.ReLU(),
        )
        self.block1 = ResidualBlock(cfg.stem_channels, c // 2, g)
        self.block2 = ResidualBlock(c // 2, c // 2, g)
        self.block3 = ResidualBlock(c // 2, c, g)
        self.hourglasses = nn.ModuleList(Hourglass(cfg.depth, c, g) for _ in range(cfg.stacks))
        self.heads = nn.ModuleList(
            nn.Sequential(ResidualBlock(c, c, g), nn.Conv2d(c, c, 1), group_norm(c, g), nn.ReLU())
            for _ in range(cfg.stacks)
        )
        self.outputs = nn.ModuleList(nn.Conv2d(c, c, 1) for _ in range(cfg.stacks))
        self.merge_features = nn.ModuleList(nn.Conv2d(c, c, 1) for _ in range(cfg.stacks - 1))
        self.merge_outputs = nn.ModuleList(nn.Conv2d(c, c, 1) for _ in range(cfg.stacks - 1))

    def forward(self, image: torch.Tensor) -> list[torch.Tensor]:
        """Args: image (B, 3, H, W), H and W divisible by 4·2^depth. Returns: per-stack maps."""
        x = avg_pool_half(self.block1(self.stem(image)))
        x = self.block3(self.block2(x))
        maps = []
        for i, (hourglass, head, output) in enumerate(
            zip(self.hourglasses, self.heads, self.outputs, strict=True)
        ):
            features = head(hourglass(x))
            maps.append(output(features))
            if i < len(self.merge_features):
                x = x + self.merge_features[i](features) + self.merge_outputs[i](maps[-1])
        return maps


def image_tensor(rgb: np.ndarray) -> np.ndarray:
    """(3, H, W) float32 in [-1, 1]: F's input from an (H, W, 3) uint8 RGB image (the one place
    the pixel normalisation is defined)."""
    return np.ascontiguousarray(rgb.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1.0)
