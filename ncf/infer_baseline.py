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
from ncf.infer import Correspondences, InferenceConfig, PoseEstimate, PoseEstimator, _no_pose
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
        timings: dict[str, float] = {}
        began = time.perf_counter()
        maps = self.features(rgb, K)
        if self.device.type == "cuda":
            torch.cuda.synchronize()
        timings["features"] = time.perf_counter() - began
        mark = time.perf_counter()
        uv_ref, coords, q = self.pixels(maps)
        keep = q > Q_THRESHOLD
        # Reference pixel → input pixel: same camera centre and axes, so u = K·K_ref⁻¹·u_ref.
        K = np.asarray(K, np.float64)
        back = K @ np.linalg.inv(self._reference_K())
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

    def _reference_K(self) -> np.ndarray:
        from ncf.data.dataset import reference_K

        return reference_K(self.cfg)

    def _fit_pnp(self, found: Correspondences, K: np.ndarray, queries: int, max_instances: int,
                 keep: bool) -> list[PoseEstimate]:  # fmt: skip
        cfg = self.config
        num = len(found.uv)
        remaining = np.ones(num, dtype=bool)
        estimates: list[PoseEstimate] = []
        while len(estimates) < max_instances:
            which = np.flatnonzero(remaining)
            if len(which) < 6:
                reason = "no correspondences" if num == 0 else "too few correspondences left"
                estimates.append(_no_pose(reason, num, queries, {}))
                break
            result = pnp_ransac(found.pts_obj[which], found.uv[which], K, cfg.iterations,
                                cfg.threshold_px, seed=cfg.seed + len(estimates))  # fmt: skip
            if not result.has_pose or result.num_inliers < cfg.min_inliers:
                estimates.append(_no_pose("no inliers", num, queries, {}))
                break
            inliers = np.zeros(num, dtype=bool)
            inliers[which[result.inliers]] = True
            remaining &= ~inliers
            corr = None
            if keep:
                corr = Correspondences(None, found.pts_obj, found.sdf, inliers, uv=found.uv)
            estimates.append(
                PoseEstimate(
                    result.R,
                    result.t,
                    float(result.num_inliers),
                    num,
                    result.num_inliers,
                    queries,
                    correspondences=corr,
                )
            )
        if keep and estimates and estimates[0].correspondences is None:
            estimates[0].correspondences = found
        return [e for i, e in enumerate(estimates) if i == 0 or e.has_pose]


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
