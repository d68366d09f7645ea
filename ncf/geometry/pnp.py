"""PnP-RANSAC for the 2D-3D baseline (paper §4.2): OpenCV's EPnP on minimal sets, inlier if the
reprojection error is below τ_2D = 4 px, a fixed number of iterations, then the pose refined by
Levenberg-Marquardt on all inliers."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ncf.config import INLIER_THRESHOLD_PX
from ncf.geometry.camera import project

# OpenCV stops early once log(1 − confidence) / log(1 − w^m) iterations are reached; with this
# confidence that bound exceeds any iteration count, so all requested hypotheses run (the paper's
# fixed count). OpenCV asserts confidence < 1.
_NO_EARLY_STOP = 1.0 - 1e-12


@dataclass(frozen=True)
class PnPResult:
    """R (3, 3) cam_R_obj, t (3,) mm (NaN without a pose); inliers (N,) bool under (R, t)."""

    R: np.ndarray
    t: np.ndarray
    inliers: np.ndarray
    num_inliers: int
    has_pose: bool


def reprojection_errors(R: np.ndarray, t: np.ndarray, pts_obj: np.ndarray, uv: np.ndarray,
                        K: np.ndarray) -> np.ndarray:  # fmt: skip
    """(N,) pixels: ‖π(K, R·y + t) − uv‖; inf for points behind the camera."""
    cam = pts_obj @ R.T + t
    errors = np.linalg.norm(project(cam, K) - uv, axis=1)
    return np.where(cam[:, 2] > 0, errors, np.inf)


def pnp_ransac(
    pts_obj: np.ndarray,
    uv: np.ndarray,
    K: np.ndarray,
    iterations: int = 200,
    threshold_px: float = INLIER_THRESHOLD_PX,
    seed: int = 0,
) -> PnPResult:
    """Fits cam_R_obj, cam_t_obj to 2D-3D correspondences uv_i ≈ π(K, R·y_i + t).

    Args:
        pts_obj: (N, 3) object coordinates y, mm.
        uv: (N, 2) image points in our pixel convention (pixel centres at +0.5).
        K: (3, 3) intrinsics of that image.
        iterations: RANSAC hypotheses (the paper: 200).
        threshold_px: inlier reprojection error τ_2D.
        seed: OpenCV's RNG seed, for reproducible results.

    Returns:
        A :class:`PnPResult`; ``has_pose`` False (no exception) with fewer than 6 correspondences
        or when RANSAC finds no pose.
    """
    pts_obj = np.ascontiguousarray(pts_obj, np.float64).reshape(-1, 3)
    uv = np.ascontiguousarray(uv, np.float64).reshape(-1, 2)
    n = len(pts_obj)
    nothing = PnPResult(np.full((3, 3), np.nan), np.full(3, np.nan), np.zeros(n, bool), 0, False)
    if n < 6:
        return nothing
    # uv and K share one pixel convention and PnP is pure projective geometry: no shift here.
    cv2.setRNGSeed(seed)
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(
        pts_obj, uv, np.asarray(K, np.float64), None, iterationsCount=iterations,
        reprojectionError=threshold_px, confidence=_NO_EARLY_STOP, flags=cv2.SOLVEPNP_EPNP,
    )  # fmt: skip
    if not ok or inliers is None or len(inliers) < 4:
        return nothing
    index = inliers.ravel()
    rvec, tvec = cv2.solvePnPRefineLM(pts_obj[index], uv[index], np.asarray(K, np.float64), None,
                                      rvec, tvec)  # fmt: skip
    R = cv2.Rodrigues(rvec)[0]
    t = tvec.ravel()
    mask = reprojection_errors(R, t, pts_obj, uv, K) < threshold_px
    return PnPResult(R, t, mask, int(mask.sum()), True)
