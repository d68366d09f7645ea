"""Photometric augmentation of training images (the paper's: contrast, brightness, colour,
sharpness and blur)."""

from __future__ import annotations

import cv2
import numpy as np


def augment(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Random contrast, brightness, colour (saturation), sharpness and blur."""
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
