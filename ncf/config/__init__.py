"""Frozen dataclass configs — every knob typed and documented, each default and each range
declared once, in its field — and the network presets. The CLI is generated from these classes
(:mod:`ncf.app.options`): a field's docstring is its option's help, its metadata's ``bounds``
(:mod:`ncf.config.bounds`) its valid range.

This module holds the training and inference configs; :mod:`ncf.config.model` the network's
(stored with every run) and the presets, re-exported here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

from ncf.config.bounds import OPEN_UNIT, POSITIVE, Bounds, at_least, bounded
from ncf.config.model import (
    PRESETS,
    CameraConfig,
    DetectorConfig,
    EncoderConfig,
    FieldConfig,
    LossConfig,
    ModelConfig,
    ZoomConfig,
    model_config_from_dict,
    preset,
)

__all__ = [
    "PRESETS", "CameraConfig", "DetectorConfig", "EncoderConfig", "FieldConfig",
    "InferenceConfig", "LossConfig", "ModelConfig", "SampleConfig", "TrainConfig", "ZoomConfig",
    "ZoomSampleConfig", "model_config_from_dict", "preset", "upgrade_train_dict",
]  # fmt: skip

INLIER_THRESHOLD_MM = 20.0
"""The paper's inlier distance τ of Kabsch-RANSAC (NCF), mm."""
INLIER_THRESHOLD_PX = 4.0
"""The paper's inlier reprojection error of PnP-RANSAC (baselines), pixels."""

MethodName = Literal["ncf", "bl-full", "bl-visib", "detector"]
"""ncf, the paper's 2D-3D baselines BL-full (learns the full silhouette) and BL-visib (the
visible part), or the 2D detector that zoom-mode methods look through (detector presets)."""
PresetName = Literal["paper", "small", "tiny", "zoom", "zoom-large", "zoom-lite0", "zoom-96",
                     "zoom-96-large", "zoom-tiny", "detector", "detector-lite0",
                     "detector-lite0-320", "detector-tiny"]  # fmt: skip
