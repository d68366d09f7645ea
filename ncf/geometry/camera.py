"""Pinhole camera: projection, back-projection, K after crop/resize, the test-time frustum grid.

Conventions (README, DESIGN §4): OpenCV axes (x right, y down, z forward), K in pixels, and pixel
(row r, col c) covers [c, c+1) × [r, r+1) of the image plane, so its centre is (c + 0.5, r + 0.5)
— the convention of the BOP renderers. With pixel corners on integers, a crop is a shift and a
resize is a scale of image coordinates, so :func:`crop_resize_K` is the only place K changes and
no code adds ±0.5 to K.
"""

from __future__ import annotations

import math

import numpy as np
import torch

Array = np.ndarray | torch.Tensor


def project(pts_cam: Array, K: Array) -> Array:
    """Perspective projection to image coordinates.

    Args:
        pts_cam: (..., N, 3) points in the camera frame, mm; z must be non-zero.
        K: (..., 3, 3) intrinsics in pixels.

    Returns:
        (..., N, 2) image coordinates (u, v) in pixels; pixel (r, c) has centre (c+0.5, r+0.5).
    """
    uvw = pts_cam @ K.swapaxes(-1, -2)
    return uvw[..., :2] / uvw[..., 2:3]


def unproject(uv: Array, depth: Array, K: Array) -> Array:
    """Back-projects image coordinates at camera depth Z (not ray length) to camera points.

    Args:
        uv: (..., N, 2) image coordinates in pixels.
        depth: (..., N) camera-frame Z in mm.
        K: (..., 3, 3) intrinsics in pixels.

    Returns:
        (..., N, 3) points in the camera frame, mm.
    """
    ones = uv[..., :1] * 0 + 1
    uv1 = _cat([uv, ones], uv)
    K_inv = torch.linalg.inv(K) if isinstance(K, torch.Tensor) else np.linalg.inv(K)
    rays = uv1 @ K_inv.swapaxes(-1, -2)
    return rays * depth[..., None]


def _cat(parts: list[Array], like: Array) -> Array:
    if isinstance(like, torch.Tensor):
        return torch.cat(parts, dim=-1)
    return np.concatenate(parts, axis=-1)


def pixel_centers(height: int, width: int) -> np.ndarray:
    """Image coordinates of every pixel centre.

    Returns:
        (H, W, 2) float64 array; entry [r, c] is (c + 0.5, r + 0.5).
    """
    v, u = np.meshgrid(np.arange(height) + 0.5, np.arange(width) + 0.5, indexing="ij")
    return np.stack([u, v], axis=-1)


def crop_resize_K(
    K: np.ndarray,
    crop_xy: tuple[float, float] = (0.0, 0.0),
    scale: float | tuple[float, float] = 1.0,
) -> np.ndarray:
    """K of the image obtained by cropping at (x0, y0) and then resizing by ``scale``.

    A crop whose top-left pixel corner is at (x0, y0) maps u → u − x0; a resize by s maps u → s·u
    (pixel corners sit on integer coordinates, so there is no half-pixel term). For a resize
    from w to w' pixels use s = w'/w (per axis when the aspect changes).

    Args:
        K: (3, 3) intrinsics of the original image.
        crop_xy: (x0, y0) top-left corner of the crop in original pixels.
        scale: s or (sx, sy).

    Returns:
        (3, 3) float64 intrinsics of the cropped and resized image.
    """
    sx, sy = (scale, scale) if np.isscalar(scale) else scale
    x0, y0 = crop_xy
    A = np.array([[sx, 0.0, -sx * x0], [0.0, sy, -sy * y0], [0.0, 0.0, 1.0]])
    return A @ np.asarray(K, dtype=np.float64)


