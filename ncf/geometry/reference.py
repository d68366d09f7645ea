"""The fixed reference camera of full-image NCF: every input image is remapped to it (same
optical centre, the reference intrinsics), so that depth and image features mean the same across
cameras with different focal lengths."""

from __future__ import annotations

import cv2
import numpy as np

from ncf.config import CameraConfig
from ncf.geometry.camera import reference_homography


def reference_K(cam: CameraConfig) -> np.ndarray:
    """(3, 3) the reference camera's intrinsics (principal point at the image centre)."""
    return np.array(
        [[cam.focal, 0.0, cam.width / 2.0], [0.0, cam.focal, cam.height / 2.0], [0, 0, 1.0]]
    )


def remap_to_reference(
    rgb: np.ndarray, K: np.ndarray, cam: CameraConfig, R: np.ndarray | None = None
) -> np.ndarray:
    """(H_ref, W_ref, 3) uint8: the image as the reference camera would have taken it (turned
    by ``R`` about its centre when given: see :func:`reference_homography`)."""
    H = reference_homography(K, reference_K(cam), R)
    return cv2.warpPerspective(rgb, H, (cam.width, cam.height), flags=cv2.INTER_LINEAR)
