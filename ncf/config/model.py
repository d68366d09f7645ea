"""The network's configs — the image encoder, the field, the reference camera, the loss, zoom
mode, the detector — and the presets that combine them (stored with every run as config.json
``model``).

The ``paper`` preset is the network of the paper (PIFu's sizes); ``small`` and ``tiny`` are
smaller full-image networks; the ``zoom`` presets (``zoom``, ``zoom-large`` with twice the
channels, ``zoom-96`` and ``zoom-96-large`` at 96 px, ``zoom-tiny``) are object-centric (zoom mode).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from ncf.config.bounds import POSITIVE, Bounds, at_least, bounded


@dataclass(frozen=True)
class EncoderConfig:
    """The image features F: PIFu's stacked hourglass ("HGFilter", the paper's), or
    EfficientNet-Lite0 from ImageNet weights with a feature pyramid."""

    backbone: Literal["hourglass", "efficientnet-lite0"] = "hourglass"
    """hourglass: trained from scratch (the paper's F; the fields below shape it);
    efficientnet-lite0: ImageNet weights (`ncf pretrained`), a deviation from the paper for
    photographs (docs/network.md); only ``channels`` and ``norm_groups`` apply to it."""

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

    width: int = bounded(640, POSITIVE)
    height: int = bounded(480, POSITIVE)
    focal: float = bounded(572.4114, POSITIVE)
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
    near_weight: float = bounded(0.0, flag="--near-weight")
    """λ_n of a near-surface head, NCF's only (0: none, the paper). Above 0 the field has a
    fifth output per object, the logit of P(|s| < δ), trained by binary cross-entropy
    (L += λ_n·L_n), and a test point is a correspondence only where that probability exceeds one
    half besides |ŝ| < δ: the clamped L1 of L_s is flat over [−δ, δ] for a point that may lie on
    either side, so ŝ stays where it starts (0, "on the surface") wherever the field cannot tell
    inside from outside (docs/training.md §4)."""
    near_delta: float | None = bounded(None, POSITIVE, flag="--near-delta")
    """The near-surface head's own δ, mm: its target is |s| < this (None: sdf_clamp, the SDF's
    δ). The coordinates are still supervised, and correspondences still need |ŝ| < sdf_clamp."""


@dataclass(frozen=True)
class ZoomConfig:
    """Object-centric mode: the network sees a zoom onto each object instance, a virtual camera
    with the real one's centre, turned to look at the object's estimated centre, whose focal
    length makes the bounding sphere at the estimated distance span ``fill`` of a ``size`` ×
    ``size`` image (:mod:`ncf.geometry.zoom`).

    The fields marked ``test_time`` (depth_extent, cells, ray_band) are only read by inference:
    the run stores its own (chosen on a tuning split: :meth:`ncf.runs.Run.with_test_defaults`),
    and one estimate may take others (``load_estimator(..., zoom=...)``, ``ncf estimate
    --ray-band``)."""

    size: int = bounded(64, POSITIVE)
    """Zoomed image width = height, pixels (a multiple of 4 · 2^depth of the encoder)."""
    fill: float = bounded(0.8, Bounds(high=1.0, above=True))
    """Share of the zoomed image that the bounding sphere spans."""
    depth_extent: float = bounded(2.0, POSITIVE, test_time=True, flag="--zoom-depth-extent")
    """Test-time query points lie at the estimated distance ± this many object radii."""
    cells: int = bounded(16, at_least(1), test_time=True, flag="--zoom-cells")
    """Test-time query voxel edge = the object's diameter / cells."""
    ray_band: float = bounded(0.0, test_time=True, flag="--ray-band")
    """NCF runs: keep only the correspondences within this many query voxels of the median
    depth of their viewing ray's correspondences (0: all of them, the paper's)."""


@dataclass(frozen=True)
class DetectorConfig:
    """The 2D detection stage (CenterNet-like, one network for all objects of a dataset): per
    object a heatmap of box centres, and each box's size and centre offset, at stride 4."""

    width: int = bounded(192, POSITIVE)
    height: int = bounded(144, POSITIVE)
    """The network's input: the image scaled (aspect kept, padded) to width × height
    (multiples of 4 · 2^depth of the encoder)."""
    score_threshold: float = bounded(0.3, Bounds(high=1.0))
    """Peaks of the heatmap below this score are not detections."""
    max_per_object: int = 4
    """At most this many detections per object and image."""
    sigma: float = 0.12
    """The target heatmap's Gaussian: sigma = this × the box diagonal (and ≥ one cell)."""


