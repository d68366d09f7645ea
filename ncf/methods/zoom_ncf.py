"""Zoom-mode (object-centric) NCF: training and inference, one network for several objects.

Inference, per detection: the zoom onto the box (:mod:`ncf.methods.zoom`), F on the zoomed
image, the field at the voxel centres of the zoom's frustum around the estimated distance (dense
or coarse-to-fine, as full-image NCF), correspondences where |s| < δ, Kabsch-RANSAC — all as the
paper's method, in the zoom's frame, which is the real camera's turned about its centre; the pose
maps back exactly. Beyond the paper, ``ZoomConfig.ray_band`` keeps only the correspondences
near the middle of their viewing ray's run (:mod:`ncf.geometry.rays`).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.zoom import (
    ZoomFieldBatch,
    ZoomFieldExamples,
    ZoomJitter,
    collate_zoom_fields,
    zoom_inputs,
    zoom_scale,
)
from ncf.geometry.grid_search import GridHierarchy, safe_levels
from ncf.geometry.rays import ray_median_band
from ncf.geometry.zoom import Zoom
from ncf.inference.estimate import Correspondences, EstimateRequest, PoseEstimate
from ncf.methods.base import ErrorsOf, NetworkEstimator, Targets, autocast
from ncf.methods.ncf import field_errors, kabsch_fits
from ncf.methods.zoom import ZoomPlanner, through_zooms
from ncf.models.hourglass import image_tensor
from ncf.models.losses import LossTerms, ncf_loss
from ncf.models.zoom_field import ZoomNCF
from ncf.runs import Run


class ZoomNcfMethod:
    """NCF on zooms: cached query points, dynamic zoom-in, per-object outputs."""

    name = "ncf"
    zoom = True
    estimates_poses = True
    multi_object = True

    def dataset(self, cfg: TrainConfig, split: str, model_cfg: ModelConfig, augment: bool | str,
                seed: int, progress=None) -> ZoomFieldExamples:  # fmt: skip
        jitter = ZoomJitter(cfg.jitter_shift, cfg.jitter_scale, cfg.roll_deg if augment else 0.0)
        return ZoomFieldExamples(cfg.dataset, split, cfg.obj_ids, model_cfg.zoom,
                                 cfg.zoom_samples, jitter, augment, seed,
                                 progress=progress or (lambda done, total: None))  # fmt: skip

    def prepare(self, model_cfg: ModelConfig, dataset, cfg: TrainConfig) -> ModelConfig:
        return model_cfg

    def collate(self, items: list[dict]) -> ZoomFieldBatch:
        return collate_zoom_fields(items)

    def network(self, model_cfg: ModelConfig, num_objects: int) -> ZoomNCF:
        return ZoomNCF(model_cfg, num_objects)

    def loss(self, net, batch: ZoomFieldBatch, targets: Targets, model_cfg: ModelConfig,
             precision: str) -> LossTerms:  # fmt: skip
        with autocast(batch.image.device, precision):
            outputs = net(batch.image, batch.uv, batch.depth, batch.scale, batch.obj)
        outputs = [out.float() for out in outputs]
        return ncf_loss(outputs, batch.sdf, targets(batch.coords_mm, batch.obj), model_cfg.loss)

    @torch.no_grad()
    def errors(self, model, batch: ZoomFieldBatch, targets: Targets, model_cfg: ModelConfig
               ) -> ErrorsOf:  # fmt: skip
        out = model(batch.image, batch.uv, batch.depth, batch.scale, batch.obj)[-1]
        return field_errors(out, batch.coords_mm, batch.sdf, batch.obj, targets, model_cfg)

    def estimator(self, model, run: Run, device, config: InferenceConfig,
                  channels_last: bool = True) -> ZoomNcfEstimator:  # fmt: skip
        return ZoomNcfEstimator(model, run, device, config, channels_last)


class ZoomNcfEstimator(NetworkEstimator):
    """A trained zoom-mode NCF run (see the module docstring)."""

    model: ZoomNCF
    needs_boxes = True

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.planner = ZoomPlanner(self.run, self.cfg.zoom)


    @torch.inference_mode()
    def features(self, zoomed_rgb: np.ndarray) -> torch.Tensor:
        with self.autocast():
            maps = self.model.encoder(self.image_batch(image_tensor(zoomed_rgb)))[-1]
        self.synchronize()
        return maps

    @torch.inference_mode()
    def field(self, maps: torch.Tensor, zoom: Zoom, pts_zoom: np.ndarray, obj_id: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """The field at (N, 3) zoom-frame points, mm, in chunks: sdf (N,) mm (far where a
        near-surface head says so: :meth:`FieldOutput.correspondence_sdf`), coords (N, 3) mm
        in the object frame, inside (N,) bool (projects into the zoom)."""
        uv, depth = zoom_inputs(zoom, np.asarray(pts_zoom, np.float64))
        scale = torch.tensor([zoom_scale(zoom)], dtype=torch.float32, device=self.device)
        obj = torch.tensor([self.index[obj_id]], device=self.device)
        sdf, coords, inside = [], [], []
        for start in range(0, len(uv), self.config.chunk):
            part = slice(start, start + self.config.chunk)
            uv_t = torch.from_numpy(uv[part].astype(np.float32))[None].to(self.device)
            d_t = torch.from_numpy(depth[part].astype(np.float32))[None].to(self.device)
            with self.autocast():
                out = self.model.query(maps, uv_t, d_t, scale, obj)
            gated = out.correspondence_sdf(self.cfg.loss, self.config)
            sdf.append(gated[0].float().cpu().numpy())
            coords.append(out.coords[0].float().cpu().numpy())
            inside.append(out.inside[0].cpu().numpy() & (pts_zoom[part, 2] > 0))
        if not sdf:
            return np.zeros(0, np.float32), np.zeros((0, 3)), np.zeros(0, bool)
        centre, half = self.normalization(obj_id)
        coords_mm = np.concatenate(coords).astype(np.float64) * half + centre
        return np.concatenate(sdf), coords_mm, np.concatenate(inside)

    def correspondences(self, maps: torch.Tensor, zoom: Zoom, obj_id: int
                        ) -> tuple[Correspondences, int]:  # fmt: skip
        """Near-surface correspondences (points in the real camera frame) among the zoom's
        query points, and the field evaluations spent."""
        points = self.planner.query_points(zoom, obj_id)
        step = self.planner.step_mm(obj_id)
        half = self.normalization(obj_id)[1]
        levels = safe_levels(step, float(half.min()), self.config.levels)
        delta = self.cfg.loss.sdf_clamp
        evaluations = len(points)
        if levels > 0 and len(points):
            origin = np.array([0.0, 0.0, float(points[:, 2].min()) - step / 2.0])
            hierarchy = GridHierarchy(points, step, origin, levels)

            def sdf_only(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                s, _, inside = self.field(maps, zoom, pts, obj_id)
                return s, inside

            search = hierarchy.search(sdf_only, delta, trusted=delta)
            points, evaluations = search.points, search.evaluations
        sdf, coords, inside = self.field(maps, zoom, points, obj_id)
        keep = np.flatnonzero(inside & (np.abs(sdf) < delta))
        band = self.cfg.zoom.ray_band
        if band > 0:
            keep = keep[ray_median_band(points[keep], step, band * step)]
        pts_cam = np.asarray(points[keep], np.float64) @ zoom.R  # x_cam = Rᵀ x_zoom, as rows
        found = Correspondences(pts_cam, coords[keep], sdf[keep], np.zeros(len(keep), bool))
        return found, evaluations

    def estimate_known(self, rgb: np.ndarray, K: np.ndarray, obj_id: int,
                       request: EstimateRequest) -> list[PoseEstimate]:  # fmt: skip
        """One estimate per box of ``obj_id`` (the request's depth range is not used: a box
        gives the distance)."""

        def look(zoom: Zoom, timings: dict) -> PoseEstimate:
            return self.look(rgb, K, zoom, obj_id, timings, request.keep)

        return through_zooms(self.planner, K, obj_id, request, self.config.zoom_refine, look,
                             self.config.box_candidates)

    def look(self, rgb: np.ndarray, K: np.ndarray, zoom: Zoom, obj_id: int,
             timings: dict[str, float], keep: bool) -> PoseEstimate:  # fmt: skip
        """The estimate through one zoom (features, field, RANSAC; seconds added to
        ``timings``)."""
        mark = time.perf_counter()
        maps = self.features(self.planner.warp(rgb, K, zoom))
        timings["features"] += time.perf_counter() - mark
        mark = time.perf_counter()
        found, evaluations = self.correspondences(maps, zoom, obj_id)
        if keep:
            found.field = self._field_in_camera(maps, zoom, obj_id)
        timings["field"] += time.perf_counter() - mark
        mark = time.perf_counter()
        estimate = kabsch_fits(self.config, found, evaluations, 1, keep)[0]
        timings["ransac"] += time.perf_counter() - mark
        return estimate

    def _field_in_camera(self, maps, zoom: Zoom, obj_id: int):
        def at(pts_cam: np.ndarray):
            return self.field(maps, zoom, zoom.to_zoom(np.asarray(pts_cam, np.float64)), obj_id)

        return at
