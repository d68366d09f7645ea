"""How good 2D detections are: per object, the share of the targets' GT instances found at IoU ≥
0.5 and the mean centre error of the found ones.

The GT instances are the BOP'19 targets' valid ones (the ``inst_count`` most visible instances of
each target object, as the pose evaluation counts them). Of an image's detections of a target
object only the best ``inst_count`` count, the boxes a pose estimate of the targets looks through
(:func:`targeted`): a file of every low-scoring peak gains nothing from its extra boxes. A
detection is matched greedily, best score first, to the unmatched GT instance of its object with
the largest IoU ≥ 0.5. Recall is reported against two GT boxes: the whole silhouette
(``bbox_obj``, what ``ncf`` detectors predict) and the visible part (``bbox_visib``, what BOP's
default detections box).

Precision needs a detector used without known instance counts, as on a user's photograph: every
detection of a target object in a target image counts (:func:`precision_recall`), matched
greedily, best score first, to the annotated instances of its object by whole-box IoU ≥ 0.5. A
match with a valid GT instance is a true positive; one with an annotated instance that is not
valid (less visible than the ``inst_count`` counted) is neither true nor false; an unmatched
detection is a false positive. Swept over the score, that gives the precision-recall curve, its
average precision, and the score threshold of the best F1: the threshold a run's detector is
given, chosen on renders (the real images are only checked with it).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset, load_targets
from ncf.bop.detections import Detection, by_image, load_detections
from ncf.errors import DataError

RECALL_IOU = 0.5


def box_iou(a, b) -> float:
    """Intersection over union of two boxes [x, y, w, h]."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(x1 - x0, 0.0) * max(y1 - y0, 0.0)
    return inter / max(a[2] * a[3] + b[2] * b[3] - inter, 1e-9)


def greedy_match(detections: list[Detection], gts: list[tuple], iou: float = RECALL_IOU
                 ) -> dict[int, Detection]:  # fmt: skip
    """{index of a GT box: its detection}: detections best score first, each taking the
    unmatched GT (obj_id, box) of its object with the largest IoU ≥ ``iou``."""
    matched: dict[int, Detection] = {}
    for det in sorted(detections, key=lambda d: -d.score):
        best, best_iou = None, iou
        for g, (obj_id, box) in enumerate(gts):
            if obj_id != det.obj_id or g in matched:
                continue
            overlap = box_iou(det.bbox, box)
            if overlap >= best_iou:
                best, best_iou = g, overlap
        if best is not None:
            matched[best] = det
    return matched


def targeted(detections: list[Detection], quota: dict[int, int]) -> list[Detection]:
    """The best ``quota[obj_id]`` detections of each target object (``detections`` best
    first), best first; those of other objects are dropped."""
    left, kept = dict(quota), []
    for det in detections:
        if left.get(det.obj_id, 0) > 0:
            left[det.obj_id] -= 1
            kept.append(det)
    return kept


@dataclass
class DetectionScores:
    """Per object (and ``all``): GT instances, recall at IoU ≥ 0.5 against the whole and the
    visible box, mean centre error (px) of the found ones (whole box)."""

    rows: list[dict]


@dataclass
class TargetImage:
    """One image with targets, as both evaluations read it: its GT instances (annotations and
    scene_gt_info entries, by index; ``by_visibility``: their indices, most visible first), the
    valid ones (the ``quota[obj_id]`` most visible of each target object, most visible first),
    and its detections, best first."""

    quota: dict[int, int]
    gts: list
    infos: list
    by_visibility: list[int]
    valid: list[int]
    detections: list[Detection]


def target_images(dataset_root: str | Path, split: str, detections_path: str | Path,
                  targets_path: str | Path | None = None) -> Iterator[TargetImage]:  # fmt: skip
    """Every image of the split's BOP'19 targets with its annotations and detections."""
    dataset = BopDataset(dataset_root)
    path = Path(targets_path) if targets_path else dataset.targets_path(split)
    if not path.is_file():
        raise DataError(path, None, "targets file not found (pass --targets)")
    targets = [t for t in load_targets(path) if t.obj_id is not None]
    images = by_image(load_detections(detections_path, obj_ids=set(dataset.models_info())))
    wanted: dict[tuple[int, int], dict[int, int]] = defaultdict(dict)
    for t in targets:
        wanted[(t.scene_id, t.im_id)][t.obj_id] = t.inst_count or 1
    scene = None
    for (scene_id, im_id), quota in sorted(wanted.items()):
        if scene is None or scene.scene_id != scene_id:
            scene = dataset.scene(split, scene_id)
        gts, infos = (scene.gt or {}).get(im_id, []), (scene.gt_info or {}).get(im_id, [])
        order = sorted(range(len(gts)), key=lambda i: -infos[i].visib_fract)
        left, valid = dict(quota), []
        for i in order:
            if left.get(gts[i].obj_id, 0) > 0:
                left[gts[i].obj_id] -= 1
                valid.append(i)
        yield TargetImage(quota, gts, infos, order, valid, images.get((scene_id, im_id), []))


