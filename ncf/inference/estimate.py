"""NCF inference: one RGB image + K → the pose of the run's object (paper §3.3, DESIGN.md §2).

The image is remapped to the reference camera, F is computed once, the field is queried at the
centres of the ``step``-mm voxels that fill the frustum between ``near`` and ``far`` (densely, as
the paper, or coarse-to-fine), in chunks of bounded memory; points with |s| < δ give 3D-3D
correspondences (x, y) and Kabsch-RANSAC (200 hypotheses, τ = 20 mm, refit on the inliers) fits
the pose. 3D points and poses are the same in the original and the reference camera (same centre
and axes), so only the image is remapped; query points are those that project into the original
image.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file

from ncf.config import ModelConfig, model_config_from_dict
from ncf.errors import DataError
from ncf.geometry.camera import frustum_grid
from ncf.geometry.grid_search import GridHierarchy, safe_levels
from ncf.geometry.ransac import kabsch_ransac
from ncf.geometry.reference import remap_to_reference
from ncf.models.field import NCF


@dataclass
class Correspondences:
    """NCF: pts_cam (N, 3) query points x, mm; pts_obj (N, 3) predicted object coordinates y,
    mm; sdf (N,) predicted signed distance s, mm; inliers (N,) bool under the returned pose.
    Baselines: uv (N, 2) input-image pixel coordinates instead of pts_cam (which is then None)
    and the probability q in place of sdf."""

    pts_cam: np.ndarray | None
    pts_obj: np.ndarray
    sdf: np.ndarray
    inliers: np.ndarray
    uv: np.ndarray | None = None


@dataclass
class PoseEstimate:
    """The pose of one object instance; ``score`` is 0 and ``reason`` says why when there is
    none (then cam_R_obj is the identity and cam_t_obj zero)."""

    cam_R_obj: np.ndarray
    cam_t_obj: np.ndarray
    score: float
    num_correspondences: int
    num_inliers: int
    num_queries: int
    """Field evaluations spent (all coarse-to-fine levels together)."""
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds: features, field, ransac, total."""
    reason: str = ""
    correspondences: Correspondences | None = None

    @property
    def has_pose(self) -> bool:
        return self.score > 0


@dataclass(frozen=True)
class InferenceConfig:
    """Test-time knobs (the paper's values by default)."""

    step_mm: float = 10.0
    """Voxel edge of the query grid."""
    levels: int = 0
    """Coarse-to-fine levels above the step grid (0: dense, the paper); capped per object by
    :func:`ncf.geometry.grid_search.safe_levels`."""
    iterations: int = 200
    threshold_mm: float = 20.0
    """Kabsch-RANSAC inlier distance τ (NCF)."""
    threshold_px: float = 4.0
    """PnP-RANSAC inlier reprojection error τ_2D (baselines), pixels of the input image."""
    confidence: float | None = None
    """RANSAC early stop at this success probability (None: all iterations, the paper)."""
    chunk: int = 32_768
    """Query points per MLP call: bounds memory."""
    precision: str = "fp32"
    """fp32 or bf16 (autocast on CPU AMX and CUDA)."""
    seed: int = 0
    min_inliers: int = 3
    """Fewer RANSAC inliers than this count as no pose."""


def _no_pose(reason: str, num_corr: int, num_queries: int, timings: dict) -> PoseEstimate:
    return PoseEstimate(np.eye(3), np.zeros(3), 0.0, num_corr, 0, num_queries, timings, reason)


