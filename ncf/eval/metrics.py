"""Pose errors exactly as bop_toolkit's pose_error.py (docs/evaluation.md §4), vectorised.

All poses are (R (3, 3), t (3,) mm), model → camera. ``pts`` are the ``models_eval`` vertices
(M, 3) in mm; ``syms`` are :func:`ncf.geometry.symmetry_transforms` outputs (R_S (S, 3, 3),
t_S (S, 3)), applied in the model frame before the GT pose.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from ncf.geometry.camera import depth_to_distance
from ncf.geometry.mesh import Mesh
from ncf.render.visibility import silhouette_window, visible_mask

_SYM_BLOCK = 64  # symmetry transforms per block: bounds memory at 64 × M × 3 doubles


def transform_pts(pts: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(M, 3) R·x + t."""
    return pts @ np.asarray(R, np.float64).T + np.asarray(t, np.float64).reshape(3)


def project_pts(pts: np.ndarray, K: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(M, 2) pixel coordinates of the posed points (misc.project_pts: P = K[R|t], no z guard)."""
    P = np.asarray(K, np.float64) @ np.hstack([R, np.asarray(t, np.float64).reshape(3, 1)])
    im = np.hstack([pts, np.ones((len(pts), 1))]) @ P.T
    return im[:, :2] / im[:, 2:3]


def _sym_poses(R_g, t_g, syms):
    R_s, t_s = syms
    R = np.asarray(R_g, np.float64) @ R_s  # (S, 3, 3)
    t = t_s @ np.asarray(R_g, np.float64).T + np.asarray(t_g, np.float64).reshape(3)  # (S, 3)
    return R, t


def mssd(R_e, t_e, R_g, t_g, pts: np.ndarray, syms) -> float:
    """Maximum Symmetry-aware Surface Distance (mm): min over S of max over x of
    ‖(R_e x + t_e) − (R_g R_S x + R_g t_S + t_g)‖."""
    est = transform_pts(pts, R_e, t_e)
    R, t = _sym_poses(R_g, t_g, syms)
    best = np.inf
    for s in range(0, len(R), _SYM_BLOCK):
        gt = np.einsum("sij,mj->smi", R[s : s + _SYM_BLOCK], pts) + t[s : s + _SYM_BLOCK, None]
        best = min(best, float(np.linalg.norm(est[None] - gt, axis=-1).max(axis=1).min()))
    return best


def mspd(R_e, t_e, R_g, t_g, K: np.ndarray, pts: np.ndarray, syms) -> float:
    """Maximum Symmetry-aware Projection Distance (px), no clipping to the image."""
    est = project_pts(pts, K, R_e, t_e)
    R, t = _sym_poses(R_g, t_g, syms)
    K = np.asarray(K, np.float64)
    best = np.inf
    for s in range(0, len(R), _SYM_BLOCK):
        Rb, tb = R[s : s + _SYM_BLOCK], t[s : s + _SYM_BLOCK]
        P = K @ np.concatenate([Rb, tb[..., None]], axis=-1)  # (S, 3, 4), as project_pts
        im = np.einsum("sij,mj->smi", P[..., :3], pts) + P[None, :, :, 3].transpose(1, 0, 2)
        proj = im[..., :2] / im[..., 2:3]
        best = min(best, float(np.linalg.norm(est[None] - proj, axis=-1).max(axis=1).min()))
    return best


def add(R_e, t_e, R_g, t_g, pts: np.ndarray) -> float:
    """Average Distance of model points (mm)."""
    return float(
        np.linalg.norm(transform_pts(pts, R_e, t_e) - transform_pts(pts, R_g, t_g), axis=1).mean()
    )


def adi(R_e, t_e, R_g, t_g, pts: np.ndarray) -> float:
    """Average distance to the closest estimated point, for indistinguishable views (mm)."""
    est = transform_pts(pts, R_e, t_e)
    gt = transform_pts(pts, R_g, t_g)
    return float(cKDTree(est).query(gt, k=1)[0].mean())


def re(R_e, R_g) -> float:
    """Rotation error in degrees: arccos((tr(R_e R_gᵀ) − 1) / 2), clipped."""
    cos = (np.trace(np.asarray(R_e) @ np.linalg.inv(R_g)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def te(t_e, t_g) -> float:
    """Translation error (mm)."""
    return float(
        np.linalg.norm(np.asarray(t_g, np.float64).reshape(3) - np.asarray(t_e).reshape(3))
    )


class DepthRenderer:
    """Renders a model's depth at a pose on the dataset's nominal canvas, caching GT renders.

    Only rays inside the model's projected box are cast (:func:`silhouette_window`), so a
    render is a (window, depth) pair rather than a full image.
    """

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self._cache: dict[object, tuple] = {}

    def render(self, mesh: Mesh, R, t, K, key: object | None = None):
        if key is not None and key in self._cache:
            return self._cache[key]
        out = silhouette_window(mesh, (R, t), K, self.width, self.height)
        if key is not None:
            self._cache[key] = out
        return out


def vsd(
    R_e,
    t_e,
    R_g,
    t_g,
    dist_test: np.ndarray,
    K: np.ndarray,
    delta: float,
    taus: Sequence[float],
    diameter: float,
    mesh: Mesh,
    renderer: DepthRenderer,
    gt_key: object | None = None,
) -> list[float]:
    """Visible Surface Discrepancy, step cost, normalised by the diameter (BOP'19), one per τ.

    Args:
        dist_test: (H, W) distance image of the test depth (:func:`depth_to_distance`).
        delta: visibility tolerance δ in mm.
        taus: misalignment tolerances as fractions of ``diameter``.
        mesh: the models_eval mesh that is rendered.
        gt_key: caches the GT render under this key (one GT, many estimates).
    """
    est_win, est_depth = renderer.render(mesh, R_e, t_e, K)
    gt_win, gt_depth = renderer.render(mesh, R_g, t_g, K, key=gt_key)
    windows = [w for w, d in ((est_win, est_depth), (gt_win, gt_depth)) if d.size]
    if not windows:
        return [1.0] * len(taus)
    x0 = min(w[0] for w in windows)
    y0 = min(w[1] for w in windows)
    x1 = max(w[2] for w in windows)
    y1 = max(w[3] for w in windows)

    def paste(win, depth):
        out = np.zeros((y1 - y0, x1 - x0), np.float32)
        if depth.size:
            out[win[1] - y0 : win[3] - y0, win[0] - x0 : win[2] - x0] = depth
        return depth_to_distance(out, K, offset=(x0, y0))

    dist_est, dist_gt = paste(est_win, est_depth), paste(gt_win, gt_depth)
    test = dist_test[y0:y1, x0:x1]
    visib_gt = visible_mask(test, dist_gt, delta)
    visib_est = visible_mask(test, dist_est, delta) | (visib_gt & (dist_est > 0))
    inter = visib_gt & visib_est
    union_count = int((visib_gt | visib_est).sum())
    if union_count == 0:
        return [1.0] * len(taus)
    comp_count = union_count - int(inter.sum())
    dists = np.abs(dist_gt[inter] - dist_est[inter]) / diameter
    return [(int((dists >= tau).sum()) + comp_count) / float(union_count) for tau in taus]
