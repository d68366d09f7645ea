"""The settings of the synthetic scene generator that every composition shares, and the LM
camera it defaults to."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ncf.config.bounds import POSITIVE, SHARE, bounded

#: The LM / LM-O camera (640 × 480).
LM_K = np.array([[572.4114, 0.0, 325.2611], [0.0, 573.57043, 242.04899], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class SynthConfig:
    """The knobs of the scene generator. Lengths in mm, angles in radians. The fields marked
    "scatter" shape only the scatter composition; the tabletop composition has its own
    (:class:`ncf.synth.tabletop.TabletopConfig`) and uses the rest."""

    width: int = bounded(640, POSITIVE)
    """Image width, pixels."""
    height: int = bounded(480, POSITIVE)
    """Image height, pixels."""
    K: np.ndarray = field(default_factory=lambda: LM_K.copy())
    """Intrinsics of the W × H images (scaled from the LM camera when the size differs)."""
    jitter_camera: bool = False
    """Randomise focal length (±10 %) and principal point (±5 % of the size) per image."""
    depth_range: tuple[float, float] = (500.0, 1200.0)
    """Range of camera Z of the target objects' centres (scatter)."""
    azimuth_range: tuple[float, float] | None = None
    """With elevation_range: view directions as BOP's dataset parameters; None = uniform SO(3)
    (scatter)."""
    elevation_range: tuple[float, float] | None = None
    """Elevations of the view directions (radians), with azimuth_range (scatter)."""
    targets_per_image: tuple[int, int] = (1, 3)
    """Target instances per image (uniform in the range; scatter)."""
    distractors_per_image: tuple[int, int] = (2, 6)
    """Distractors per image: other models (annotated) and procedural shapes (scatter)."""
    occluded_share: float = bounded(0.6, SHARE)
    """Share of targets that get a distractor placed in front of them (scatter)."""
    partial_view_share: float = bounded(0.1, SHARE)
    """Share of targets placed across the image border (scatter)."""
    ground_plane_share: float = bounded(0.6, SHARE)
    """Share of views where the objects rest on a textured table (the rest float before a
    background image; scatter)."""
    photo_share: float = bounded(0.5, SHARE)
    """Share of backgrounds (and ground planes) that are photo crops instead of procedural."""
    lights: tuple[int, int] = (1, 3)
    """Point or directional lights per image."""
    noise_sigma: tuple[float, float] = (0.0, 4.0)
    """Gaussian sensor noise, in 8-bit grey levels."""
    blur_share: float = bounded(0.4, SHARE)
    """Share of images blurred (scatter: Gaussian; tabletop: defocus or motion)."""
    supersample: int = bounded(1, POSITIVE)
    """Anti-aliasing: rays per pixel per axis."""
    shadow_stride: int = bounded(2, POSITIVE)
    """Shadow rays from every n-th pixel per axis, interpolated: soft shadow edges, n² fewer."""


def scaled_K(config: SynthConfig) -> np.ndarray:
    """config.K, rescaled when it is the LM camera and the image is not 640 × 480."""
    K = np.asarray(config.K, np.float64)
    if np.allclose(K, LM_K) and (config.width, config.height) != (640, 480):
        K = K.copy()
        K[0] *= config.width / 640.0
        K[1] *= config.height / 480.0
    return K