def evaluate_detections(dataset_root: str | Path, split: str, detections_path: str | Path,
                        targets_path: str | Path | None = None) -> DetectionScores:  # fmt: skip
    counts: dict[int, dict[str, list]] = defaultdict(lambda: {"obj": [], "visib": [], "err": []})
    for image in target_images(dataset_root, split, detections_path, targets_path):
        gts, infos, valid = image.gts, image.infos, image.valid
        found = targeted(image.detections, image.quota)
        for kind in ("obj", "visib"):
            boxes = [(gts[i].obj_id, getattr(infos[i], f"bbox_{kind}")) for i in valid]
            matched = greedy_match(found, boxes)
            for g, i in enumerate(valid):
                hit = g in matched
                counts[gts[i].obj_id][kind].append(hit)
                if kind == "obj" and hit:
                    box, det = boxes[g][1], matched[g]
                    counts[gts[i].obj_id]["err"].append(np.hypot(
                        det.centre[0] - box[0] - box[2] / 2, det.centre[1] - box[1] - box[3] / 2))
    rows = []
    every = {"obj": [], "visib": [], "err": []}
    for obj_id in sorted(counts):
        c = counts[obj_id]
        rows.append(_row(str(obj_id), c))
        for key in every:
            every[key] += c[key]
    rows.append(_row("all", every))
    return DetectionScores(rows)


@dataclass
class PrecisionRecall:
    """Detections of target objects by descending score, each marked true positive, false
    positive or ignored (matched to an instance outside the valid ones); ``instances``: the
    valid GT instances."""

    scores: np.ndarray
    """(N,) float: the detections' scores, descending."""
    outcome: np.ndarray
    """(N,) int8: 1 true positive, 0 false positive, −1 ignored."""
    instances: int

    def at(self, threshold: float) -> dict:
        """Detections, precision, recall and F1 of the detections scoring ≥ ``threshold``."""
        kept = self.outcome[self.scores >= threshold]
        true, false = int((kept == 1).sum()), int((kept == 0).sum())
        precision = true / (true + false) if true + false else 1.0
        recall = true / self.instances if self.instances else 0.0
        f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        return {"threshold": float(threshold), "detections": true + false,
                "precision": precision, "recall": recall, "f1": f1}  # fmt: skip

    def best_f1(self) -> dict:
        """:meth:`at` the threshold of the best F1 (ties: the highest threshold); a threshold
        is a detection's score, so that the detection itself is kept."""
        candidates = np.unique(self.scores[self.outcome >= 0])
        if not len(candidates):
            return self.at(1.0)
        return max((self.at(t) for t in candidates[::-1]), key=lambda row: row["f1"])

    def average_precision(self) -> float:
        """Area under the precision-recall curve, precision made monotone (the envelope, as in
        PASCAL VOC since 2010 and COCO), summed over the recall steps."""
        counted = self.outcome[self.outcome >= 0]
        if not self.instances or not len(counted):
            return 0.0
        true = np.cumsum(counted == 1)
        precision = true / np.arange(1, len(counted) + 1)
        envelope = np.maximum.accumulate(precision[::-1])[::-1]
        return float(envelope[counted == 1].sum() / self.instances)


def precision_recall(dataset_root: str | Path, split: str, detections_path: str | Path,
                     targets_path: str | Path | None = None) -> PrecisionRecall:  # fmt: skip
    """Every detection of a target object in a target image marked against the annotations (the
    module docstring says how)."""
    scores, outcome, instances = [], [], 0
    for image in target_images(dataset_root, split, detections_path, targets_path):
        gts, infos, valid = image.gts, image.infos, set(image.valid)
        instances += len(valid)
        annotated = [i for i in image.by_visibility if gts[i].obj_id in image.quota]
        found = [d for d in image.detections if d.obj_id in image.quota]
        matched = greedy_match(found, [(gts[i].obj_id, infos[i].bbox_obj) for i in annotated])
        marks = {id(det): 1 if annotated[g] in valid else -1 for g, det in matched.items()}
        for det in found:
            scores.append(det.score)
            outcome.append(marks.get(id(det), 0))
    order = np.argsort(-np.asarray(scores, dtype=float), kind="stable")
    return PrecisionRecall(np.asarray(scores, dtype=float)[order],
                           np.asarray(outcome, dtype=np.int8)[order], instances)  # fmt: skip


def _row(label: str, c: dict) -> dict:
    return {
        "obj_id": label,
        "instances": len(c["obj"]),
        "recall_bbox_obj": float(np.mean(c["obj"])) if c["obj"] else 0.0,
        "recall_bbox_visib": float(np.mean(c["visib"])) if c["visib"] else 0.0,
        "centre_error_px": float(np.mean(c["err"])) if c["err"] else float("nan"),
    }