"""The names of :data:`ncf.config.model.PRESETS` (a test keeps the two equal)."""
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
class ZoomSampleConfig:
    """Zoom mode's query points: computed once per training instance and cached (a zoom only
    turns the camera about its centre, so they stay exact), then drawn per step."""

    near_surface: int = 6_000
    surface_sigma: float = 2.5
    """Gaussian offset (mm) of the near-surface candidates from surface samples."""
    in_sphere: int = 1_000
    in_ball: int = 2_000
    ball_radius: float = bounded(3.0, POSITIVE)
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
    per_view: int = bounded(1_024, POSITIVE)
    """Query points per training example, drawn from the cached ones that fall in the zoom."""
    mask_pixels: int = 1_024
    other_pixels: int = 1_024
    """The zoomed baselines' training pixels per example: in the GT mask, and elsewhere."""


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
    steps: int = bounded(1000, at_least(1))
    """Optimizer steps (a resumed run continues to this many)."""
    epochs: float | None = bounded(None, POSITIVE)
    """Train this many epochs instead: steps = epochs × instances / (batch size × processes)."""
    batch_size: int = bounded(4, at_least(1))
    lr: float = bounded(1e-4, POSITIVE)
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
    checkpoint_every: int = bounded(200, at_least(1))
    log_every: int = bounded(10, at_least(1))
    workers: int = 0
    """DataLoader worker processes preparing batches (0: in the training process)."""
    val_split: str | None = None
    """A held-out split of the same dataset for validation (val.csv)."""
    val_every: int = bounded(200, at_least(1))
    val_examples: int = 16
    """Held-out examples whose coordinate and SDF (or mask) errors are measured."""
    val_poses: int = 4
    """Held-out instances whose pose the whole method estimates at each validation (0: none)."""
    augment: bool = True
    """Photometric augmentation (contrast, brightness, colour, sharpness, blur)."""
    augmentation: Augmentation = "mild"
    """With augment, the photometric recipe: mild (the paper's kinds in narrow ranges),
    cosypose or strong (GDR-Net's): ncf/datasets/augment.py."""
    roll_deg: float = bounded(0.0, at_least(0.0, 180.0))
    """Camera-roll augmentation: each training image turned about the optical axis (in zoom
    mode: the zoom axis) by a uniform angle in ± this, the GT pose with it (exact)."""
    jitter_shift: float = 0.15
    """Zoom mode: the training zoom's centre is off the GT by up to this many object radii in
    each image direction (a detector's error)."""
    jitter_scale: float = bounded(0.10, at_least(0.0, 0.9))
    """Zoom mode: the training zoom's distance is off the GT by up to ± this share."""
    loss: LossConfig = dataclasses.field(default_factory=LossConfig)
    """The loss, in place of the preset's (every preset has these defaults); its near-surface
    head (``--near-weight``, ``--near-delta``) is NCF's only."""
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
    """Test-time knobs (the paper's values by default); zoom mode's query points are the
    run's (ZoomConfig's ``test_time`` fields)."""

    step_mm: float = bounded(10.0, POSITIVE)
    """Full-image query grid: voxel edge, mm (zoom mode: ZoomConfig.cells)."""
    levels: int = bounded(0, at_least(0, 4))
    """Coarse-to-fine levels above the query grid (0: dense, the paper), capped per object so
    that no object falls between coarse samples."""
    iterations: int = bounded(200, at_least(1))
    """RANSAC hypotheses."""
    threshold_mm: float = bounded(INLIER_THRESHOLD_MM, POSITIVE)
    """Kabsch-RANSAC inlier distance τ (NCF), mm."""
    threshold_px: float = bounded(INLIER_THRESHOLD_PX, POSITIVE)
    """PnP-RANSAC inlier reprojection error (baselines), pixels of the input image."""
    confidence: float | None = bounded(None, OPEN_UNIT)
    """RANSAC early stop at this success probability, e.g. 0.99 (None: all iterations)."""
    chunk: int = bounded(32_768, at_least(1))
    """Query points per MLP call: bounds memory."""
    precision: Precision = "fp32"
    """fp32, bf16 (autocast; fast on CPU AMX and CUDA) or auto (bf16 where native)."""
    seed: int = 0
    min_inliers: int = bounded(3, at_least(3))
    """Fewer RANSAC inliers than this count as no pose."""
    zoom_refine: int = 1
    """Zoom mode: look again this many times through a zoom onto the estimated pose (its centre
    and distance), which a box gives only roughly (0: the box's zoom only)."""
    box_candidates: int = bounded(1, at_least(1))
    """Zoom mode: look through this many of the detector's best boxes per instance sought and
    keep the poses with the most inliers (1: the best boxes only, one pose each)."""
    detection_threshold: float | None = bounded(None, Bounds(high=1.0))
    """Detector runs: heatmap peaks below this score are no detections (None: the run's)."""
    near_probability: float = bounded(0.5, OPEN_UNIT)
    """NCF runs with a near-surface head: a query point can be a correspondence only where the
    head's P(|s| < δ) exceeds this."""
    near_test: NearTest = "head-and-sdf"
    """NCF runs with a near-surface head: a correspondence needs the head's P above
    near_probability and |s| < δ (head-and-sdf), or the head alone (head)."""


def upgrade_train_dict(content: dict[str, Any]) -> dict[str, Any]:
    """A stored training config (config.json ``train``, a snapshot's) in this version's layout:
    runs from before ``TrainConfig.loss`` kept the near-surface head's λ_n and δ as
    ``near_weight`` and ``near_delta`` of the training config itself."""
    content = dict(content)
    old = {key: content.pop(key) for key in ("near_weight", "near_delta") if key in content}
    if old:
        content["loss"] = {**content.get("loss", {}), **old}
    return content
