"""From a 2D detection to the zoom that zoom-mode inference looks through.

The zoom is centred on the box's centre; the object's distance comes from the box's size: the
bounding sphere's projected radius is taken as ``box_ratio`` × half the box diagonal (``box_ratio``
measured on the training instances and kept in the run), and the distance at which the sphere
has that silhouette follows (:func:`ncf.geometry.zoom.distance_from_sphere`). How large an
object looks depends on how it is turned (a ruler end-on or side-on), so this distance is off by
a median 6–11 % and up to 40 % for the ruler (``experiments/box_distance.py``): inference looks
again through a zoom onto the pose it found (``InferenceConfig.zoom_refine``). The query points
are the voxel centres of the zoom's frustum within ± ``depth_extent`` radii of the distance.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import cv2
import numpy as np

from ncf.bop.detections import Detection
from ncf.config import ZoomConfig
from ncf.geometry.mesh import bounding_sphere
from ncf.geometry.zoom import Zoom, distance_from_sphere, zoom_on, zoom_on_point
from ncf.inference.estimate import EstimateRequest, PoseEstimate, no_pose, with_timings
from ncf.runs import Run


def box_distance(box: tuple[float, float, float, float], K: np.ndarray, radius: float,
                 box_ratio: float) -> float:  # fmt: skip
    """The object's distance (mm) implied by its box [x, y, w, h] (see the module docstring)."""
    _, _, w, h = box
    focal = float(np.sqrt(K[0, 0] * K[1, 1]))
    return distance_from_sphere(box_ratio * np.hypot(w, h) / 2.0, radius, focal)


def sphere_box_ratio(box: tuple[float, float, float, float], K: np.ndarray,
                     centre_cam: np.ndarray, radius: float) -> float:  # fmt: skip
    """The bounding sphere's projected radius over half the box diagonal for one instance
    whose sphere centre is at ``centre_cam`` (3,) mm: what ``box_ratio`` is the median of."""
    distance = float(np.linalg.norm(centre_cam))
    focal = float(np.sqrt(K[0, 0] * K[1, 1]))
    projected = focal * radius / np.sqrt(max(distance**2 - radius**2, 1e-9))
    return float(projected / max(np.hypot(box[2], box[3]) / 2.0, 1e-6))


class ZoomPlanner:
    """Zooms of a run's objects from detections (one per box) and from estimated poses."""

    def __init__(self, run: Run, cfg: ZoomConfig) -> None:
        self.run, self.cfg = run, cfg
        self.depth_extent, self.cells = cfg.depth_extent, cfg.cells
        self.spheres = {i: bounding_sphere(run.load_model(i).vertices) for i in run.obj_ids}

    def zoom(self, K: np.ndarray, box: Detection) -> Zoom:
        _, radius = self.spheres[box.obj_id]
        ratio = self.run.objects[box.obj_id].box_ratio
        distance = box_distance(box.bbox, K, radius, ratio)
        return zoom_on(K, np.asarray(box.centre), distance, radius, self.cfg.size, self.cfg.fill)

    def zoom_on_pose(self, K: np.ndarray, obj_id: int, cam_R_obj: np.ndarray,
                     cam_t_obj: np.ndarray) -> Zoom:  # fmt: skip
        """The zoom onto an estimated pose: its bounding sphere's centre and distance."""
        centre_obj, radius = self.spheres[obj_id]
        centre = cam_R_obj @ centre_obj + cam_t_obj
        return zoom_on_point(K, centre, radius, self.cfg.size, self.cfg.fill)

    def warp(self, rgb: np.ndarray, K: np.ndarray, zoom: Zoom) -> np.ndarray:
        """(S, S, 3) uint8: the zoomed image."""
        return cv2.warpPerspective(rgb, zoom.homography(K), (zoom.size, zoom.size),
                                   flags=cv2.INTER_LINEAR)  # fmt: skip

    def step_mm(self, obj_id: int) -> float:
        """The query voxel edge for ``obj_id``: its diameter / cells."""
        return 2.0 * self.spheres[obj_id][1] / self.cells

    def query_points(self, zoom: Zoom, obj_id: int) -> np.ndarray:
        """(N, 3) zoom-frame query points, mm (see the module docstring)."""
        return zoom.query_grid(self.depth_extent, self.step_mm(obj_id))


def through_zooms(planner: ZoomPlanner, K: np.ndarray, obj_id: int, request: EstimateRequest,
                  refine: int, look: Callable[[Zoom, dict], PoseEstimate],
                  candidates: int = 1) -> list[PoseEstimate]:  # fmt: skip
    """At most ``max_instances`` estimates, from the request's best ``max_instances`` ×
    ``candidates`` boxes (best score first): ``look(zoom, timings)`` through each box's zoom,
    then ``refine`` times through a zoom onto the pose found (kept when it has a pose). With
    one candidate per instance, one estimate per box in the boxes' order; with more, the
    estimates with the most inliers, one per instance (an estimate whose origin lies within the
    object's bounding radius of a kept one's sees the same instance). No box: one estimate
    without a pose."""
    out = []
    for box in request.boxes[: request.max_instances * candidates]:
        began = time.perf_counter()
        timings = {"features": 0.0, "field": 0.0, "ransac": 0.0}
        estimate = look(planner.zoom(K, box), timings)
        for _ in range(refine):
            if not estimate.has_pose:
                break
            zoom = planner.zoom_on_pose(K, obj_id, estimate.cam_R_obj, estimate.cam_t_obj)
            again = look(zoom, timings)
            estimate = again if again.has_pose else estimate
        timings["total"] = time.perf_counter() - began
        out += with_timings([estimate], timings)
    if candidates > 1:
        out = distinct_best(out, request.max_instances, planner.spheres[obj_id][1])
    return out or [no_pose("no detection of the object")]


def distinct_best(estimates: list[PoseEstimate], count: int, radius_mm: float
                  ) -> list[PoseEstimate]:  # fmt: skip
    """The ``count`` estimates of most inliers (ties: the earlier box), skipping those whose
    origin lies within ``radius_mm`` of a kept pose's (the same instance seen twice)."""
    kept: list[PoseEstimate] = []
    for estimate in sorted(estimates, key=lambda e: -e.score):
        if len(kept) == count:
            break
        if estimate.has_pose and any(
            k.has_pose and np.linalg.norm(estimate.cam_t_obj - k.cam_t_obj) < radius_mm
            for k in kept
        ):
            continue
        kept.append(estimate)
    return kept