class PoseEstimator:
    """A trained run, ready to use: ``PoseEstimator.load(RUN).estimate(rgb, K, (near, far))``."""

    def __init__(
        self,
        model: torch.nn.Module,
        obj_id: int,
        coord_centre: np.ndarray,
        coord_half: np.ndarray,
        device: torch.device,
        config: InferenceConfig = InferenceConfig(),
        channels_last: bool = True,
    ) -> None:
        # channels_last: oneDNN's fast convolution layout (bf16 features ~2× faster on CPU);
        # off when the model is borrowed from a training loop (validation).
        self.model = model.eval().to(device)
        if channels_last:
            self.model = self.model.to(memory_format=torch.channels_last)
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        self.cfg: ModelConfig = model.cfg
        self.obj_id = obj_id
        self.centre = np.asarray(coord_centre, dtype=np.float64)
        self.half = np.asarray(coord_half, dtype=np.float64)
        self.device = device
        self.config = config
        self._grids: dict = {}

    @classmethod
    def load(
        cls, run: str | Path, device: str = "auto", config: InferenceConfig = InferenceConfig()
    ) -> PoseEstimator:
        """Loads RUN/config.json and RUN/weights.safetensors (no unpickling)."""
        run = Path(run)
        config_path, weights_path = run / "config.json", run / "weights.safetensors"
        for path in (config_path, weights_path):
            if not path.is_file():
                raise DataError(path, None, "not found (is this a run folder of `ncf train`?)")
        try:
            content = json.loads(config_path.read_text(encoding="utf-8"))
            model_cfg = model_config_from_dict(content["model"])
            obj = content["object"]
            obj_id, centre, half = int(obj["obj_id"]), obj["coord_centre"], obj["coord_half"]
        except (ValueError, KeyError, TypeError) as error:
            raise DataError(config_path, None, f"not a run config ({error})") from None
        model = cls.network(model_cfg)
        try:
            weights = load_file(str(weights_path))
        except Exception as error:  # safetensors raises its own types for foreign files
            raise DataError(weights_path, None, f"not a safetensors file ({error})") from None
        try:
            model.load_state_dict(weights)
        except RuntimeError as error:
            first = str(error).splitlines()[0]
            raise DataError(weights_path, None, f"does not match config.json: {first}") from None
        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        return cls(model, obj_id, np.array(centre), np.array(half), torch.device(device), config)

    @staticmethod
    def network(model_cfg: ModelConfig) -> torch.nn.Module:
        return NCF(model_cfg)

    # -- the steps ----------------------------------------------------------------------------

    def _autocast(self):
        return torch.autocast(
            self.device.type, dtype=torch.bfloat16, enabled=self.config.precision == "bf16"
        )

    @torch.inference_mode()
    def features(self, rgb: np.ndarray, K: np.ndarray) -> torch.Tensor:
        """(1, C, h, w) the last stack's feature map of the image remapped to the reference."""
        image = remap_to_reference(rgb, np.asarray(K, np.float64), self.cfg.camera)
        tensor = torch.from_numpy(image.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1.0)
        image = tensor[None].to(self.device).contiguous(memory_format=self.memory_format)
        with self._autocast():
            return self.model.encoder(image)[-1]

    def timed_features(self, rgb: np.ndarray, K: np.ndarray) -> torch.Tensor:
        """:meth:`features`, finished on the device before returning (for honest timings)."""
        maps = self.features(rgb, K)
        if self.device.type == "cuda":
            torch.cuda.synchronize()
        return maps

    @torch.inference_mode()
    def field(self, maps: torch.Tensor, pts_cam: np.ndarray) -> tuple[np.ndarray, ...]:
        """The field at (N, 3) camera points, mm, in chunks: sdf (N,) mm, coords (N, 3) mm in
        the object frame, inside (N,) bool (projects into the reference image)."""
        sdf, coords, inside = [], [], []
        for start in range(0, len(pts_cam), self.config.chunk):
            chunk = torch.from_numpy(pts_cam[start : start + self.config.chunk]).to(self.device)
            with self._autocast():
                out = self.model.query(maps, chunk[None].float())
            sdf.append(out.sdf[0].float().cpu().numpy())
            coords.append(out.coords[0].float().cpu().numpy())
            inside.append(out.inside[0].cpu().numpy())
        if not sdf:
            return np.zeros(0, np.float32), np.zeros((0, 3), np.float32), np.zeros(0, bool)
        coords_mm = np.concatenate(coords).astype(np.float64) * self.half + self.centre
        return np.concatenate(sdf), coords_mm, np.concatenate(inside)

    def query_points(
        self, K: np.ndarray, width: int, height: int, depth_range: tuple[float, float]
    ) -> tuple[np.ndarray, GridHierarchy | None]:
        """(N, 3) the paper's query points — centres of the step-mm voxels of the frustum — and
        their coarse-to-fine hierarchy (None when dense); both kept for the next image with the
        same camera and depth range."""
        key = (np.asarray(K, np.float64).tobytes(), width, height, *depth_range)
        if key not in self._grids:
            near, far = depth_range
            points = frustum_grid(K, width, height, near, far, self.config.step_mm)
            levels = self._levels()
            origin = np.array([0.0, 0.0, near])  # frustum_grid's voxel corner
            hierarchy = (
                GridHierarchy(points, self.config.step_mm, origin, levels) if levels else None
            )
            self._grids = {key: (points, hierarchy)}  # one camera at a time is the common case
        return self._grids[key]

    def _levels(self) -> int:
        return safe_levels(self.config.step_mm, float(self.half.min()), self.config.levels)

    def correspondences(
        self,
        maps: torch.Tensor,
        points: np.ndarray,
        near: float,
        hierarchy: GridHierarchy | None = None,
    ) -> tuple[Correspondences, int]:
        """Near-surface correspondences among ``points`` (dense, or coarse-to-fine over
        ``hierarchy`` or a hierarchy built here) and the number of field evaluations spent."""
        delta = self.cfg.loss.sdf_clamp
        levels = self._levels()
        if levels > 0:

            def sdf_only(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                s, _, inside = self.field(maps, pts)
                return s, inside

            if hierarchy is None:
                origin = np.array([0.0, 0.0, near])
                hierarchy = GridHierarchy(points, self.config.step_mm, origin, levels)
            search = hierarchy.search(sdf_only, delta, trusted=delta)
            points, evaluations = search.points, search.evaluations
        else:
            evaluations = len(points)
        sdf, coords, inside = self.field(maps, points)
        keep = inside & (np.abs(sdf) < delta)
        found = Correspondences(points[keep].astype(np.float64), coords[keep], sdf[keep],
                                np.zeros(int(keep.sum()), bool))  # fmt: skip
        return found, evaluations

    # -- the whole method ---------------------------------------------------------------------

    def estimate(
        self,
        rgb: np.ndarray,
        K: np.ndarray,
        depth_range: tuple[float, float],
        return_correspondences: bool = False,
        max_instances: int = 1,
        around: tuple[np.ndarray, float] | None = None,
        maps: torch.Tensor | None = None,
    ) -> list[PoseEstimate] | PoseEstimate:
        """The pose of the object in ``rgb`` (H, W, 3) uint8 taken with ``K`` (3, 3).

        Args:
            depth_range: (near, far) camera-Z range of the object, mm.
            return_correspondences: attach the correspondences (x, y, s, inliers).
            max_instances: > 1 fits instances one after the other, each on the correspondences
                the earlier ones left (sequential RANSAC); returns a list, best first.
            around: (centre (3,), radius) mm — query only points within the radius of a centre
                (tracking: the previous frame's object centre and the object's radius + margin).
            maps: this image's :meth:`features` when the caller already has them.

        Returns:
            A :class:`PoseEstimate` (a list of them when max_instances > 1). Never raises for an
            image without the object: the estimate then has score 0 and a reason.
        """
        began = time.perf_counter()
        maps = self.timed_features(rgb, K) if maps is None else maps
        timings = {"features": time.perf_counter() - began}
        mark = time.perf_counter()
        height, width = rgb.shape[:2]
        points, hierarchy = self.query_points(K, width, height, depth_range)
        if around is not None:
            centre, radius = around
            points = points[np.linalg.norm(points - np.asarray(centre), axis=1) < radius]
            hierarchy = None
        found, evaluations = self.correspondences(maps, points, depth_range[0], hierarchy)
        timings["field"] = time.perf_counter() - mark
        mark = time.perf_counter()
        estimates = self._fit(found, evaluations, max_instances, return_correspondences)
        timings["ransac"] = time.perf_counter() - mark
        timings["total"] = time.perf_counter() - began
        for estimate in estimates:
            estimate.timings = dict(timings)
        return estimates if max_instances > 1 else estimates[0]

    def _fit(
        self, found: Correspondences, evaluations: int, max_instances: int, keep: bool
    ) -> list[PoseEstimate]:
        cfg = self.config

        def solve(which: np.ndarray, attempt: int):
            result = kabsch_ransac(found.pts_obj[which], found.pts_cam[which], cfg.iterations,
                                   cfg.threshold_mm, seed=cfg.seed + attempt,
                                   confidence=cfg.confidence)  # fmt: skip
            return result.has_pose, result.R, result.t, result.inliers

        return sequential_fits(found, solve, 3, cfg.min_inliers, evaluations, max_instances, keep)


def sequential_fits(
    found: Correspondences,
    solve,
    min_points: int,
    min_inliers: int,
    evaluations: int,
    max_instances: int,
    keep: bool,
) -> list[PoseEstimate]:
    """Up to ``max_instances`` poses, each fitted by ``solve(indices, attempt) → (has_pose, R,
    t, inliers among indices)`` on the correspondences the earlier ones did not explain
    (sequential RANSAC). The first estimate is always returned (score 0 and a reason when
    there is no pose); later ones only when they have a pose."""
    num = len(found.pts_obj)
    remaining = np.ones(num, dtype=bool)
    estimates: list[PoseEstimate] = []
    while len(estimates) < max_instances:
        which = np.flatnonzero(remaining)
        if len(which) < min_points:
            reason = "no correspondences" if num == 0 else "too few correspondences left"
            estimates.append(_no_pose(reason, num, evaluations, {}))
            break
        has_pose, R, t, inliers_of_which = solve(which, len(estimates))
        count = int(np.asarray(inliers_of_which).sum()) if has_pose else 0
        if count < min_inliers:
            estimates.append(_no_pose("no inliers", num, evaluations, {}))
            break
        inliers = np.zeros(num, dtype=bool)
        inliers[which[np.asarray(inliers_of_which)]] = True
        remaining &= ~inliers
        corr = dataclasses.replace(found, inliers=inliers) if keep else None
        estimates.append(
            PoseEstimate(
                np.asarray(R, np.float64),
                np.asarray(t, np.float64),
                float(count),
                num,
                count,
                evaluations,
                correspondences=corr,
            )
        )
    if keep and estimates and estimates[0].correspondences is None:
        estimates[0].correspondences = found
    return [e for i, e in enumerate(estimates) if i == 0 or e.has_pose]