@dataclass(frozen=True)
class ModelConfig:
    encoder: EncoderConfig = dataclasses.field(default_factory=EncoderConfig)
    field: FieldConfig = dataclasses.field(default_factory=FieldConfig)
    camera: CameraConfig = dataclasses.field(default_factory=CameraConfig)
    """The full-image reference camera (unused in zoom mode)."""
    loss: LossConfig = dataclasses.field(default_factory=LossConfig)
    zoom: ZoomConfig | None = None
    """None: full-image mode (the paper's); else object-centric zoom mode."""
    detector: DetectorConfig | None = None
    """Set for the detection stage's network (the detector presets)."""

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height) of the network's input image: the zoom's or the reference camera's."""
        if self.zoom is not None:
            return self.zoom.size, self.zoom.size
        if self.detector is not None:
            return self.detector.width, self.detector.height
        return self.camera.width, self.camera.height


_ZOOM_ENCODER = EncoderConfig(stem_channels=32, channels=64, stacks=1, depth=2, norm_groups=8)
_LITE0_ENCODER = dataclasses.replace(_ZOOM_ENCODER, backbone="efficientnet-lite0")
_ZOOM = ModelConfig(encoder=_ZOOM_ENCODER, field=FieldConfig(hidden=(128, 128, 64, 64)),
                    zoom=ZoomConfig())  # fmt: skip
_ZOOM_LARGE = ModelConfig(
    encoder=EncoderConfig(stem_channels=32, channels=128, stacks=1, depth=2, norm_groups=16),
    field=FieldConfig(hidden=(256, 128, 64, 64)), zoom=ZoomConfig(),
)  # fmt: skip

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
    "zoom": _ZOOM,
    "zoom-large": _ZOOM_LARGE,
    "zoom-lite0": dataclasses.replace(_ZOOM, encoder=_LITE0_ENCODER),
    "zoom-96": dataclasses.replace(_ZOOM, zoom=ZoomConfig(size=96)),
    "zoom-96-large": dataclasses.replace(_ZOOM_LARGE, zoom=ZoomConfig(size=96)),
    "detector": ModelConfig(encoder=_ZOOM_ENCODER, detector=DetectorConfig()),
    "detector-lite0": ModelConfig(encoder=_LITE0_ENCODER, detector=DetectorConfig()),
    # LM-O's objects are a median 68 x 75 px in its 640 x 480 photographs: 20 x 23 px at 192 x
    # 144, 34 x 38 px here (2.8x the pixels)
    "detector-lite0-320": ModelConfig(encoder=_LITE0_ENCODER,
                                      detector=DetectorConfig(width=320, height=240)),
    "detector-tiny": ModelConfig(
        encoder=EncoderConfig(stem_channels=16, channels=32, stacks=1, depth=1, norm_groups=8),
        detector=DetectorConfig(width=96, height=72),
    ),
    "zoom-tiny": ModelConfig(
        encoder=EncoderConfig(stem_channels=16, channels=32, stacks=1, depth=1, norm_groups=8),
        field=FieldConfig(hidden=(64, 64, 32, 32)),
        zoom=ZoomConfig(size=32),
    ),
}


def preset(name: str) -> ModelConfig:
    """The named preset, one of :data:`PRESETS`."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; choose from {', '.join(PRESETS)}")
    return PRESETS[name]


def model_config_from_dict(content: dict) -> ModelConfig:
    """The inverse of ``dataclasses.asdict`` for a :class:`ModelConfig` (a run's config.json);
    unknown keys raise TypeError, missing ones take their defaults."""
    field = dict(content.get("field", {}))
    if "hidden" in field:
        field["hidden"] = tuple(field["hidden"])
    zoom, detector = content.get("zoom"), content.get("detector")
    return ModelConfig(
        encoder=EncoderConfig(**content.get("encoder", {})),
        field=FieldConfig(**field),
        camera=CameraConfig(**content.get("camera", {})),
        loss=LossConfig(**content.get("loss", {})),
        zoom=None if zoom is None else ZoomConfig(**zoom),
        detector=None if detector is None else DetectorConfig(**detector),
    )
