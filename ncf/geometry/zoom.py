"""The zoomed reference camera of one object instance (object-centric NCF).

A zoom is a virtual pinhole camera with the *same optical centre* as the real one, turned so that
its optical axis passes through the object's (estimated) centre, with a focal length chosen so
that the object's bounding sphere at the estimated distance fills a fixed share of a small square
image. Because only the orientation and the intrinsics change, the zoomed image is an exact
re-rendering of the real one (the homography K_z·R·K⁻¹, whatever the scene's depth), points map
by a rotation (x_zoom = R·x_cam), and a pose found in the zoom maps back exactly:
cam_R_obj = Rᵀ·zoom_R_obj, cam_t_obj = Rᵀ·zoom_t_obj. Distances along camera rays — the ray SDF
of the training targets — do not change either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncf.geometry.camera import camera_roll, frustum_grid, reference_homography


@dataclass(frozen=True)
class Zoom:
    """One zoomed camera.

    Attributes:
        K: (3, 3) intrinsics of the ``size`` × ``size`` zoomed image, principal point at its
            centre.
        R: (3, 3) rotation from the real camera's frame to the zoom's: x_zoom = R · x_cam.
        size: the zoomed image's width and height in pixels.
        distance: the estimated distance of the object's centre from the camera centre, mm —
            on the zoom's optical axis, so its zoom-frame Z.
        radius: the object's bounding-sphere radius, mm.
    """

    K: np.ndarray
    R: np.ndarray
    size: int
    distance: float
    radius: float

    def homography(self, K_cam: np.ndarray) -> np.ndarray:
        """(3, 3) the cv2.warpPerspective map from the real image (intrinsics ``K_cam``) to the
        zoomed one."""
        return reference_homography(K_cam, self.K, self.R)

    def to_zoom(self, pts_cam: np.ndarray) -> np.ndarray:
        """(N, 3) real-camera points → (N, 3) zoom-frame points (mm)."""
        return np.asarray(pts_cam) @ self.R.T

    def pose_to_camera(self, zoom_R_obj: np.ndarray, zoom_t_obj: np.ndarray):
        """A pose in the zoom frame → (cam_R_obj (3, 3), cam_t_obj (3,)) in the real camera."""
        return self.R.T @ zoom_R_obj, self.R.T @ zoom_t_obj

    def pose_to_zoom(self, cam_R_obj: np.ndarray, cam_t_obj: np.ndarray):
        """A real-camera pose → (zoom_R_obj (3, 3), zoom_t_obj (3,))."""
        return self.R @ cam_R_obj, self.R @ cam_t_obj

    def depth_offset(self, z_zoom: np.ndarray) -> np.ndarray:
        """(z − distance) / radius: the zoom-frame depth relative to the estimated centre, in
        object radii — the field's depth input in zoom mode."""
        return (np.asarray(z_zoom) - self.distance) / self.radius

    def query_grid(self, depth_extent: float, step: float) -> np.ndarray:
        """(N, 3) zoom-frame query points: voxel centres of edge ``step`` mm filling the zoomed
        image's frustum between distance ± depth_extent · radius (see
        :func:`ncf.geometry.camera.frustum_grid`)."""
        near = max(self.distance - depth_extent * self.radius, 1.0)
        far = self.distance + depth_extent * self.radius
        return frustum_grid(self.K, self.size, self.size, near, far, step)


def rotation_to_axis(direction: np.ndarray) -> np.ndarray:
    """(3, 3) the smallest rotation R with R · d ∝ (0, 0, 1) for a unit-free ``direction`` d (3,)
    with positive z: the camera turned to look along d without turning about it more than
    needed (so a zoom near the image centre is nearly the identity)."""
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(d, z)
    s, c = np.linalg.norm(axis), float(d @ z)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def zoom_focal(distance: float, radius: float, size: int, fill: float) -> float:
    """The focal length (pixels) at which a sphere of ``radius`` at ``distance`` spans
    ``fill`` × ``size`` pixels: its silhouette has half-angle asin(r / D), i.e. a projected
    radius f · r / sqrt(D² − r²)."""
    distance = max(distance, radius * 1.05)  # the camera inside the sphere has no silhouette
    return fill * (size / 2.0) * np.sqrt(distance**2 - radius**2) / radius


def zoom_on(
    K_cam: np.ndarray,
    centre_uv: np.ndarray,
    distance: float,
    radius: float,
    size: int,
    fill: float,
    roll: float = 0.0,
) -> Zoom:
    """The zoom onto an object whose centre projects to ``centre_uv`` at ``distance``.

    Args:
        K_cam: (3, 3) intrinsics of the real camera.
        centre_uv: (2,) the object centre's image coordinates in the real image, pixels.
        distance: its (estimated) distance from the camera centre, mm.
        radius: the object's bounding-sphere radius, mm.
        size: zoomed image width = height, pixels.
        fill: share of the zoomed image that the sphere spans (e.g. 0.8).
        roll: an extra turn about the zoom's axis, radians (training augmentation).
    """
    K_cam = np.asarray(K_cam, np.float64)
    ray = np.linalg.solve(K_cam, np.array([centre_uv[0], centre_uv[1], 1.0]))
    R = camera_roll(roll) @ rotation_to_axis(ray)
    f = zoom_focal(distance, radius, size, fill)
    K = np.array([[f, 0.0, size / 2.0], [0.0, f, size / 2.0], [0.0, 0.0, 1.0]])
    return Zoom(K=K, R=R, size=size, distance=float(distance), radius=float(radius))


def zoom_on_point(
    K_cam: np.ndarray, centre_cam: np.ndarray, radius: float, size: int, fill: float,
    roll: float = 0.0,
) -> Zoom:  # fmt: skip
    """:func:`zoom_on` for a known 3D centre (3,) in the real camera frame, mm."""
    centre_cam = np.asarray(centre_cam, np.float64)
    projected = np.asarray(K_cam, np.float64) @ centre_cam
    uv = projected[:2] / projected[2]
    return zoom_on(K_cam, uv, float(np.linalg.norm(centre_cam)), radius, size, fill, roll)


def distance_from_sphere(projected_radius: float, radius: float, focal: float) -> float:
    """The distance (mm) at which a sphere of ``radius`` mm has a silhouette of
    ``projected_radius`` pixels under ``focal`` pixels (the inverse of :func:`zoom_focal`'s
    relation): D = r · sqrt(1 + (f / ρ)²)."""
    return float(radius * np.sqrt(1.0 + (focal / max(projected_radius, 1e-6)) ** 2))
