"""Frozen dataclass configs — every knob typed and documented, each default declared once —
and the network presets. The CLI is generated from these classes (:mod:`ncf.app.options`).

The ``paper`` preset is the network of the paper (PIFu's sizes); ``small`` and ``tiny`` are
smaller full-image networks; the ``zoom`` presets (``zoom``, ``zoom-large`` with twice the
channels, ``zoom-96`` and ``zoom-96-large`` at 96 px, ``zoom-tiny``) are object-centric (zoom mode).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

INLIER_THRESHOLD_MM = 20.0
"""The paper's inlier distance τ of Kabsch-RANSAC (NCF), mm."""
INLIER_THRESHOLD_PX = 4.0
"""The paper's inlier reprojection error of PnP-RANSAC (baselines), pixels."""

MethodName = Literal["ncf", "bl-full", "bl-visib", "detector"]
"""ncf, the paper's 2D-3D baselines BL-full (learns the full silhouette) and BL-visib (the
visible part), or the 2D detector that zoom-mode methods look through (detector presets)."""
PresetName = Literal["paper", "small", "tiny", "zoom", "zoom-large", "zoom-96", "zoom-96-large",
                     "zoom-tiny", "detector", "detector-tiny"]  # fmt: skip
Precision = Literal["auto", "fp32", "bf16"]
"""fp32, bf16 autocast, or auto: bf16 where the device computes it natively (CUDA with bf16,
CPUs with AMX or AVX-512 BF16), fp32 elsewhere — a CPU without them emulates bf16 several times
slower than fp32 (docs/training.md, "Throughput")."""
Augmentation = Literal["mild", "cosypose", "strong"]
Device = Literal["auto", "cpu", "cuda"]
OptimizerName = Literal["rmsprop", "adam", "adamw"]
Schedule = Literal["constant", "cosine"]
DepthInput = Literal["standardized", "raw"]
NearTest = Literal["head-and-sdf", "head"]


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
    near_weight: float = 0.0
    """λ_n of a near-surface head (0: none, the paper). Above 0 the field has a fifth output per
    object, the logit of P(|s| < δ), trained by binary cross-entropy (L += λ_n·L_n), and a test
    point is a correspondence only where that probability exceeds one half besides |ŝ| < δ: the
    clamped L1 of L_s is flat over [−δ, δ] for a point that may lie on either side, so ŝ stays
    where it starts (0, "on the surface") wherever the field cannot tell inside from outside
    (docs/training.md §4)."""
    near_delta: float | None = None
    """The near-surface head's own δ, mm: its target is |s| < this (None: sdf_clamp, the SDF's
    δ). The coordinates are still supervised, and correspondences still need |ŝ| < sdf_clamp."""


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
class ZoomConfig:
    """Object-centric mode: the network sees a zoom onto each object instance, a virtual camera
    with the real one's centre, turned to look at the object's estimated centre, whose focal
    length makes the bounding sphere at the estimated distance span ``fill`` of a ``size`` ×
    ``size`` image (:mod:`ncf.geometry.zoom`)."""

    size: int = 64
    """Zoomed image width = height, pixels (a multiple of 4 · 2^depth of the encoder)."""
    fill: float = 0.8
    """Share of the zoomed image that the bounding sphere spans."""
    depth_extent: float = 2.0
    """Test-time query points lie at the estimated distance ± this many object radii (the
    default of InferenceConfig.zoom_depth_extent)."""
    cells: int = 16
    """Test-time query voxel edge = the object's diameter / cells (the default of
    InferenceConfig.zoom_cells)."""
    ray_band: float = 0.0
    """NCF runs: the test-time ray band B in query voxels (the default of
    InferenceConfig.ray_band; 0: none, the paper's). Chosen after training on a tuning split
    and stored with the run (:meth:`ncf.runs.Run.with_test_defaults`), so that every command
    that loads the run uses it."""


