"""Matching and recall as bop_toolkit's eval_calc_scores.py / pose_matching.py / score.py, and the
BOP'19 average recall of eval_bop19_pose.py (docs/evaluation.md §6–7).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ncf.bop import GroundTruth, GroundTruthInfo, Target
from ncf.eval.params import CORRECT_THRESHOLDS, MSPD_THRESHOLDS, VSD_TAUS
from ncf.eval.pose_errors import EstimateErrors


@dataclass(frozen=True)
class GTInstance:
    """A valid GT instance (one that counts as a target in the recall)."""

    scene_id: int
    im_id: int
    gt_id: int
    obj_id: int
    visib_fract: float


def valid_gts(
    targets: list[Target],
    gts: dict[tuple[int, int], list[GroundTruth]],
    infos: dict[tuple[int, int], list[GroundTruthInfo]],
) -> list[GTInstance]:
    """The ``inst_count`` most visible instances of each target object (visib_gt_min = −1).

    Within an image all instances are sorted by visib_fract, descending (stable: ties by gt_id),
    and one is valid while its object's quota, from the targets, is positive.
    """
    quota: dict[tuple[int, int], dict[int, int]] = defaultdict(dict)
    for t in targets:
        quota[(t.scene_id, t.im_id)][t.obj_id] = t.inst_count
    out = []
    for (scene_id, im_id), left in sorted(quota.items()):
        left = dict(left)
        fracts = [i.visib_fract for i in infos.get((scene_id, im_id), [])]
        order = sorted(range(len(gts[(scene_id, im_id)])), key=lambda g: -fracts[g])
        for gt_id in order:
            obj_id = gts[(scene_id, im_id)][gt_id].obj_id
            if left.get(obj_id, 0) > 0:
                left[obj_id] -= 1
                out.append(GTInstance(scene_id, im_id, gt_id, obj_id, fracts[gt_id]))
    return out


def match(
    records: list[EstimateErrors],
    valid: set[tuple[int, int, int]],
    error_of: Callable[[EstimateErrors, int], float],
    threshold: float,
) -> set[tuple[int, int, int]]:
    """Greedy matching at one threshold: the (scene, im, gt_id) of the matched valid GTs.

    Per (image, object) the estimates go by score, descending (stable); each takes the
    unmatched valid GT with the lowest error strictly below the threshold. Among equal errors
    the first gt_id in the toolkit's order wins: errors files list gt_ids as sorted strings.
    """
    groups: dict[tuple[int, int, int], list[EstimateErrors]] = defaultdict(list)
    for r in records:
        groups[(r.scene_id, r.im_id, r.obj_id)].append(r)
    matched: set[tuple[int, int, int]] = set()
    for (scene_id, im_id, _obj_id), group in groups.items():
        for record in sorted(group, key=lambda r: -r.score):
            best, best_gt = threshold, None
            for gt_id in sorted(record.gt_visib_fracts, key=str):
                key = (scene_id, im_id, gt_id)
                if key not in valid or key in matched:
                    continue
                e = error_of(record, gt_id)
                if e < best:
                    best, best_gt = e, key
            if best_gt is not None:
                matched.add(best_gt)
    return matched


@dataclass(frozen=True)
class Scores:
    """Recalls per error type and threshold (pooled over valid GT instances), and what is needed
    to split them by object or by visibility.

    Attributes:
        matched: {error type: [set of matched (scene, im, gt_id) per threshold]} (VSD: per
            (τ, θ) pair, τ-major).
        instances: the valid GT instances.
    """

    matched: dict[str, list[set[tuple[int, int, int]]]]
    instances: list[GTInstance]

    def recall(self, err: str, where: Callable[[GTInstance], bool] = lambda g: True) -> float:
        """Mean recall over the thresholds of ``err`` for the instances where ``where`` holds."""
        chosen = self._chosen(where)
        if not chosen:
            return 0.0
        return float(np.mean([len(m & chosen) / len(chosen) for m in self.matched[err]]))

    def recall_at(self, err: str, k: int, where: Callable[[GTInstance], bool] = lambda g: True
                  ) -> float:  # fmt: skip
        """Recall at the ``k``-th threshold of ``err`` alone (MSSD, k = 1: e < 0.1 d), over the
        instances where ``where`` holds (0 if none)."""
        chosen = self._chosen(where)
        return len(self.matched[err][k] & chosen) / len(chosen) if chosen else 0.0

    def _chosen(self, where: Callable[[GTInstance], bool]) -> set[tuple[int, int, int]]:
        return {(g.scene_id, g.im_id, g.gt_id) for g in self.instances if where(g)}


def score(
    records: list[EstimateErrors],
    instances: list[GTInstance],
    error_types: Iterable[str],
    diameters: dict[int, float],
    width: int,
) -> Scores:
    """Matches at every BOP'19 threshold of each error type.

    VSD: τ × θ ∈ VSD_TAUS × CORRECT_THRESHOLDS; MSSD: e/d < θ, θ ∈ CORRECT_THRESHOLDS;
    MSPD: e·640/W < θ, θ ∈ MSPD_THRESHOLDS (W = the dataset's nominal width).
    """
    valid = {(g.scene_id, g.im_id, g.gt_id) for g in instances}
    matched: dict[str, list[set]] = {}
    for err in error_types:
        runs = []
        if err == "vsd":
            for k in range(len(VSD_TAUS)):

                def vsd_k(r, gt_id, k=k):
                    return r.errors["vsd"][gt_id][k]

                runs += [match(records, valid, vsd_k, th) for th in CORRECT_THRESHOLDS]
        elif err == "mssd":

            def mssd_n(r, gt_id):
                return r.errors["mssd"][gt_id][0] / diameters[r.obj_id]

            runs = [match(records, valid, mssd_n, th) for th in CORRECT_THRESHOLDS]
        elif err == "mspd":

            def mspd_n(r, gt_id):
                return r.errors["mspd"][gt_id][0] * 640.0 / width

            runs = [match(records, valid, mspd_n, th) for th in MSPD_THRESHOLDS]
        else:
            raise ValueError(f"no BOP'19 thresholds for error type {err!r}")
        matched[err] = runs
    return Scores(matched, instances)


def average_time(times: dict[tuple[int, int], float]) -> float:
    """bop19_average_time_per_image: the mean over images, −1 if any time is unknown (< 0)."""
    if not times or any(t < 0 for t in times.values()):
        return -1.0
    return float(np.mean(list(times.values())))
