"""Photometric augmentation of training images, as named recipes (``ncf train --augmentation``).

- ``mild``: the paper's kinds (contrast, brightness, colour, sharpness, blur), in narrow ranges:
  what every run before the named recipes trained with.
- ``cosypose``: CosyPose's recipe (Labbé et al., ECCV 2020): blur, then PIL's sharpness
  ×U(0, 50) p 0.3, contrast ×U(0.2, 50) p 0.3, brightness ×U(0.1, 6) p 0.5 and colour ×U(0, 20)
  p 0.3, in that order.
- ``strong``: GDR-Net's (GDRNPP's "cosy+aae", imgaug): the four PIL operations with CosyPose's
  ranges and, with its probabilities, coarse dropout, Gaussian blur, additive and
  multiplicative colour (per channel or not), per-channel inversion, Gaussian noise, linear
  contrast and partial greyscale — all in a random order, the whole block with p 0.8.

The recipes are albumentations pipelines; PIL's enhancement operations (Pillow's ImageEnhance,
which CosyPose calls) and imgaug's per-channel inversion and linear contrast, which
albumentations lacks in those forms, are albumentations transforms of a few lines. Pixel sizes
(blur, dropout cells) are GDR-Net's at its 256-pixel input, scaled to the image's size. Every
draw comes from the example's generator (``rng``): an image's augmentation is a function of
(seed, epoch, index), as training's exact resumption needs.
"""

from __future__ import annotations

import os
import random

import cv2
import numpy as np

os.environ.setdefault("NO_ALBUMENTATIONS_UPDATE", "1")  # no version check over the network
import albumentations as A
from PIL import Image, ImageEnhance

AUGMENTATIONS = ("mild", "cosypose", "strong")
REFERENCE_SIZE = 256
"""The input size of GDR-Net's recipe, to which its pixel sizes refer."""


def augment(rgb: np.ndarray, rng: np.random.Generator, name: str = "mild") -> np.ndarray:
    """(H, W, 3) uint8 → (H, W, 3) uint8, augmented by the recipe ``name``."""
    if name == "mild":
        return mild(rgb, rng)
    if name not in AUGMENTATIONS:
        raise ValueError(f"unknown augmentation {name!r}; choose from {', '.join(AUGMENTATIONS)}")
    operations, random_order, p = _recipe(name, max(rgb.shape[:2]))
    seed = int(rng.integers(2**63))
    # One stream for every transform: set_random_seed would give each the same seed, so that
    # their draws (whether each applies, too) would be the same numbers.
    generator, py_random = np.random.default_rng(seed), random.Random(seed)
    for operation in operations:
        operation.set_random_state(generator, py_random)
    image = np.ascontiguousarray(rgb)
    if py_random.random() >= p:
        return image
    order = generator.permutation(len(operations)) if random_order else range(len(operations))
    for index in order:  # each applies with its own probability
        image = operations[index](image=image)["image"]
    return image


