"""The surface the network predicts: marching cubes (scikit-image) on the predicted SDF around the
correspondences, vertices coloured by the predicted object coordinates, and renders of that mesh
from the camera and from a novel view (the paper's Fig. 1, right)."""

from __future__ import annotations

import numpy as np
from skimage.measure import marching_cubes

from ncf.geometry.mesh import Mesh
from ncf.geometry.transforms import axis_angle_to_matrix
from ncf.render.raycast import Light, SceneObject, render
from ncf.viz.overlay import coordinate_colours


def predicted_mesh(
    field,
    pts_cam: np.ndarray,
    lo: np.ndarray,
    size: np.ndarray,
    step: float = 2.0,
    margin: float = 10.0,
    max_points: int = 2_000_000,
) -> Mesh | None:
    """The zero level set of the predicted SDF in the box around ``pts_cam``.

    Args:
        field: pts (n, 3) mm → (sdf (n,) mm, coords (n, 3) mm, inside (n,)), e.g.
            a :class:`ncf.inference.estimate.Correspondences` ``field``.
        pts_cam: (N, 3) correspondences' query points, mm (they say where the object is).
        lo, size: the model's bounding box (object frame, mm), for the colours.
        step: grid step, mm (coarsened automatically to stay under ``max_points``).

    Returns:
        A camera-frame mesh with vertex colours, or None without correspondences or surface.
    """
    if len(pts_cam) == 0:
        return None
    box_lo = pts_cam.min(0) - margin
    box_hi = pts_cam.max(0) + margin
    extent = box_hi - box_lo
    step = max(step, float(np.cbrt(np.prod(extent) / max_points)))
    axes = [box_lo[i] + step * np.arange(int(np.ceil(extent[i] / step)) + 1) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3).astype(np.float32)
    sdf, _, inside = field(grid)
    sdf = np.where(inside, sdf, np.abs(sdf) + 1.0).reshape(*(len(a) for a in axes))
    if not (sdf.min() < 0 < sdf.max()):
        return None
    vertices, faces, _, _ = marching_cubes(sdf, level=0.0, spacing=(step, step, step))
    vertices = vertices + box_lo
    _, coords, _ = field(vertices.astype(np.float32))
    colours = coordinate_colours(coords, lo, size)
    # With the SDF negative inside, marching_cubes' winding gives outward normals (tested).
    return Mesh(vertices.astype(np.float64), faces.astype(np.int64), colors=colours)


def render_views(
    mesh: Mesh, K: np.ndarray, width: int, height: int, turn_deg: float = 60.0
) -> tuple[np.ndarray, np.ndarray]:
    """(camera view, novel view), each (H, W, 3) uint8: the camera-frame ``mesh`` as seen by
    the camera, and turned by ``turn_deg`` about the vertical axis through its centre."""
    lights = [Light(direction=np.array([0.3, 0.5, 1.0]), intensity=0.8)]
    background = np.full((height, width, 3), 255, np.uint8)
    views = []
    centre = mesh.vertices.mean(0)
    for angle in (0.0, turn_deg):
        R = axis_angle_to_matrix(np.array([0.0, 1.0, 0.0]), np.deg2rad(angle))
        t = centre - R @ centre
        image = render([SceneObject(mesh, R, t, specular=0.0)], K, width, height, lights,
                       ambient=0.55, background=background)  # fmt: skip
        views.append(image.rgb)
    return views[0], views[1]
