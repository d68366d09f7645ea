"""Inference of the 2D-3D baselines (BL-full / BL-visib, paper §4.2): every pixel of the
reference image → (y, q); pixels with q > 0.5 give 2D-3D correspondences, mapped back to the
input image, and PnP-RANSAC (EPnP, 4 px, 200 iterations, LM refinement) fits the pose. The same
:class:`PoseEstimate` as NCF comes out, so CSVs, timings and pictures are shared."""

from __future__ import annotations

import time

import numpy as np
import torch

from ncf.geometry.camera import pixel_centers
from ncf.geometry.pnp import pnp_ransac
from ncf.geometry.reference import reference_K
from ncf.inference.estimate import (
    Correspondences,
    InferenceConfig,
    PoseEstimate,
    PoseEstimator,
    sequential_fits,
)
from ncf.models.baseline import Baseline

Q_THRESHOLD = 0.5


class BaselineEstimator(PoseEstimator):
    """A trained baseline run; ``estimate`` has the signature of :meth:`PoseEstimator.estimate`
    (the depth range is not needed by a 2D-3D method and is ignored)."""

    model: Baseline

    @staticmethod
    def network(model_cfg):
        return Baseline(model_cfg)

    @torch.inference_mode()
    def pixels(self, maps: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every reference pixel centre: uv_ref (P, 2), coords (P, 3) mm, q (P,)."""
        cam = self.cfg.camera
        uv = pixel_centers(cam.height, cam.width).reshape(-1, 2).astype(np.float32)
        coords, q = [], []
        for start in range(0, len(uv), self.config.chunk):
            chunk = torch.from_numpy(uv[start : start + self.config.chunk]).to(self.device)
            with self._autocast():
                out = self.model.query(maps, chunk[None])
            coords.append(out.coords[0].float().cpu().numpy())
            q.append(out.probability()[0].cpu().numpy())
        coords_mm = np.concatenate(coords).astype(np.float64) * self.half + self.centre
        return uv.astype(np.float64), coords_mm, np.concatenate(q)

    def estimate(
        self,
        rgb: np.ndarray,
        K: np.ndarray,
        depth_range: tuple[float, float] | None = None,
        return_correspondences: bool = False,
        max_instances: int = 1,
        around: tuple[np.ndarray, float] | None = None,
    ) -> list[PoseEstimate] | PoseEstimate:
        began = time.perf_counter()
        maps = self.timed_features(rgb, K)
        timings = {"features": time.perf_counter() - began}
        mark = time.perf_counter()
        uv_ref, coords, q = self.pixels(maps)
        keep = q > Q_THRESHOLD
        # Reference pixel → input pixel: same camera centre and axes, so u = K·K_ref⁻¹·u_ref.
        K = np.asarray(K, np.float64)
        back = K @ np.linalg.inv(reference_K(self.cfg.camera))
        homogeneous = np.concatenate([uv_ref[keep], np.ones((int(keep.sum()), 1))], axis=1)
        mapped = homogeneous @ back.T
        uv = mapped[:, :2] / mapped[:, 2:]
        found = Correspondences(None, coords[keep], q[keep], np.zeros(len(uv), bool), uv=uv)
        timings["field"] = time.perf_counter() - mark
        mark = time.perf_counter()
        estimates = self._fit_pnp(found, K, len(uv_ref), max_instances, return_correspondences)
        timings["ransac"] = time.perf_counter() - mark
        timings["total"] = time.perf_counter() - began
        for estimate in estimates:
            estimate.timings = dict(timings)
        return estimates if max_instances > 1 else estimates[0]

    def _fit_pnp(self, found: Correspondences, K: np.ndarray, queries: int, max_instances: int,
                 keep: bool) -> list[PoseEstimate]:  # fmt: skip
        cfg = self.config

        def solve(which: np.ndarray, attempt: int):
            result = pnp_ransac(found.pts_obj[which], found.uv[which], K, cfg.iterations,
                                cfg.threshold_px, seed=cfg.seed + attempt)  # fmt: skip
            return result.has_pose, result.R, result.t, result.inliers

        return sequential_fits(found, solve, 6, cfg.min_inliers, queries, max_instances, keep)


def load_estimator(run, device: str = "auto", config: InferenceConfig | None = None):
    """The estimator of any run folder: NCF or a baseline, as its config.json says."""
    import json
    from pathlib import Path

    path = Path(run) / "config.json"
    method = "ncf"
    if path.is_file():
        try:
            method = (
                json.loads(path.read_text(encoding="utf-8")).get("train", {}).get("method", "ncf")
            )
        except (ValueError, AttributeError):
            method = "ncf"  # PoseEstimator.load reports the broken file
    cls = PoseEstimator if method == "ncf" else BaselineEstimator
    return cls.load(run, device=device, config=config or InferenceConfig())
