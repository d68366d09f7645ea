"""Frozen dataclass configs: every knob typed and documented, and the presets.

The ``paper`` preset is the network of the paper (PIFu's sizes, DESIGN.md §2); ``small`` trains on
a CPU in about an hour per object; ``tiny`` is for tests and the demo. Presets differ only in sizes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class EncoderConfig:
    """PIFu's stacked hourglass ("HGFilter")."""

    stem_channels: int = 64
    """Channels of the 7×7 stride-2 stem convolution."""
    channels: int = 256
    """Channels of the hourglasses and of the output feature maps (stride 4)."""
    stacks: int = 4
    """Stacked hourglasses; each one's output is supervised in training."""
    depth: int = 2
    """Recursion levels of each hourglass (down by 2×2 average pooling each)."""
    norm_groups: int = 32
    """GroupNorm groups (reduced to a divisor of the channel count where needed)."""


@dataclass(frozen=True)
class FieldConfig:
    """PIFu's SurfaceClassifier MLP as f_NCF: 1×1 convolutions, the input re-concatenated before
    every layer but the first, LeakyReLU(0.01), 4 outputs (SDF through tanh, 3 coordinates)."""

    hidden: tuple[int, ...] = (1024, 512, 256, 128)
    leaky_slope: float = 0.01
    depth_centre_mm: float = 0.0
    depth_unit_mm: float = 0.0
    """The depth input d = ‖x‖/‖(u − W/2, v − H/2, f)‖ (= z/f) is fed as (d·f − centre) / unit
    when unit > 0: the same function class (an affine map of an input that every layer's
    weights absorb) but well conditioned; 0 feeds the paper's raw z/f. ``ncf train`` sets both
    from the training data (centre of the GT depths, half the object radius) unless
    told ``--depth-input raw``."""


@dataclass(frozen=True)
class CameraConfig:
    """The fixed reference pinhole camera that every input image is remapped to."""

    width: int = 640
    height: int = 480
    focal: float = 572.4114
    """fx = fy in pixels; the principal point is the image centre."""


@dataclass(frozen=True)
class LossConfig:
    sdf_clamp: float = 5.0
    """δ in mm: SDFs are clamped to ±δ, and coordinates are supervised where |SDF| < δ."""
    sdf_scale: float = 50.0
    """The network's SDF output s (tanh) stands for s · sdf_scale mm (the official code: /50)."""
    huber_delta: float = 0.1
    """Huber transition on the normalised object coordinates (units of half the bbox size)."""
    sdf_weight: float = 1.0
    """λ in L = L_y + λ·L_s."""


@dataclass(frozen=True)
class SampleConfig:
    """Training query points per image (paper §4.4), counts and spreads; lengths in mm."""

    near_surface: int = 12_500
    surface_sigma: float = 2.5
    """Gaussian offset of the near-surface points from surface samples."""
    in_sphere: int = 1_000
    """Uniform in the model's bounding sphere."""
    in_frustum: int = 1_000
    """Uniform in the camera frustum between near and far (around the object: see below)."""
    frustum_margin: float = 2.0
    """The frustum samples span the object's depth ± frustum_margin × diameter."""
    inside: int = 2_500
    outside: int = 2_500
    """Of all candidates, this many inside and this many outside the model are kept."""
    sdf: str = "ray"
    """"ray": distance along the camera ray to the nearest surface crossing (the paper's);
    "3d": the ordinary distance to the surface. Negative inside in both."""
    mask_pixels: int = 2_500
    other_pixels: int = 2_500
    """The baseline's training pixels per image: in the GT mask, and anywhere else."""


@dataclass(frozen=True)
class ModelConfig:
    encoder: EncoderConfig = dataclasses.field(default_factory=EncoderConfig)
    field: FieldConfig = dataclasses.field(default_factory=FieldConfig)
    camera: CameraConfig = dataclasses.field(default_factory=CameraConfig)
    loss: LossConfig = dataclasses.field(default_factory=LossConfig)


PRESETS: dict[str, ModelConfig] = {
    "paper": ModelConfig(),
    "small": ModelConfig(
        encoder=EncoderConfig(stem_channels=32, channels=128, stacks=2, depth=2),
        field=FieldConfig(hidden=(512, 256, 128, 64)),
        camera=CameraConfig(width=320, height=240, focal=286.2057),
    ),
    "tiny": ModelConfig(
        encoder=EncoderConfig(stem_channels=16, channels=32, stacks=1, depth=1, norm_groups=8),
        field=FieldConfig(hidden=(64, 64, 32, 32)),
        camera=CameraConfig(width=160, height=120, focal=143.1029),
    ),
}


def preset(name: str) -> ModelConfig:
    """The named preset (``paper``, ``small`` or ``tiny``)."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return PRESETS[name]


def model_config_from_dict(content: dict) -> ModelConfig:
    """The inverse of ``dataclasses.asdict`` for a :class:`ModelConfig` (a run's config.json);
    unknown keys raise TypeError, missing ones take their defaults."""
    field = dict(content.get("field", {}))
    if "hidden" in field:
        field["hidden"] = tuple(field["hidden"])
    return ModelConfig(
        encoder=EncoderConfig(**content.get("encoder", {})),
        field=FieldConfig(**field),
        camera=CameraConfig(**content.get("camera", {})),
        loss=LossConfig(**content.get("loss", {})),
    )
