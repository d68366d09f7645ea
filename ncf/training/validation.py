"""Validation during training: the errors of held-out examples and the pose recall of the whole
method on held-out instances, for every method alike."""

from __future__ import annotations

import numpy as np
import torch

from ncf.bop.detections import Detection
from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.examples import InstanceSet
from ncf.eval.metrics import mssd
from ncf.geometry.symmetry import symmetry_transforms
from ncf.methods.base import Method, Targets
from ncf.runs import Run

RECALL_THRESHOLD = 0.1
"""A pose counts as found when its MSSD is below this share of the diameter."""
SEARCH_RADII = 3.0
"""Full-image validation searches the GT depth ± this many radii (keeps validation short)."""


@torch.no_grad()
def validate(model: torch.nn.Module, method: Method, dataset: InstanceSet, run: Run,
             targets: Targets, model_cfg: ModelConfig, cfg: TrainConfig,
             device: torch.device) -> dict[str, float]:  # fmt: skip
    """Mean errors (:meth:`Method.errors`) of the first ``val_examples`` held-out examples and,
    with ``val_poses`` > 0, ``pose_recall_mssd`` (:func:`pose_recall`)."""
    model.eval()
    errors: dict[str, list[float]] = {}
    count = min(cfg.val_examples, len(dataset))
    for start in range(0, count, cfg.batch_size):
        keys = range(start, min(start + cfg.batch_size, count))
        batch = method.collate([dataset[(0, i)] for i in keys]).to(device)
        for name, values in method.errors(model, batch, targets, model_cfg).items():
            errors.setdefault(name, []).extend(values)
    means = {name: _mean(values) for name, values in errors.items()}
    if cfg.val_poses > 0 and method.estimates_poses:
        estimator = method.estimator(model, run, device, InferenceConfig(levels=1),
                                     channels_last=False)  # fmt: skip
        means["pose_recall_mssd"] = pose_recall(estimator, dataset, cfg.val_poses)
    model.train()
    return means


def _mean(values: list[float]) -> float:
    """The mean of the finite values (NaN when there are none: e.g. no box found at all)."""
    finite = [v for v in values if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def gt_detection(dataset: InstanceSet, index: int) -> Detection:
    """The GT box (bbox_obj) of example ``index`` as a detection (the oracle of zoom mode)."""
    e = dataset.examples[index]
    box = e.bbox_obj if e.bbox_obj is not None and e.bbox_obj[2] > 0 else (0, 0, 1, 1)
    return Detection(e.scene_id, e.im_id, e.gt.obj_id, tuple(float(v) for v in box))


def pose_recall(estimator, dataset: InstanceSet, count: int) -> float:
    """Share of the first ``count`` held-out instances whose pose, estimated by the whole method
    (coarse-to-fine; zoom mode from the GT box, full-image mode within a few radii of the GT
    depth), has MSSD < 0.1 × diameter (symmetry-aware)."""
    hits = []
    for index, example in enumerate(dataset.examples[:count]):
        obj = dataset.object_of(index)
        gt, radius = example.gt, obj.radius
        z = float(gt.cam_t_obj[2])
        near_far = (max(z - SEARCH_RADII * radius, 1.0), z + SEARCH_RADII * radius)
        found = estimator.estimate(dataset.source_rgb(index), example.K, obj.obj_id,
                                   depth_range=near_far, boxes=[gt_detection(dataset, index)])
        best = found[0]
        error = np.inf
        if best.has_pose:
            error = mssd(best.cam_R_obj, best.cam_t_obj, gt.cam_R_obj, gt.cam_t_obj,
                         obj.mesh.vertices, symmetry_transforms(obj.info))  # fmt: skip
        hits.append(error < RECALL_THRESHOLD * obj.info.diameter)
    return float(np.mean(hits)) if hits else float("nan")
