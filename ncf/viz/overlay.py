"""Pictures of an estimate: the model's contour at a pose, and correspondences coloured by their
predicted object coordinates (the paper's Fig. 1: x, y, z of the object frame → R, G, B)."""

from __future__ import annotations

import cv2
import numpy as np

from ncf.geometry.camera import project
from ncf.geometry.mesh import Mesh
from ncf.render.raycast import raycast

ESTIMATE_COLOUR = (255, 60, 60)
GT_COLOUR = (60, 255, 60)


def silhouette(mesh: Mesh, R: np.ndarray, t: np.ndarray, K: np.ndarray, width: int, height: int):
    """(H, W) bool: pixels whose centre ray hits the mesh at pose (R, t)."""
    return raycast([mesh], [(R, t)], K, width, height).instance >= 0


def draw_contour(rgb: np.ndarray, mask: np.ndarray, colour: tuple[int, int, int], width: int = 2):
    """A copy of ``rgb`` (H, W, 3) uint8 with the outer contour of ``mask`` drawn on."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = np.ascontiguousarray(rgb.copy())
    cv2.drawContours(out, contours, -1, colour, width, lineType=cv2.LINE_AA)
    return out


def pose_overlay(
    rgb: np.ndarray,
    mesh: Mesh,
    K: np.ndarray,
    estimate: tuple[np.ndarray, np.ndarray] | None,
    gt: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(H, W, 3) uint8: the image darkened a little, the GT contour in green and the estimated
    one in red (either may be None)."""
    height, width = rgb.shape[:2]
    out = (rgb.astype(np.float32) * 0.8).astype(np.uint8)
    if gt is not None:
        out = draw_contour(out, silhouette(mesh, *gt, K, width, height), GT_COLOUR)
    if estimate is not None:
        out = draw_contour(out, silhouette(mesh, *estimate, K, width, height), ESTIMATE_COLOUR)
    return out


def coordinate_colours(pts_obj: np.ndarray, lo: np.ndarray, size: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 colours: object coordinates scaled from the model's bounding box to [0, 255]."""
    unit = (np.asarray(pts_obj, np.float64) - lo) / np.maximum(size, 1e-9)
    return (np.clip(unit, 0.0, 1.0) * 255.0).round().astype(np.uint8)


def correspondence_overlay(
    rgb: np.ndarray,
    K: np.ndarray,
    pts_cam: np.ndarray,
    pts_obj: np.ndarray,
    lo: np.ndarray,
    size: np.ndarray,
) -> np.ndarray:
    """(H, W, 3) uint8: the image in grey with each correspondence drawn at the projection of its
    query point x (N, 3) — or at its pixel, for (N, 2) 2D points — coloured by its predicted
    object coordinates y; nearer points drawn last."""
    grey = cv2.cvtColor(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
    out = (grey.astype(np.float32) * 0.5).astype(np.uint8)
    if len(pts_cam) == 0:
        return out
    colours = coordinate_colours(pts_obj, lo, size)
    pts_cam = np.asarray(pts_cam, np.float64)
    if pts_cam.shape[1] == 2:
        uv, order = pts_cam, np.arange(len(pts_cam))
    else:
        uv, order = project(pts_cam, K), np.argsort(-pts_cam[:, 2])  # far first
    height, width = rgb.shape[:2]
    radius = max(1, round(min(width, height) / 240))
    for i in order:
        u, v = uv[i]
        if 0 <= u < width and 0 <= v < height:
            cv2.circle(out, (int(u), int(v)), radius, tuple(int(c) for c in colours[i]), -1)
    return out