@dataclass(frozen=True)
class ZoomSampleConfig:
    """Zoom mode's query points: computed once per training instance and cached (a zoom only
    turns the camera about its centre, so they stay exact), then drawn per step."""

    near_surface: int = 6_000
    surface_sigma: float = 2.5
    """Gaussian offset (mm) of the near-surface candidates from surface samples."""
    in_sphere: int = 1_000
    in_ball: int = 2_000
    ball_radius: float = 3.0
    """Candidates uniform in a ball of this many object radii around the centre: it covers
    the query box of every jittered zoom."""
    along_rays: int = 0
    """Candidates on camera rays through the object's surface, uniform within ± ball_radius
    radii of the surface point along the ray: the empty space in front of and behind the
    object that the test-time query points fill. A thin object (the ruler) covers little of
    its bounding ball, so the other candidates rarely fall there and its field marks that
    space as surface (docs/training.md §4)."""
    inside: int = 2_000
    outside: int = 2_000
    """Cached per instance: this many candidates inside and outside the model."""
    per_view: int = 1_024
    """Query points per training example, drawn from the cached ones that fall in the zoom."""
    mask_pixels: int = 1_024
    other_pixels: int = 1_024
    """The zoomed baselines' training pixels per example: in the GT mask, and elsewhere."""


@dataclass(frozen=True)
class DetectorConfig:
    """The 2D detection stage (CenterNet-like, one network for all objects of a dataset): per
    object a heatmap of box centres, and each box's size and centre offset, at stride 4."""

    width: int = 192
    height: int = 144
    """The network's input: the image scaled (aspect kept, padded) to width × height
    (multiples of 4 · 2^depth of the encoder)."""
    score_threshold: float = 0.3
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
    "zoom-96": dataclasses.replace(_ZOOM, zoom=ZoomConfig(size=96)),
    "zoom-96-large": dataclasses.replace(_ZOOM_LARGE, zoom=ZoomConfig(size=96)),
    "detector": ModelConfig(encoder=_ZOOM_ENCODER, detector=DetectorConfig()),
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


@dataclass(frozen=True)
class TrainConfig:
    """One training run (``ncf train``)."""

    dataset: str
    """BOP dataset folder."""
    split: str
    """Training split, e.g. train_synth or train_pbr."""
    obj_ids: tuple[int, ...]
    """The objects to train for: one for full-image presets, any number in zoom mode (one
    shared network)."""
    out: str
    """Run folder (weights, config, state, logs)."""
    preset: PresetName = "small"
    """Network sizes and mode (zoom presets are object-centric)."""
    method: MethodName = "ncf"
    depth_input: DepthInput = "standardized"
    """Full-image NCF's depth input: standardized (centred on the training depths, in half
    object radii; learns several times faster) or raw (the paper's z/f)."""
    steps: int = 1000
    """Optimizer steps (a resumed run continues to this many)."""
    epochs: float | None = None
    """Train this many epochs instead: steps = epochs × instances / (batch size × processes)."""
    batch_size: int = 4
    lr: float = 1e-4
    optimizer: OptimizerName = "rmsprop"
    """rmsprop (the paper's), adam or adamw (learn faster on short CPU budgets)."""
    schedule: Schedule = "constant"
    """Learning rate after the warm-up: constant (the paper's) or cosine decay to 0 at --steps."""
    warmup_steps: int = 0
    """Linear learning-rate warm-up over this many steps."""
    seed: int = 0
    device: Device = "auto"
    """auto (CUDA when present), cpu or cuda."""
    precision: Precision = "fp32"
    """fp32, bf16 autocast (several times faster on CPUs with AMX and on GPUs), or auto (bf16
    where native); config.json records the one that ran."""
    checkpoint_every: int = 200
    log_every: int = 10
    workers: int = 0
    """DataLoader worker processes preparing batches (0: in the training process)."""
    val_split: str | None = None
    """A held-out split of the same dataset for validation (val.csv)."""
    val_every: int = 200
    val_examples: int = 16
    """Held-out examples whose coordinate and SDF (or mask) errors are measured."""
    val_poses: int = 4
    """Held-out instances whose pose the whole method estimates at each validation (0: none)."""
    augment: bool = True
    """Photometric augmentation (contrast, brightness, colour, sharpness, blur)."""
    augmentation: Augmentation = "mild"
    """With augment, the photometric recipe: mild (the paper's kinds in narrow ranges),
    cosypose or strong (GDR-Net's): ncf/datasets/augment.py."""
    roll_deg: float = 0.0
    """Camera-roll augmentation: each training image turned about the optical axis (in zoom
    mode: the zoom axis) by a uniform angle in ± this, the GT pose with it (exact)."""
    jitter_shift: float = 0.15
    """Zoom mode: the training zoom's centre is off the GT by up to this many object radii in
    each image direction (a detector's error)."""
    jitter_scale: float = 0.10
    """Zoom mode: the training zoom's distance is off the GT by up to ± this share."""
    near_weight: float = 0.0
    """NCF: λ_n of a near-surface head, P(|s| < δ) by binary cross-entropy, which test-time
    correspondences also need above one half (0: none, the paper; LossConfig.near_weight)."""
    near_delta: float | None = None
    """NCF with a near-surface head: the head's own δ in mm, its target |s| < this (None: the
    SDF's δ; LossConfig.near_delta)."""
    init_from: str | None = None
    """A run folder whose weights start this run (a fresh optimizer and schedule): a curriculum's
    later stage, or another object's network as a starting point; its method and network must
    be this run's (None: a random start)."""
    samples: SampleConfig = dataclasses.field(default_factory=SampleConfig)
    """Full-image query points per training image (the paper's counts by default)."""
    zoom_samples: ZoomSampleConfig = dataclasses.field(default_factory=ZoomSampleConfig)
    """Zoom mode's cached query points and their draw per example."""


