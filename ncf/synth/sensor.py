"""What the camera does to a rendered image: blur, colour gains, sensor noise, 8-bit rounding;
and for the tabletop composition also exposure, white balance, defocus, motion blur and JPEG."""

from __future__ import annotations

import functools

import cv2
import numpy as np

from ncf.synth.config import SynthConfig
from ncf.synth.textures import value_noise


def sensor(rng: np.random.Generator, config: SynthConfig, rgb: np.ndarray) -> np.ndarray:
    """Blur, per-channel gain, vignetting-free Gaussian + low-frequency noise, 8-bit rounding."""
    image = rgb.astype(np.float32)
    if rng.random() < config.blur_share:
        image = cv2.GaussianBlur(image, (0, 0), rng.uniform(0.4, 1.2))
    image *= np.clip(1.0 + rng.normal(0.0, 0.04, 3), 0.85, 1.15).astype(np.float32)
    sigma = rng.uniform(*config.noise_sigma)
    if sigma > 0:
        h, w = image.shape[:2]
        image += np.float32(sigma) * _noise_crop(rng, h, w)
        image += (sigma * 2.0 * (value_noise(rng, h, w, octaves=2) - 0.5))[..., None]
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


@functools.cache
def _noise_tile() -> np.ndarray:
    """A fixed (1024, 1024, 3) tile of standard Gaussian noise, made once per process."""
    return np.random.default_rng(20220101).standard_normal((1024, 1024, 3), dtype=np.float32)


def _noise_crop(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """(H, W, 3) standard Gaussian noise: a random crop of the tile, flipped and channel-shuffled
    at random (drawing fresh noise for every image costs more than the rest of the sensor)."""
    tile = _noise_tile()
    if height > tile.shape[0] or width > tile.shape[1]:
        return rng.standard_normal((height, width, 3), dtype=np.float32)
    y, x = rng.integers(0, tile.shape[0] - height + 1), rng.integers(0, tile.shape[1] - width + 1)
    crop = tile[y : y + height, x : x + width]
    if rng.random() < 0.5:
        crop = crop[::-1]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return crop[..., rng.permutation(3)]


def camera_effects(rng: np.random.Generator, config: SynthConfig, rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: what a hand-held camera does to the light of ``rgb`` (H, W, 3) uint8.

    Exposure off by up to ×0.6–×1.5 and white balance by up to ±20 % per channel (automatic
    settings are never exact); with probability ``config.blur_share`` defocus (a disc of radius
    0.5–2 px) or motion blur (a line of 2–8 px, any direction); noise of ``config.noise_sigma``
    grey levels that grows with brightness (shot noise) plus low-frequency noise; 8-bit
    rounding; with probability 1/2 a JPEG round trip at quality 35–95.
    """
    image = rgb.astype(np.float32)
    image *= np.float32(np.exp(rng.uniform(np.log(0.6), np.log(1.5))))
    image *= np.clip(1.0 + rng.normal(0.0, 0.07, 3), 0.8, 1.2).astype(np.float32)
    if rng.random() < config.blur_share:
        if rng.random() < 0.5:
            kernel = _disc_kernel(rng.uniform(0.5, 2.0))
        else:
            kernel = _line_kernel(rng.uniform(2.0, 8.0), rng.uniform(0.0, np.pi))
        image = cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REFLECT)
    sigma = rng.uniform(*config.noise_sigma)
    if sigma > 0:
        h, w = image.shape[:2]
        shot = np.sqrt(np.clip(image, 0.0, 255.0) / 128.0)
        image += np.float32(sigma) * shot * _noise_crop(rng, h, w)
        image += (sigma * 2.0 * (value_noise(rng, h, w, octaves=2) - 0.5))[..., None]
    out = np.clip(image + 0.5, 0, 255).astype(np.uint8)
    if rng.random() < 0.5:
        quality = int(rng.integers(35, 96))
        _, encoded = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, quality])
        out = cv2.imdecode(encoded, cv2.IMREAD_UNCHANGED)
    return out


def _disc_kernel(radius: float) -> np.ndarray:
    """(k, k) float32 an anti-aliased disc of ``radius`` px, summing to 1."""
    half = int(np.ceil(radius))
    y, x = np.mgrid[-half : half + 1, -half : half + 1]
    kernel = np.clip(radius + 0.5 - np.hypot(x, y), 0.0, 1.0).astype(np.float32)
    return kernel / kernel.sum()


def _line_kernel(length: float, angle: float) -> np.ndarray:
    """(k, k) float32 an anti-aliased line of ``length`` px at ``angle`` radians, summing to 1."""
    half = int(np.ceil(length / 2)) + 1
    scale = 8  # drawn at 8× and shrunk: sub-pixel ends
    canvas = np.zeros(((2 * half + 1) * scale,) * 2, np.float32)
    centre = np.array([half + 0.5, half + 0.5]) * scale
    step = np.array([np.cos(angle), np.sin(angle)]) * length / 2 * scale
    a, b = np.round(centre - step).astype(int), np.round(centre + step).astype(int)
    cv2.line(canvas, tuple(int(v) for v in a), tuple(int(v) for v in b), 1.0, thickness=scale)
    kernel = cv2.resize(canvas, (2 * half + 1,) * 2, interpolation=cv2.INTER_AREA)
    return kernel / kernel.sum()
