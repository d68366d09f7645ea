"""All pictures of one estimate in a folder: the pose overlay, the coloured correspondences and
the reconstructed mesh (PLY + two renders). Used by ``ncf visualize`` and the demo report."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncf.bop.detections import Detection
from ncf.bop.images import write_rgb
from ncf.bop.ply import write_ply
from ncf.geometry.mesh import Mesh, bounding_box
from ncf.inference.estimate import PoseEstimate, PoseEstimator
from ncf.viz.overlay import correspondence_overlay, pose_overlay
from ncf.viz.reconstruction import predicted_mesh, render_views


@dataclass
class Figures:
    estimate: PoseEstimate
    files: dict[str, Path]
    """name → path: input, overlay, correspondences, and (when a surface was found) mesh,
    mesh_camera, mesh_novel."""


def write_figures(
    estimator: PoseEstimator,
    rgb: np.ndarray,
    K: np.ndarray,
    obj_id: int,
    out_dir: str | Path,
    model: Mesh,
    gt: tuple[np.ndarray, np.ndarray] | None = None,
    depth_range: tuple[float, float] | None = None,
    boxes: list[Detection] | tuple = (),
) -> Figures:
    """Estimates the pose of ``obj_id`` in ``rgb`` and writes its pictures to ``out_dir``.

    Args:
        model: the object's mesh (object frame, mm), for the contours and the colour scale.
        gt: the GT pose (cam_R_obj, cam_t_obj), drawn in green when given.
        depth_range, boxes: as :meth:`PoseEstimator.estimate` (boxes for zoom-mode runs).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    estimate = estimator.estimate(rgb, K, obj_id, depth_range=depth_range, boxes=boxes,
                                  return_correspondences=True)[0]  # fmt: skip
    pose = (estimate.cam_R_obj, estimate.cam_t_obj) if estimate.has_pose else None
    lo, size = bounding_box(model.vertices)
    files = {"input": out / "input.png", "overlay": out / "overlay.png"}
    write_rgb(files["input"], rgb)
    write_rgb(files["overlay"], pose_overlay(rgb, model, K, pose, gt))
    corr = estimate.correspondences
    files["correspondences"] = out / "correspondences.png"
    if corr is None:
        points, pts_obj = np.zeros((0, 3)), np.zeros((0, 3))
    else:  # 3D query points (NCF) or pixels (baselines)
        points = corr.pts_cam if corr.pts_cam is not None else corr.uv
        pts_obj = corr.pts_obj
    write_rgb(files["correspondences"], correspondence_overlay(rgb, K, points, pts_obj, lo, size))
    if corr is not None and corr.field is not None and len(corr.pts_cam):
        mesh = predicted_mesh(corr.field, corr.pts_cam, lo, size)
        if mesh is not None:
            files["mesh"] = out / "mesh.ply"
            write_ply(files["mesh"], mesh)
            camera_view, novel_view = render_views(mesh, K, rgb.shape[1], rgb.shape[0])
            files["mesh_camera"], files["mesh_novel"] = (
                out / "mesh_camera.png",
                out / "mesh_novel.png",
            )
            write_rgb(files["mesh_camera"], camera_view)
            write_rgb(files["mesh_novel"], novel_view)
    return Figures(estimate, files)