def frustum_grid(
    K: np.ndarray, width: int, height: int, near: float, far: float, step: float = 10.0
) -> np.ndarray:
    """Test-time query points: centres of the voxels of a regular grid that fill the frustum.

    The grid is axis-aligned in the camera frame with voxel edges on multiples of ``step``
    (x, y) and starting at ``near`` (z). A voxel centre is kept when its z lies in [near, far]
    and it projects inside the image, [0, W) × [0, H).

    Args:
        K: (3, 3) intrinsics in pixels.
        width, height: image size W, H in pixels.
        near, far: camera-Z range in mm (e.g. the dataset's range of object distances).
        step: voxel edge in mm (the paper uses 10).

    Returns:
        (N, 3) float32 camera-frame points in mm, ordered by z, then y, then x.
    """
    if not 0.0 < near < far:
        raise ValueError(f"need 0 < near < far, got near={near}, far={far}")
    if step <= 0.0:
        raise ValueError(f"step must be positive, got {step}")
    K = np.asarray(K, dtype=np.float64)
    zs = near + step * (np.arange(math.floor((far - near) / step)) + 0.5)
    # Image corners back-projected at the far plane bound the frustum in x and y.
    corners = np.array([[0.0, 0.0], [width, 0.0], [0.0, height], [width, height]])
    rays = unproject(corners, np.ones(4), K)
    xy_min = np.minimum(rays[:, :2].min(0) * far, rays[:, :2].min(0) * near)
    xy_max = np.maximum(rays[:, :2].max(0) * far, rays[:, :2].max(0) * near)
    axes = [
        step * (np.arange(math.floor(lo / step), math.ceil(hi / step)) + 0.5)
        for lo, hi in zip(xy_min, xy_max, strict=True)
    ]
    points = []
    for z in zs:  # one slice at a time keeps memory at one plane of candidates
        yy, xx = np.meshgrid(axes[1], axes[0], indexing="ij")
        slab = np.stack([xx.ravel(), yy.ravel(), np.full(xx.size, z)], axis=-1)
        uv = project(slab, K)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < width) & (uv[:, 1] >= 0) & (uv[:, 1] < height)
        points.append(slab[inside])
    if not points:
        return np.zeros((0, 3), dtype=np.float32)
    return np.concatenate(points).astype(np.float32)


def depth_to_distance(
    depth: np.ndarray, K: np.ndarray, offset: tuple[int, int] = (0, 0)
) -> np.ndarray:
    """Camera-Z depth → distance from the camera centre, as bop_toolkit's
    ``misc.depth_im_to_dist_im_fast``: dist = Z·sqrt(1 + ((x − cx)/fx)² + ((y − cy)/fy)²) at
    integer pixel coordinates (x, y) (docs/evaluation.md §1 explains the half-pixel quirk).

    Args:
        depth: (H, W) depth in mm, 0 = missing (stays 0).
        K: (3, 3) intrinsics.
        offset: (x0, y0) image coordinates of depth[0, 0] when it is a window of the image.

    Returns:
        (H, W) float64 distances in mm.
    """
    K = np.asarray(K, dtype=np.float64)
    h, w = depth.shape
    xs = (np.arange(offset[0], offset[0] + w) - K[0, 2]) / K[0, 0]
    ys = (np.arange(offset[1], offset[1] + h) - K[1, 2]) / K[1, 1]
    factor = np.sqrt(1.0 + xs[None, :] ** 2 + ys[:, None] ** 2)
    return depth.astype(np.float64) * factor


def reference_homography(
    K_src: np.ndarray, K_ref: np.ndarray, R: np.ndarray | None = None
) -> np.ndarray:
    """The 3×3 map that cv2.warpPerspective needs to re-render an image for another pinhole K of
    the same camera centre (u_ref ≃ K_ref·R·K_src⁻¹·u_src), and with ``R`` (3, 3) a camera turned
    about its centre so that a point x of the source camera frame is at R·x in the new one —
    exact for a pinhole camera, whatever the scene's depth.

    OpenCV puts pixel centres on integer coordinates, we put them at +0.5 (module docstring), so
    the map is conjugated by that half-pixel shift here — the one place where it appears.

    Returns:
        (3, 3) float64 homography in OpenCV pixel coordinates, source → reference.
    """
    turn = np.eye(3) if R is None else np.asarray(R, np.float64)
    H = np.asarray(K_ref, np.float64) @ turn @ np.linalg.inv(np.asarray(K_src, np.float64))
    shift = np.array([[1.0, 0.0, -0.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]])
    return shift @ H @ np.linalg.inv(shift)


def camera_roll(angle: float) -> np.ndarray:
    """(3, 3) the rotation of a camera frame by ``angle`` (radians) about its optical axis: a
    point x of the camera frame is at camera_roll(angle) · x in the turned one."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