@dataclass(frozen=True)
class InferenceConfig:
    """Test-time knobs (the paper's values by default)."""

    step_mm: float = 10.0
    """Full-image query grid: voxel edge, mm (zoom mode: ZoomConfig.cells)."""
    levels: int = 0
    """Coarse-to-fine levels above the query grid (0: dense, the paper), capped per object so
    that no object falls between coarse samples."""
    iterations: int = 200
    """RANSAC hypotheses."""
    threshold_mm: float = INLIER_THRESHOLD_MM
    """Kabsch-RANSAC inlier distance τ (NCF), mm."""
    threshold_px: float = INLIER_THRESHOLD_PX
    """PnP-RANSAC inlier reprojection error (baselines), pixels of the input image."""
    confidence: float | None = None
    """RANSAC early stop at this success probability, e.g. 0.99 (None: all iterations)."""
    chunk: int = 32_768
    """Query points per MLP call: bounds memory."""
    precision: Precision = "fp32"
    """fp32, bf16 (autocast; fast on CPU AMX and CUDA) or auto (bf16 where native)."""
    seed: int = 0
    min_inliers: int = 3
    """Fewer RANSAC inliers than this count as no pose."""
    zoom_refine: int = 1
    """Zoom mode: look again this many times through a zoom onto the estimated pose (its centre
    and distance), which a box gives only roughly (0: the box's zoom only)."""
    zoom_depth_extent: float | None = None
    """Zoom mode: query at the zoom's distance ± this many radii (None: the run's)."""
    zoom_cells: int | None = None
    """Zoom mode: query voxel edge = diameter / this (None: the run's)."""
    detection_threshold: float | None = None
    """Detector runs: heatmap peaks below this score are no detections (None: the run's)."""
    near_probability: float = 0.5
    """NCF runs with a near-surface head: a query point can be a correspondence only where the
    head's P(|s| < δ) exceeds this."""
    near_test: NearTest = "head-and-sdf"
    """NCF runs with a near-surface head: a correspondence needs the head's P above
    near_probability and |s| < δ (head-and-sdf), or the head alone (head)."""
    ray_band: float | None = None
    """Zoom-mode NCF: keep only the correspondences within this many query voxels of the median
    depth of their viewing ray's correspondences (0: all of them, the paper's; None: the run's,
    ZoomConfig.ray_band, 0 unless the run was given one)."""
