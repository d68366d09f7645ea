"""Backgrounds and surface textures for synthetic images: procedural patterns and photo crops.

Procedural kinds: multi-octave value noise, stripes, checkers, random polygons, gradients. Photos:
random crops of the user's images (``--backgrounds DIR``) or, by default, of the photos that ship
inside the scikit-image wheel (astronaut, coffee, chelsea, rocket, brick, grass, gravel, ...).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from ncf.bop.images import read_rgb
from ncf.errors import DataError

PROCEDURAL_KINDS = ("noise", "stripes", "checkers", "polygons", "gradient")
_PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg")
# Photos of the scikit-image wheel that are natural colour pictures (not test patterns / scans).
_SKIMAGE_PHOTOS = (
    "astronaut.png", "brick.png", "chelsea.png", "coffee.png", "grass.png", "gravel.png",
    "hubble_deep_field.jpg", "motorcycle_left.png", "motorcycle_right.png", "rocket.jpg",
    "coins.png", "camera.png", "horse.png", "page.png", "text.png", "color.png",
)  # fmt: skip


def random_color(rng: np.random.Generator) -> np.ndarray:
    """(3,) float RGB in [0, 255], biased away from pure black and white."""
    return rng.uniform(25.0, 235.0, 3)


def value_noise(rng: np.random.Generator, height: int, width: int, octaves: int = 4) -> np.ndarray:
    """(H, W) float32 fractal value noise in [0, 1]."""
    out = np.zeros((height, width), np.float32)
    amplitude, total = 1.0, 0.0
    cells = rng.integers(2, 6)
    for _ in range(octaves):
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        out += amplitude * cv2.resize(grid, (width, height), interpolation=cv2.INTER_CUBIC)
        total += amplitude
        amplitude *= 0.5
        cells *= 2
    out /= total
    lo, hi = out.min(), out.max()
    return (out - lo) / max(hi - lo, 1e-6)


def procedural(
    rng: np.random.Generator, height: int, width: int, kind: str | None = None
) -> np.ndarray:
    """(H, W, 3) uint8 procedural texture of ``kind`` (random kind when None)."""
    kind = kind or PROCEDURAL_KINDS[rng.integers(len(PROCEDURAL_KINDS))]
    a, b = random_color(rng), random_color(rng)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    angle = rng.uniform(0, np.pi)
    along = xx * np.cos(angle) + yy * np.sin(angle)
    if kind == "noise":
        mix = value_noise(rng, height, width)
    elif kind == "stripes":
        period = rng.uniform(6.0, 60.0)
        mix = 0.5 + 0.5 * np.sin(2 * np.pi * along / period)
        if rng.random() < 0.5:
            mix = (mix > 0.5).astype(np.float32)
    elif kind == "checkers":
        size = rng.uniform(8.0, 60.0)
        across = -xx * np.sin(angle) + yy * np.cos(angle)
        mix = ((np.floor(along / size) + np.floor(across / size)) % 2).astype(np.float32)
    elif kind == "polygons":
        image = np.empty((height, width, 3), np.uint8)
        image[:] = np.round(a).astype(np.uint8)
        for _ in range(rng.integers(5, 30)):
            centre = rng.uniform([0, 0], [width, height])
            radius = rng.uniform(0.03, 0.3) * max(width, height)
            n = rng.integers(3, 8)
            angles = np.sort(rng.uniform(0, 2 * np.pi, n))
            pts = (
                centre
                + radius * rng.uniform(0.4, 1.0, (n, 1)) * np.c_[np.cos(angles), np.sin(angles)]
            )
            color = tuple(int(c) for c in np.round(random_color(rng)))
            cv2.fillPoly(image, [np.round(pts).astype(np.int32)], color)
        return image
    elif kind == "gradient":
        span = max(along.max() - along.min(), 1.0)
        mix = (along - along.min()) / span
    else:
        raise ValueError(f"unknown texture kind {kind!r}; choose from {PROCEDURAL_KINDS}")
    image = a * (1.0 - mix[..., None]) + b * mix[..., None]
    return np.clip(np.round(image), 0, 255).astype(np.uint8)


def default_photo_paths() -> list[Path]:
    """The natural photos in the installed scikit-image's data folder."""
    import skimage.data

    folder = Path(os.path.dirname(skimage.data.__file__))
    return [folder / name for name in _SKIMAGE_PHOTOS if (folder / name).is_file()]


def photo_paths(folder: str | Path) -> list[Path]:
    """Image files in ``folder`` (recursively).

    Raises:
        DataError: the folder does not exist or holds no png/jpg image.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(folder, None, "backgrounds folder not found")
    paths = sorted(p for p in folder.rglob("*") if p.suffix.lower() in _PHOTO_SUFFIXES)
    if not paths:
        raise DataError(folder, None, "no .png or .jpg images in the backgrounds folder")
    return paths


class PhotoPool:
    """Loads photos lazily (each once per process) and cuts random crops from them."""

    def __init__(self, paths: Sequence[Path]) -> None:
        self.paths = list(paths)
        self._cache: dict[Path, np.ndarray] = {}

    def crop(self, rng: np.random.Generator, height: int, width: int) -> np.ndarray:
        """(H, W, 3) uint8: a random crop (scale 0.3–1 of the photo), flipped at random, resized."""
        path = self.paths[rng.integers(len(self.paths))]
        if path not in self._cache:
            self._cache[path] = read_rgb(path)
        photo = self._cache[path]
        h, w = photo.shape[:2]
        aspect = width / height
        scale = rng.uniform(0.3, 1.0)
        ch = int(max(8, min(h, w / aspect) * scale))
        cw = int(max(8, min(w, ch * aspect)))
        y0, x0 = rng.integers(0, h - ch + 1), rng.integers(0, w - cw + 1)
        crop = photo[y0 : y0 + ch, x0 : x0 + cw]
        if rng.random() < 0.5:
            crop = crop[:, ::-1]
        return cv2.resize(np.ascontiguousarray(crop), (width, height), interpolation=cv2.INTER_AREA)


def background(
    rng: np.random.Generator, height: int, width: int, photos: PhotoPool | None, photo_share: float
) -> np.ndarray:
    """(H, W, 3) uint8: a photo crop with probability ``photo_share``, else a procedural texture,
    sometimes blended with a second procedural layer."""
    if photos is not None and photos.paths and rng.random() < photo_share:
        return photos.crop(rng, height, width)
    # Procedural patterns are made at half size and enlarged: 4× cheaper, and the slight blur
    # of the enlargement is what an out-of-focus background looks like anyway.
    h2, w2 = (height + 1) // 2, (width + 1) // 2
    image = procedural(rng, h2, w2)
    if rng.random() < 0.5:
        alpha = rng.uniform(0.2, 0.5)
        image = cv2.addWeighted(image, 1 - alpha, procedural(rng, h2, w2), alpha, 0.0)
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_LINEAR)
