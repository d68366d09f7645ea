"""The paper's 2D-3D baselines BL-full and BL-visib (paper §4.2), full-image and zoom mode.

Training: the same F and MLP sizes as NCF on pixels only (no depth), the object coordinates of
the surface seen at a pixel and "object at p" (full silhouette for BL-full, visible part for
BL-visib). Inference: every pixel of the network's image → (y, q); pixels with q > 0.5 give
2D-3D correspondences, mapped back to the input image, and PnP-RANSAC (EPnP, 4 px, 200
iterations, LM refinement) fits the pose in the real camera. The output is the same
:class:`PoseEstimate` as NCF's, so CSVs, timings and pictures are shared.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.examples import InstanceSet
from ncf.datasets.pixels import MaskKind, PixelBatch, PixelExamples, collate_pixels
from ncf.datasets.zoom import ZoomJitter, ZoomPixelExamples
from ncf.geometry.camera import pixel_centers
from ncf.geometry.pnp import pnp_ransac
from ncf.geometry.reference import reference_K, remap_to_reference
from ncf.geometry.zoom import Zoom
from ncf.inference.estimate import (
    Correspondences,
    EstimateRequest,
    PoseEstimate,
    sequential_fits,
    with_timings,
)
from ncf.methods.base import ErrorsOf, NetworkEstimator, Targets, autocast, coordinate_error
from ncf.methods.zoom import ZoomPlanner, through_zooms
from ncf.models.baseline import Baseline, baseline_loss
from ncf.models.hourglass import image_tensor
from ncf.models.losses import LossTerms
from ncf.runs import Run

Q_THRESHOLD = 0.5
"""Pixels with q above this are the object's (the paper's)."""


class BaselineMethod:
    """BL-full (``mask="full"``) or BL-visib (``"visib"``), full-image or zoom mode."""

    def __init__(self, mask: MaskKind, zoom: bool) -> None:
        self.mask, self.zoom = mask, zoom
        self.name = f"bl-{mask}"
        self.estimates_poses = True
        self.multi_object = zoom

    def dataset(self, cfg: TrainConfig, split: str, model_cfg: ModelConfig, augment: bool | str,
                seed: int, progress=None) -> InstanceSet:  # fmt: skip
        roll = cfg.roll_deg if augment else 0.0
        if self.zoom:
            jitter = ZoomJitter(cfg.jitter_shift, cfg.jitter_scale, roll)
            return ZoomPixelExamples(cfg.dataset, split, cfg.obj_ids, model_cfg.zoom,
                                     cfg.zoom_samples, jitter, augment, seed,
                                     mask=self.mask)  # fmt: skip
        (obj_id,) = cfg.obj_ids
        return PixelExamples(cfg.dataset, split, obj_id, model_cfg, cfg.samples, augment, seed,
                             roll, mask=self.mask)  # fmt: skip

    def prepare(self, model_cfg: ModelConfig, dataset: InstanceSet, cfg: TrainConfig
                ) -> ModelConfig:  # fmt: skip
        return model_cfg

    def collate(self, items: list[dict]) -> PixelBatch:
        return collate_pixels(items)

    def network(self, model_cfg: ModelConfig, num_objects: int) -> Baseline:
        return Baseline(model_cfg, num_objects)

    def loss(self, net, batch: PixelBatch, targets: Targets, model_cfg: ModelConfig,
             precision: str) -> LossTerms:  # fmt: skip
        with autocast(batch.image.device, precision):
            outputs = net(batch.image, batch.uv, batch.obj)
        for out in outputs:
            out.coords, out.logits = out.coords.float(), out.logits.float()
        coords = targets(batch.coords_mm, batch.obj)
        return baseline_loss(outputs, batch.mask, coords, model_cfg.loss)

    @torch.no_grad()
    def errors(self, model, batch: PixelBatch, targets: Targets, model_cfg: ModelConfig
               ) -> ErrorsOf:  # fmt: skip
        out = model(batch.image, batch.uv, batch.obj)[-1]
        weight = batch.mask > 0.5
        errors = {"coord_error_mm": coordinate_error(out.coords, batch.coords_mm, batch.obj,
                                                     weight, targets)}  # fmt: skip
        errors["mask_error"] = ((out.probability() > Q_THRESHOLD) != weight).float().mean(-1)
        errors["mask_error"] = errors["mask_error"].tolist()
        return errors

    def estimator(self, model, run: Run, device, config: InferenceConfig,
                  channels_last: bool = True) -> BaselineEstimator:  # fmt: skip
        cls = ZoomBaselineEstimator if self.zoom else BaselineEstimator
        return cls(model, run, device, config, channels_last)


class BaselineEstimator(NetworkEstimator):
    """A trained full-image baseline run; the depth range is not needed by a 2D-3D method."""

    model: Baseline
    needs_boxes = False

    @torch.inference_mode()
    def features(self, image: np.ndarray) -> torch.Tensor:
        """(1, C, h, w) the last stack's feature map of the network's image (3, H, W)."""
        with self.autocast():
            maps = self.model.encoder(self.image_batch(image))[-1]
        self.synchronize()
        return maps

    @torch.inference_mode()
    def pixels(self, maps: torch.Tensor, size: tuple[int, int], obj: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """Every pixel centre of the network's (width, height) image: uv (P, 2), coords (P, 3)
        in the normalised object frame, q (P,)."""
        width, height = size
        uv = pixel_centers(height, width).reshape(-1, 2).astype(np.float32)
        index = torch.tensor([obj], device=self.device)
        coords, q = [], []
        for start in range(0, len(uv), self.config.chunk):
            chunk = torch.from_numpy(uv[start : start + self.config.chunk]).to(self.device)
            with self.autocast():
                out = self.model.query(maps, chunk[None], index)
            coords.append(out.coords[0].float().cpu().numpy())
            q.append(out.probability()[0].cpu().numpy())
        return uv.astype(np.float64), np.concatenate(coords).astype(np.float64), np.concatenate(q)

    def correspondences(self, image: np.ndarray, to_input: np.ndarray, obj_id: int,
                        timings: dict[str, float]) -> tuple[Correspondences, int]:  # fmt: skip
        """2D-3D correspondences of the pixels of ``image`` (3, H, W) with q > 0.5, mapped to
        the input image by the homography ``to_input`` (3, 3); and the number of pixels
        evaluated. Adds the features' and the head's seconds to ``timings``."""
        began = time.perf_counter()
        maps = self.features(image)
        timings["features"] = timings.get("features", 0.0) + time.perf_counter() - began
        began = time.perf_counter()
        size = (image.shape[2], image.shape[1])
        uv_net, coords, q = self.pixels(maps, size, self.index[obj_id])
        centre, half = self.normalization(obj_id)
        keep = q > Q_THRESHOLD
        homogeneous = np.concatenate([uv_net[keep], np.ones((int(keep.sum()), 1))], axis=1)
        mapped = homogeneous @ to_input.T
        uv = mapped[:, :2] / mapped[:, 2:]
        found = Correspondences(None, coords[keep] * half + centre, q[keep],
                                np.zeros(len(uv), bool), uv=uv)  # fmt: skip
        timings["field"] = timings.get("field", 0.0) + time.perf_counter() - began
        return found, len(uv_net)

    def estimate_known(self, rgb: np.ndarray, K: np.ndarray, obj_id: int,
                       request: EstimateRequest) -> list[PoseEstimate]:  # fmt: skip
        """PnP on the reference image's pixels (the request's depth range and boxes are not
        used by a full-image 2D-3D method)."""
        began = time.perf_counter()
        image = image_tensor(remap_to_reference(rgb, K, self.cfg.camera))
        # Reference pixel → input pixel: same camera centre and axes, so u = K·K_ref⁻¹·u_ref.
        to_input = K @ np.linalg.inv(reference_K(self.cfg.camera))
        timings: dict[str, float] = {}
        found, queries = self.correspondences(image, to_input, obj_id, timings)
        mark = time.perf_counter()
        estimates = self.fit(found, K, queries, request.max_instances, request.keep)
        timings["ransac"] = time.perf_counter() - mark
        timings["total"] = time.perf_counter() - began
        return with_timings(estimates, timings)

    def fit(self, found: Correspondences, K: np.ndarray, queries: int, max_instances: int,
            keep: bool) -> list[PoseEstimate]:  # fmt: skip
        cfg = self.config

        def solve(which: np.ndarray, attempt: int):
            result = pnp_ransac(found.pts_obj[which], found.uv[which], K, cfg.iterations,
                                cfg.threshold_px, seed=cfg.seed + attempt)  # fmt: skip
            return result.has_pose, result.R, result.t, result.inliers

        return sequential_fits(found, solve, 6, cfg.min_inliers, queries, max_instances, keep)


class ZoomBaselineEstimator(BaselineEstimator):
    """A trained zoom-mode baseline run: one PnP fit per detection, on the zoom's pixels
    mapped back to the input image (so PnP runs in the real camera, as full-image)."""

    needs_boxes = True

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.planner = ZoomPlanner(self.run, self.cfg.zoom)

    def estimate_known(self, rgb: np.ndarray, K: np.ndarray, obj_id: int,
                       request: EstimateRequest) -> list[PoseEstimate]:  # fmt: skip
        def look(zoom: Zoom, timings: dict) -> PoseEstimate:
            return self.look(rgb, K, zoom, obj_id, timings, request.keep)

        return through_zooms(self.planner, K, obj_id, request, self.config.zoom_refine, look,
                             self.config.box_candidates)

    def look(self, rgb: np.ndarray, K: np.ndarray, zoom: Zoom, obj_id: int,
             timings: dict[str, float], keep: bool) -> PoseEstimate:  # fmt: skip
        """The PnP estimate through one zoom (seconds added to ``timings``)."""
        image = image_tensor(self.planner.warp(rgb, K, zoom))
        found, queries = self.correspondences(image, _zoom_to_input(zoom, K), obj_id, timings)
        mark = time.perf_counter()
        estimate = self.fit(found, K, queries, 1, keep)[0]
        timings["ransac"] += time.perf_counter() - mark
        return estimate


def _zoom_to_input(zoom: Zoom, K: np.ndarray) -> np.ndarray:
    """(3, 3) zoom pixel → input pixel: the inverse of the zoom's homography (K_z·R·K⁻¹), in
    our pixel convention (both have pixel corners on integers, so no half-pixel term)."""
    return K @ zoom.R.T @ np.linalg.inv(zoom.K)
