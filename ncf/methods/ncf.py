"""Full-image NCF, the paper's method: training (data, network, loss, errors) and inference.

Inference (paper §3.3): the image is remapped to the reference camera, F is computed once, the
field is queried at the centres of the ``step``-mm voxels that fill the frustum between near and
far (densely, as the paper, or coarse-to-fine), in chunks of bounded memory; points with |s| < δ
give 3D-3D correspondences (x, y) and Kabsch-RANSAC (200 hypotheses, τ = 20 mm, refit on the
inliers) fits the pose. 3D points and poses are the same in the original and the reference
camera (same centre and axes), so only the image is remapped.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch

from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.full_image import FieldBatch, NcfExamples, collate_fields
from ncf.geometry.camera import frustum_grid
from ncf.geometry.grid_search import GridHierarchy, safe_levels
from ncf.geometry.ransac import kabsch_ransac
from ncf.geometry.reference import remap_to_reference
from ncf.inference.estimate import (
    Correspondences,
    EstimateRequest,
    PoseEstimate,
    sequential_fits,
    with_timings,
)
from ncf.methods.base import ErrorsOf, NetworkEstimator, Targets, autocast, coordinate_error
from ncf.models.field import NCF
from ncf.models.hourglass import image_tensor
from ncf.models.losses import LossTerms, ncf_loss
from ncf.runs import Run

DEPTH_UNIT_OF_RADIUS = 0.5
"""The standardised depth input's unit: half the object radius."""


def standardized_depth(model_cfg: ModelConfig, dataset: NcfExamples) -> ModelConfig:
    """``model_cfg`` with the depth input centred on the median GT depth of the training
    instances, in units of half the object's radius (FieldConfig.depth_unit_mm; the raw z/f makes
    the MLP barely use depth: README, "Deviations from the paper")."""
    depths = [example.gt.cam_t_obj[2] for example in dataset.examples]
    field = dataclasses.replace(
        model_cfg.field,
        depth_centre_mm=float(np.median(depths)),
        depth_unit_mm=DEPTH_UNIT_OF_RADIUS * dataset.obj.radius,
    )
    return dataclasses.replace(model_cfg, field=field)


class NcfMethod:
    """Full-image NCF: query points in the frustum of the reference camera, L_y + L_s."""

    name = "ncf"
    zoom = False
    estimates_poses = True
    multi_object = False

    def dataset(self, cfg: TrainConfig, split: str, model_cfg: ModelConfig, augment: bool | str,
                seed: int, progress=None) -> NcfExamples:  # fmt: skip
        (obj_id,) = cfg.obj_ids
        return NcfExamples(cfg.dataset, split, obj_id, model_cfg, cfg.samples, augment, seed,
                           cfg.roll_deg if augment else 0.0)  # fmt: skip

    def prepare(self, model_cfg: ModelConfig, dataset: NcfExamples, cfg: TrainConfig
                ) -> ModelConfig:  # fmt: skip
        if cfg.depth_input == "standardized":
            model_cfg = standardized_depth(model_cfg, dataset)
        dataset.model_cfg = model_cfg
        return model_cfg

    def collate(self, items: list[dict]) -> FieldBatch:
        return collate_fields(items)

    def network(self, model_cfg: ModelConfig, num_objects: int) -> NCF:
        return NCF(model_cfg)

    def loss(self, net, batch: FieldBatch, targets: Targets, model_cfg: ModelConfig,
             precision: str) -> LossTerms:  # fmt: skip
        with autocast(batch.image.device, precision):
            outputs = net(batch.image, batch.pts_cam)
        outputs = [out.float() for out in outputs]
        return ncf_loss(outputs, batch.sdf, targets(batch.coords_mm, batch.obj), model_cfg.loss)

    @torch.no_grad()
    def errors(self, model, batch: FieldBatch, targets: Targets, model_cfg: ModelConfig
               ) -> ErrorsOf:  # fmt: skip
        out = model(batch.image, batch.pts_cam)[-1]
        return field_errors(out, batch.coords_mm, batch.sdf, batch.obj, targets, model_cfg)

    def estimator(self, model, run: Run, device, config: InferenceConfig,
                  channels_last: bool = True) -> NcfEstimator:  # fmt: skip
        return NcfEstimator(model, run, device, config, channels_last)


