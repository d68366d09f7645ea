"""What the renderer works on and returns: objects placed in the camera frame, lights, and the
per-pixel results of ray casting and of rendering."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ncf.geometry.mesh import Mesh


@dataclass(frozen=True)
class Light:
    """A point light (``position``, mm, camera frame) or a directional light (``direction``:
    where the light travels, camera frame). Colour in [0, 1]³ times intensity (linear units)."""

    position: np.ndarray | None = None
    direction: np.ndarray | None = None
    color: np.ndarray = field(default_factory=lambda: np.ones(3))
    intensity: float = 1.0

    def __post_init__(self) -> None:
        if (self.position is None) == (self.direction is None):
            raise ValueError("a Light needs exactly one of position (point) or direction")


@dataclass(frozen=True)
class SceneObject:
    """A mesh placed in the camera frame, with its surface appearance.

    Attributes:
        mesh: object-frame mesh in mm (vertex colours / texture coordinates used when present).
        cam_R_obj: (3, 3) rotation; cam_t_obj: (3,) translation in mm.
        texture: (h, w, 3) uint8 image for ``mesh.texture_uv`` / ``texture_uv_face``, or None.
        specular: Phong specular strength in [0, 1]; shininess: Phong exponent.
    """

    mesh: Mesh
    cam_R_obj: np.ndarray
    cam_t_obj: np.ndarray
    texture: np.ndarray | None = None
    specular: float = 0.15
    shininess: float = 30.0

    def posed_vertices(self) -> np.ndarray:
        """(M, 3) float64 vertices in the camera frame, mm."""
        return self.mesh.vertices @ np.asarray(self.cam_R_obj, np.float64).T + self.cam_t_obj


@dataclass(frozen=True)
class Raycast:
    """Per-pixel first hits of the rays through the pixel centres of a window.

    Attributes:
        depth: (H, W) float32 camera Z in mm, 0 where no surface is hit.
        instance: (H, W) int32 index into the list of objects, −1 for background.
        normals: (H, W, 3) float32 face normals in the camera frame (0 for background).
        triangle: (H, W) int64 face index within the hit mesh, −1 for background.
        barycentric: (H, W, 2) float32 (u, v): hit = (1−u−v)·a + u·b + v·c of its triangle.
    """

    depth: np.ndarray
    instance: np.ndarray
    normals: np.ndarray
    triangle: np.ndarray
    barycentric: np.ndarray


@dataclass(frozen=True)
class Render:
    """A rendered view: rgb (H, W, 3) uint8, depth (H, W) float32 mm, instance (H, W) int32."""

    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