def mild(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random contrast, brightness, colour (saturation), sharpness and blur, in narrow ranges."""
    image = rgb.astype(np.float32)
    mean = image.mean()
    image = (image - mean) * rng.uniform(0.7, 1.3) + mean * rng.uniform(0.7, 1.3)
    grey = image.mean(axis=2, keepdims=True)
    image = grey + (image - grey) * rng.uniform(0.6, 1.4)
    blurred = cv2.GaussianBlur(image, (0, 0), 1.0)
    sharpness = rng.uniform(0.0, 2.0)  # < 1 softens, > 1 sharpens (unsharp masking)
    image = blurred + (image - blurred) * sharpness
    if rng.random() < 0.3:
        image = cv2.GaussianBlur(image, (0, 0), rng.uniform(0.3, 1.5))
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


class PilEnhance(A.ImageOnlyTransform):
    """One of PIL's ImageEnhance operations (Sharpness, Contrast, Brightness, Color) with a
    factor uniform in ``factor``: 1 is the image, 0 the degenerate one (smoothed, mean grey,
    black, greyscale), above 1 the difference from it amplified."""

    def __init__(self, enhancer: str, factor: tuple[float, float], p: float) -> None:
        super().__init__(p=p)
        self.enhancer, self.factor = getattr(ImageEnhance, enhancer), factor

    def get_params(self) -> dict:
        return {"value": self.py_random.uniform(*self.factor)}

    def apply(self, img: np.ndarray, value: float = 1.0, **_) -> np.ndarray:
        return np.asarray(self.enhancer(Image.fromarray(img)).enhance(value))


class InvertChannels(A.ImageOnlyTransform):
    """imgaug's Invert(p, per_channel=True): each channel inverted with probability ``share``."""

    def __init__(self, share: float, p: float) -> None:
        super().__init__(p=p)
        self.share = share

    def get_params(self) -> dict:
        return {"flip": [self.py_random.random() < self.share for _ in range(3)]}

    def apply(self, img: np.ndarray, flip: tuple = (), **_) -> np.ndarray:
        out = img.copy()
        for channel, inverted in enumerate(flip):
            if inverted:
                out[..., channel] = 255 - out[..., channel]
        return out


class LinearContrast(A.ImageOnlyTransform):
    """imgaug's LinearContrast(alpha, per_channel): 128 + α (v − 128), α uniform in ``alpha``,
    one per channel with probability ``per_channel``."""

    def __init__(self, alpha: tuple[float, float], per_channel: float, p: float) -> None:
        super().__init__(p=p)
        self.alpha, self.per_channel = alpha, per_channel

    def get_params(self) -> dict:
        count = 3 if self.py_random.random() < self.per_channel else 1
        return {"alphas": [self.py_random.uniform(*self.alpha) for _ in range(count)]}

    def apply(self, img: np.ndarray, alphas: tuple = (1.0,), **_) -> np.ndarray:
        alpha = np.asarray(alphas, np.float32)
        return np.clip(128.0 + alpha * (img.astype(np.float32) - 128.0), 0, 255).astype(np.uint8)


def _pil_operations() -> list:
    return [
        PilEnhance("Sharpness", (0.0, 50.0), p=0.3),
        PilEnhance("Contrast", (0.2, 50.0), p=0.3),
        PilEnhance("Brightness", (0.1, 6.0), p=0.5),
        PilEnhance("Color", (0.0, 20.0), p=0.3),
    ]


_RECIPES: dict[tuple[str, int], tuple[list, bool, float]] = {}


def _recipe(name: str, size: int) -> tuple[list, bool, float]:
    """(operations, in a random order?, the probability of the whole block) of the recipe
    ``name`` for images of ``size`` pixels (the longer side), built once."""
    if (name, size) in _RECIPES:
        return _RECIPES[(name, size)]
    scale = size / REFERENCE_SIZE
    if name == "cosypose":  # PIL's GaussianBlur radius 1–3 (its σ), at the reference size
        blur = A.GaussianBlur(sigma_limit=(1.0 * scale, 3.0 * scale), p=0.4)
        recipe = ([blur, *_pil_operations()], False, 1.0)
    else:
        cells = 0.05 * REFERENCE_SIZE  # imgaug's size_percent 0.05: a 13 × 13 grid of cells
        holes = round(0.2 * cells * cells)  # a fifth of them dropped
        operations = [
            A.CoarseDropout(num_holes_range=(holes, holes), fill=0, p=0.5,
                            hole_height_range=(1 / cells, 1 / cells),
                            hole_width_range=(1 / cells, 1 / cells)),
            A.GaussianBlur(sigma_limit=(1e-3, 3.0 * scale), p=0.4),
            *_pil_operations(),
            A.OneOf([A.RGBShift(25, 25, 25, p=0.3),
                     A.RandomBrightnessContrast((-25 / 255, 25 / 255), (0, 0), p=0.7)], p=0.5),
            InvertChannels(0.2, p=0.3),
            A.OneOf([A.MultiplicativeNoise((0.6, 1.4), per_channel=True, p=0.5),
                     A.MultiplicativeNoise((0.6, 1.4), per_channel=False, p=0.5)], p=0.5),
            A.MultiplicativeNoise((0.6, 1.4), per_channel=False, p=0.5),
            A.GaussNoise(std_range=(10 / 255, 10 / 255), per_channel=True, p=0.1),
            LinearContrast((0.5, 2.2), per_channel=0.3, p=0.5),
            A.ColorJitter(brightness=0, contrast=0, saturation=(0.0, 1.0), hue=0, p=0.5),
        ]  # fmt: skip
        recipe = (operations, True, 0.8)
    _RECIPES[(name, size)] = recipe
    return recipe