def field_errors(out, coords_mm, sdf, obj, targets: Targets, model_cfg: ModelConfig) -> ErrorsOf:
    """``coord_error_mm`` over near-surface points (|SDF| < δ) and ``sdf_error_mm``
    (mean |clamp(ŝ) − clamp(s)|) per example, for any field output."""
    clamp = model_cfg.loss.sdf_clamp
    errors = {"coord_error_mm": coordinate_error(out.coords, coords_mm, obj, sdf.abs() < clamp,
                                                 targets)}  # fmt: skip
    sdf_pred = out.sdf.float().clamp(-clamp, clamp)
    errors["sdf_error_mm"] = (sdf_pred - sdf.clamp(-clamp, clamp)).abs().mean(-1).tolist()
    return errors


class NcfEstimator(NetworkEstimator):
    """A trained full-image NCF run (see the module docstring)."""

    model: NCF
    needs_boxes = False

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._grids: dict = {}

    # -- the steps ----------------------------------------------------------------------------

    @torch.inference_mode()
    def features(self, rgb: np.ndarray, K: np.ndarray) -> torch.Tensor:
        """(1, C, h, w) the last stack's feature map of the image remapped to the reference."""
        image = remap_to_reference(rgb, np.asarray(K, np.float64), self.cfg.camera)
        with self.autocast():
            maps = self.model.encoder(self.image_batch(image_tensor(image)))[-1]
        self.synchronize()
        return maps

    @torch.inference_mode()
    def field(self, maps: torch.Tensor, pts_cam: np.ndarray, obj_id: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """The field at (N, 3) camera points, mm, in chunks: sdf (N,) mm (far where a near-surface
        head says so: :meth:`FieldOutput.correspondence_sdf`), coords (N, 3) mm in
        the object frame, inside (N,) bool (projects into the reference image)."""
        sdf, coords, inside = [], [], []
        for start in range(0, len(pts_cam), self.config.chunk):
            chunk = torch.from_numpy(pts_cam[start : start + self.config.chunk]).to(self.device)
            with self.autocast():
                out = self.model.query(maps, chunk[None].float())
            gated = out.correspondence_sdf(self.cfg.loss, self.config)
            sdf.append(gated[0].float().cpu().numpy())
            coords.append(out.coords[0].float().cpu().numpy())
            inside.append(out.inside[0].cpu().numpy())
        if not sdf:
            return np.zeros(0, np.float32), np.zeros((0, 3), np.float32), np.zeros(0, bool)
        centre, half = self.normalization(obj_id)
        coords_mm = np.concatenate(coords).astype(np.float64) * half + centre
        return np.concatenate(sdf), coords_mm, np.concatenate(inside)

    def query_points(
        self, K: np.ndarray, width: int, height: int, depth_range: tuple[float, float],
        obj_id: int,
    ) -> tuple[np.ndarray, GridHierarchy | None]:  # fmt: skip
        """(N, 3) the paper's query points — centres of the step-mm voxels of the frustum — and
        their coarse-to-fine hierarchy (None when dense); both kept for the next image with the
        same camera and depth range."""
        key = (np.asarray(K, np.float64).tobytes(), width, height, *depth_range, obj_id)
        if key not in self._grids:
            near, far = depth_range
            points = frustum_grid(K, width, height, near, far, self.config.step_mm)
            levels = self.levels(obj_id)
            origin = np.array([0.0, 0.0, near])  # frustum_grid's voxel corner
            hierarchy = (
                GridHierarchy(points, self.config.step_mm, origin, levels) if levels else None
            )
            self._grids = {key: (points, hierarchy)}  # one camera at a time is the common case
        return self._grids[key]

    def levels(self, obj_id: int) -> int:
        half = self.normalization(obj_id)[1]
        return safe_levels(self.config.step_mm, float(half.min()), self.config.levels)

    def correspondences(
        self, maps: torch.Tensor, points: np.ndarray, near: float, obj_id: int,
        hierarchy: GridHierarchy | None = None,
    ) -> tuple[Correspondences, int]:  # fmt: skip
        """Near-surface correspondences among ``points`` (dense, or coarse-to-fine over
        ``hierarchy`` or a hierarchy built here) and the number of field evaluations spent."""
        delta = self.cfg.loss.sdf_clamp
        levels = self.levels(obj_id)
        if levels > 0:

            def sdf_only(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                s, _, inside = self.field(maps, pts, obj_id)
                return s, inside

            if hierarchy is None:
                origin = np.array([0.0, 0.0, near])
                hierarchy = GridHierarchy(points, self.config.step_mm, origin, levels)
            search = hierarchy.search(sdf_only, delta, trusted=delta)
            points, evaluations = search.points, search.evaluations
        else:
            evaluations = len(points)
        sdf, coords, inside = self.field(maps, points, obj_id)
        keep = inside & (np.abs(sdf) < delta)
        found = Correspondences(points[keep].astype(np.float64), coords[keep], sdf[keep],
                                np.zeros(int(keep.sum()), bool))  # fmt: skip
        return found, evaluations

    # -- the whole method ---------------------------------------------------------------------

    def estimate_known(self, rgb: np.ndarray, K: np.ndarray, obj_id: int,
                       request: EstimateRequest, around: tuple[np.ndarray, float] | None = None,
                       ) -> list[PoseEstimate]:  # fmt: skip
        """The paper's method (the request's boxes are not used: it searches the frustum).

        Args:
            around: (centre (3,), radius) mm — query only points within the radius of a centre
                (tracking: the previous frame's object centre and the object's radius + margin).
        """
        began = time.perf_counter()
        depth_range = request.depth_range or self.run.objects[obj_id].depth_range
        maps = self.features(rgb, K)
        timings = {"features": time.perf_counter() - began}
        mark = time.perf_counter()
        height, width = rgb.shape[:2]
        points, hierarchy = self.query_points(K, width, height, depth_range, obj_id)
        if around is not None:
            centre, radius = around
            points = points[np.linalg.norm(points - np.asarray(centre), axis=1) < radius]
            hierarchy = None
        found, evaluations = self.correspondences(maps, points, depth_range[0], obj_id, hierarchy)
        if request.keep:
            found.field = lambda pts: self.field(maps, np.asarray(pts, np.float32), obj_id)
        timings["field"] = time.perf_counter() - mark
        mark = time.perf_counter()
        estimates = self.fit(found, evaluations, request.max_instances, request.keep)
        timings["ransac"] = time.perf_counter() - mark
        timings["total"] = time.perf_counter() - began
        return with_timings(estimates, timings)

    def fit(self, found: Correspondences, evaluations: int, max_instances: int, keep: bool
            ) -> list[PoseEstimate]:  # fmt: skip
        """Kabsch-RANSAC on 3D-3D correspondences, instance after instance."""
        return kabsch_fits(self.config, found, evaluations, max_instances, keep)


def kabsch_fits(cfg: InferenceConfig, found: Correspondences, evaluations: int,
                max_instances: int, keep: bool) -> list[PoseEstimate]:  # fmt: skip
    """Kabsch-RANSAC (``cfg``'s hypotheses, τ and seed) on 3D-3D correspondences, instance after
    instance (at most ``max_instances``); ``evaluations`` field evaluations were spent on them."""

    def solve(which: np.ndarray, attempt: int):
        result = kabsch_ransac(found.pts_obj[which], found.pts_cam[which], cfg.iterations,
                               cfg.threshold_mm, seed=cfg.seed + attempt,
                               confidence=cfg.confidence)  # fmt: skip
        return result.has_pose, result.R, result.t, result.inliers

    return sequential_fits(found, solve, 3, cfg.min_inliers, evaluations, max_instances, keep)
