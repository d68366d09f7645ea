"""What every method's inference returns and shares: the pose estimate, its correspondences, the
estimator interface, and sequential RANSAC over correspondences.

A :class:`PoseEstimator` is what split estimation, pictures and the report use; they never ask
which method they hold. ``estimate(rgb, K, obj_id, ...)`` returns a list of
:class:`PoseEstimate` (best first; the first is always there, with score 0 and a ``reason`` when
there is no pose — never an exception for an image without the object).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ncf.bop.detections import Detection
from ncf.config import InferenceConfig
from ncf.runs import Run

FieldAt = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""pts_cam (N, 3) mm (real camera frame) → (sdf (N,) mm, coords (N, 3) mm object frame,
inside (N,) bool): a learnt field, for pictures of the surface it implies."""


@dataclass
class Correspondences:
    """NCF: pts_cam (N, 3) query points x, mm; pts_obj (N, 3) predicted object coordinates y,
    mm; sdf (N,) predicted signed distance s, mm; inliers (N,) bool under the returned pose.
    Baselines: uv (N, 2) input-image pixel coordinates instead of pts_cam (which is then None)
    and the probability q in place of sdf. ``field``: the learnt field around the object
    (methods with a field only), for the reconstructed surface."""

    pts_cam: np.ndarray | None
    pts_obj: np.ndarray
    sdf: np.ndarray
    inliers: np.ndarray
    uv: np.ndarray | None = None
    field: FieldAt | None = None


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
    """Seconds: features, field, ransac, total (and detection when a detector ran)."""
    reason: str = ""
    correspondences: Correspondences | None = None

    @property
    def has_pose(self) -> bool:
        return self.score > 0


class PoseEstimator(Protocol):
    """A trained run of any method, ready to estimate poses."""

    run: Run
    config: InferenceConfig

    @property
    def obj_ids(self) -> tuple[int, ...]:
        """The objects this estimator knows."""
        ...

    @property
    def needs_boxes(self) -> bool:
        """True for zoom-mode methods: one estimate per 2D detection of the object."""
        ...

    def estimate(
        self,
        rgb: np.ndarray,
        K: np.ndarray,
        obj_id: int,
        *,
        depth_range: tuple[float, float] | None = None,
        boxes: Sequence[Detection] = (),
        max_instances: int = 1,
        return_correspondences: bool = False,
    ) -> list[PoseEstimate]:
        """The poses of ``obj_id`` in ``rgb`` (H, W, 3) uint8 taken with ``K`` (3, 3).

        Args:
            depth_range: (near, far) camera-Z range to search, mm (full-image methods; default:
                the training range the run recorded).
            boxes: detections of the object (zoom-mode methods: one estimate per box, best
                score first, at most ``max_instances``; none → no estimate).
            max_instances: full-image methods fit up to this many instances one after the
                other (sequential RANSAC).
            return_correspondences: attach the correspondences (and the field) to each
                estimate.
        """
        ...


@dataclass(frozen=True)
class EstimateRequest:
    """What :meth:`PoseEstimator.estimate` was asked besides the image (see there)."""

    depth_range: tuple[float, float] | None = None
    boxes: tuple[Detection, ...] = ()
    max_instances: int = 1
    keep: bool = False
    """Attach the correspondences (and the field) to each estimate."""


def no_pose(reason: str, num_corr: int = 0, num_queries: int = 0) -> PoseEstimate:
    """The estimate of an instance that has none."""
    return PoseEstimate(np.eye(3), np.zeros(3), 0.0, num_corr, 0, num_queries, {}, reason)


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
            estimates.append(no_pose(reason, num, evaluations))
            break
        has_pose, R, t, inliers_of_which = solve(which, len(estimates))
        count = int(np.asarray(inliers_of_which).sum()) if has_pose else 0
        if count < min_inliers:
            estimates.append(no_pose("no inliers", num, evaluations))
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


def with_timings(estimates: list[PoseEstimate], timings: dict[str, float]) -> list[PoseEstimate]:
    """``estimates``, each given a copy of ``timings``."""
    for estimate in estimates:
        estimate.timings = dict(timings)
    return estimates
