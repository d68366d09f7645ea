"""Visible masks and visibility fractions of GT instances, as bop_toolkit computes them.

docs/evaluation.md §4.1 (the "bop19" visibility test) and §8 (scripts/calc_gt_info.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncf.bop.records import VISIBILITY_DELTA_MM, GroundTruthInfo
from ncf.geometry.camera import depth_to_distance, project
from ncf.geometry.mesh import Mesh
from ncf.render.raycast import raycast

#: calc_gt_info's default tolerance (mm); BOP used 5 mm for ITODD and the BOP'20 PBR images.


def visible_mask(dist_test: np.ndarray, dist_model: np.ndarray, delta: float) -> np.ndarray:
    """bop19 visibility of a rendered model: D_model > 0 and (D_model − D_test ≤ δ or D_test = 0).

    The difference is taken in float32, as the toolkit does. Missing test depth counts as visible.

    Args:
        dist_test: (H, W) distances of the test depth image, mm (0 = missing).
        dist_model: (H, W) distances of the rendered model, mm (0 = not covered).
        delta: tolerance δ in mm.

    Returns:
        (H, W) bool.
    """
    diff = dist_model.astype(np.float32) - dist_test.astype(np.float32)
    return (dist_model > 0) & ((diff <= delta) | (dist_test == 0))


@dataclass(frozen=True)
class InstanceVisibility:
    """GT info of one instance plus its two masks (H, W) bool: full and visible silhouette."""

    info: GroundTruthInfo
    mask: np.ndarray
    mask_visib: np.ndarray


def bbox_xywh(mask: np.ndarray) -> tuple[int, int, int, int]:
    """BOP's calc_2d_bbox of a mask: [x_min, y_min, x_max − x_min, y_max − y_min]."""
    ys, xs = np.nonzero(mask)
    return int(xs.min()), int(ys.min()), int(xs.max() - xs.min()), int(ys.max() - ys.min())


def silhouette_window(
    mesh: Mesh, pose: tuple[np.ndarray, np.ndarray], K: np.ndarray, width: int, height: int
) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """Depth of ``mesh`` alone, cast only inside the box of its projected vertices.

    Exactly :func:`ncf.render.raycast.raycast`'s depth there, and 0 outside: a pixel centre inside
    the silhouette lies within the box of the projected vertices (when they are all in front of
    the camera; otherwise every ray is cast).

    Returns:
        window (x0, y0, x1, y1) within the W × H image, and its (y1 − y0, x1 − x0) float32 depth.
    """
    R, t = pose
    pts = mesh.vertices @ np.asarray(R, np.float64).T + np.asarray(t, np.float64)
    window = (0, 0, width, height)
    if len(pts) and pts[:, 2].min() > 1e-6:
        uv = project(pts, np.asarray(K, np.float64))
        x0, y0 = np.floor(uv.min(0)).astype(int) - 1
        x1, y1 = np.ceil(uv.max(0)).astype(int) + 1
        window = (max(x0, 0), max(y0, 0), min(x1, width), min(y1, height))
    if len(pts) == 0 or window[0] >= window[2] or window[1] >= window[3]:
        return (0, 0, 0, 0), np.zeros((0, 0), np.float32)
    return window, raycast([mesh], [pose], K, width, height, window=window).depth


def render_depth_alone(
    mesh: Mesh, pose: tuple[np.ndarray, np.ndarray], K: np.ndarray, width: int, height: int
) -> np.ndarray:
    """(H, W) float32 depth of ``mesh`` alone (see :func:`silhouette_window`)."""
    (x0, y0, x1, y1), window_depth = silhouette_window(mesh, pose, K, width, height)
    depth = np.zeros((height, width), np.float32)
    depth[y0:y1, x0:x1] = window_depth
    return depth


def instance_visibility(
    mesh: Mesh,
    pose: tuple[np.ndarray, np.ndarray],
    K: np.ndarray,
    width: int,
    height: int,
    depth_test: np.ndarray,
    delta: float = VISIBILITY_DELTA_MM,
    dist_test: np.ndarray | None = None,
) -> InstanceVisibility:
    """calc_gt_info for one instance: render it alone on a 3W × 3H canvas (principal point moved
    by (+W, +H)), count its whole silhouette, and test visibility against ``depth_test``.

    Only the rays inside the object's projected box are cast and compared; the counts and boxes
    are those of the full canvas.

    Args:
        mesh: the object model, mm.
        pose: (cam_R_obj (3, 3), cam_t_obj (3,) mm).
        K: (3, 3) intrinsics of the W × H image.
        depth_test: (H, W) test depth in mm with every object and the background, 0 = missing.
        delta: visibility tolerance δ in mm.
        dist_test: ``depth_to_distance(depth_test, K)`` when the caller has it (saves time for
            the instances of one image).
    """
    K_large = np.asarray(K, np.float64).copy()
    K_large[0, 2] += width
    K_large[1, 2] += height
    (cx0, cy0, cx1, cy1), canvas_depth = silhouette_window(
        mesh, pose, K_large, 3 * width, 3 * height
    )
    silhouette = canvas_depth > 0
    # The part of the canvas window that lies in the image, in image coordinates.
    ix0, iy0 = max(cx0 - width, 0), max(cy0 - height, 0)
    ix1, iy1 = min(cx1 - width, width), min(cy1 - height, height)
    mask = np.zeros((height, width), bool)
    mask_visib = np.zeros((height, width), bool)
    if dist_test is None:
        dist_test = depth_to_distance(depth_test, K)
    if ix0 < ix1 and iy0 < iy1:
        depth_gt = canvas_depth[
            iy0 + height - cy0 : iy1 + height - cy0, ix0 + width - cx0 : ix1 + width - cx0
        ]
        block = (slice(iy0, iy1), slice(ix0, ix1))
        dist_gt = depth_to_distance(depth_gt, K, offset=(ix0, iy0))
        mask[block] = depth_gt > 0
        mask_visib[block] = visible_mask(dist_test[block], dist_gt, delta)
    px_all = int(silhouette.sum())
    px_visib = int(mask_visib.sum())
    none = (-1, -1, -1, -1)
    if px_visib > 0:
        x, y, w, h = bbox_xywh(silhouette)
        bbox_obj, bbox_visib = (x + cx0 - width, y + cy0 - height, w, h), bbox_xywh(mask_visib)
    else:
        bbox_obj = bbox_visib = none
    info = GroundTruthInfo(
        bbox_obj=bbox_obj,
        bbox_visib=bbox_visib,
        px_count_all=px_all,
        px_count_valid=int((dist_test[mask] > 0).sum()),
        px_count_visib=px_visib,
        visib_fract=px_visib / px_all if px_all > 0 else 0.0,
    )
    return InstanceVisibility(info=info, mask=mask, mask_visib=mask_visib)
