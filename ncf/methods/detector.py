"""The 2D detection stage as a method: training (data, network, loss, errors) and inference —
a trained detector run is a :class:`ncf.inference.detections.DetectionSource` that zoom-mode
estimation looks through (``ncf estimate --run DETECTOR --run ZOOM_RUN``) and that ``ncf detect``
writes BOP detections with."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch
import torch.nn.functional as F

from ncf.bop.detections import Detection
from ncf.config import InferenceConfig, ModelConfig, TrainConfig
from ncf.datasets.detections import (
    DetectorBatch,
    DetectorExamples,
    collate_detections,
    letterbox,
    warp_to_input,
)
from ncf.methods.base import ErrorsOf, NetworkEstimator, Targets, autocast
from ncf.models.detector import STRIDE, Detector, DetectorOutput, detector_loss
from ncf.models.hourglass import image_tensor
from ncf.models.losses import LossTerms
from ncf.runs import Run

RECALL_IOU = 0.5
"""A GT box counts as found by a detection of its object with at least this IoU."""
TARGETED_THRESHOLD = 0.0
"""The score threshold of the boxes for a split's targets (:meth:`TrainedDetector.detect`):
none, as the targets say which objects are there."""


def decode(out: DetectorOutput, cfg, top: int) -> list[list[tuple[int, np.ndarray, float]]]:
    """Per image of the batch: (object index, box [x, y, w, h] network-input px, score) of the
    heatmap peaks (3 × 3 local maxima) above the score threshold, at most ``top`` per object."""
    heat = torch.sigmoid(out.heat.float())
    peaks = heat * (F.max_pool2d(heat, 3, stride=1, padding=1) == heat)
    batch, objects, h, w = heat.shape
    result = []
    for b in range(batch):
        found = []
        for k in range(objects):
            scores, cells = peaks[b, k].flatten().topk(min(top, h * w))
            for score, cell in zip(scores.tolist(), cells.tolist(), strict=True):
                if score < cfg.score_threshold:
                    break
                row, col = divmod(cell, w)
                cx = (col + float(out.offset[b, 0, row, col])) * STRIDE
                cy = (row + float(out.offset[b, 1, row, col])) * STRIDE
                bw, bh = np.exp(out.size[b, :, row, col].float().cpu().numpy())
                found.append((k, np.array([cx - bw / 2, cy - bh / 2, bw, bh]), score))
        result.append(found)
    return result


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boxes [x, y, w, h]."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(x1 - x0, 0.0) * max(y1 - y0, 0.0)
    return inter / max(a[2] * a[3] + b[2] * b[3] - inter, 1e-9)


def match_boxes(found, gt_boxes, gt_obj) -> tuple[int, int, list[float]]:
    """(GT boxes found at IoU ≥ 0.5, GT boxes, centre errors of the found ones in px): each
    detection, best score first, takes the unmatched GT of its object with the largest IoU."""
    taken: set[int] = set()
    errors = []
    for k, box, _ in sorted(found, key=lambda d: -d[2]):
        best, best_iou = None, RECALL_IOU
        for g in np.flatnonzero(gt_obj == k):
            overlap = iou(box, gt_boxes[g])
            if g not in taken and overlap >= best_iou:
                best, best_iou = g, overlap
        if best is not None:
            taken.add(int(best))
            gt = gt_boxes[best]
            errors.append(float(np.hypot(box[0] + box[2] / 2 - gt[0] - gt[2] / 2,
                                         box[1] + box[3] / 2 - gt[1] - gt[3] / 2)))  # fmt: skip
    return len(taken), int((gt_obj >= 0).sum()), errors


class DetectorMethod:
    """The detection stage (one network for all objects of the run)."""

    name = "detector"
    zoom = False
    estimates_poses = False
    multi_object = True

    def dataset(self, cfg: TrainConfig, split: str, model_cfg: ModelConfig, augment: bool | str,
                seed: int, progress=None) -> DetectorExamples:  # fmt: skip
        return DetectorExamples(cfg.dataset, split, cfg.obj_ids, model_cfg.detector, augment,
                                seed)  # fmt: skip

    def prepare(self, model_cfg: ModelConfig, dataset, cfg: TrainConfig) -> ModelConfig:
        return model_cfg

    def collate(self, items: list[dict]) -> DetectorBatch:
        return collate_detections(items)

    def network(self, model_cfg: ModelConfig, num_objects: int) -> Detector:
        return Detector(model_cfg, num_objects)

    def loss(self, net, batch: DetectorBatch, targets: Targets, model_cfg: ModelConfig,
             precision: str) -> LossTerms:  # fmt: skip
        with autocast(batch.image.device, precision):
            outputs = net(batch.image)
        return detector_loss(outputs, batch.heat, batch.size, batch.offset, batch.mask)

    @torch.no_grad()
    def errors(self, model, batch: DetectorBatch, targets: Targets, model_cfg: ModelConfig
               ) -> ErrorsOf:  # fmt: skip
        """Per image: ``detection_recall`` (GT boxes found at IoU ≥ 0.5) and
        ``centre_error_px`` (mean centre error of the found ones, network-input px)."""
        out = model(batch.image)[-1]
        found = decode(out, model_cfg.detector, model_cfg.detector.max_per_object)
        recall, centre = [], []
        for b, detections in enumerate(found):
            hits, total, errors = match_boxes(detections, batch.boxes[b].cpu().numpy(),
                                              batch.box_obj[b].cpu().numpy())  # fmt: skip
            recall.append(hits / max(total, 1))
            centre.append(float(np.mean(errors)) if errors else float("nan"))
        return {"detection_recall": recall, "centre_error_px": centre}

    def estimator(self, model, run: Run, device, config: InferenceConfig,
                  channels_last: bool = True) -> TrainedDetector:  # fmt: skip
        return TrainedDetector(model, run, device, config, channels_last)


class TrainedDetector(NetworkEstimator):
    """A trained detector run: :meth:`boxes` of one image, or as a detection source."""

    model: Detector
    needs_boxes = False

    @torch.inference_mode()
    def boxes(self, rgb: np.ndarray, scene_id: int = 0, im_id: int = 0,
              threshold: float | None = None) -> list[Detection]:  # fmt: skip
        """The detections of the run's objects in ``rgb`` (H, W, 3) uint8, best first, boxes in
        the image's pixels; each carries the seconds the detector took. Heatmap peaks scoring
        below ``threshold`` are no detections (None: the inference config's
        ``detection_threshold``, else the run's ``score_threshold``)."""
        began = time.perf_counter()
        cfg = self.cfg.detector
        if threshold is None:
            threshold = self.config.detection_threshold
        if threshold is not None:
            cfg = dataclasses.replace(cfg, score_threshold=threshold)
        scale, dx, dy = letterbox(rgb.shape[1], rgb.shape[0], cfg)
        image = self.image_batch(image_tensor(warp_to_input(rgb, scale, dx, dy, cfg)))
        with self.autocast():
            out = self.model.decode_maps(self.model.encoder(image)[-1])
        found = decode(out, cfg, cfg.max_per_object)[0]
        seconds = time.perf_counter() - began
        detections = []
        for k, box, score in sorted(found, key=lambda d: -d[2]):
            x, y, w, h = box
            bbox = ((x - dx) / scale, (y - dy) / scale, w / scale, h / scale)
            detections.append(Detection(scene_id, im_id, self.run.obj_ids[k], bbox, score,
                                        seconds))  # fmt: skip
        return detections

    def detect(self, scene_id: int, im_id: int, rgb: np.ndarray, K: np.ndarray
               ) -> tuple[list[Detection], float]:  # fmt: skip
        """As a :class:`ncf.inference.detections.DetectionSource` for a split's targets (it
        runs here: its time is on the caller's clock): every heatmap peak, whatever its score
        (at most ``max_per_object`` per object), unless the inference config sets a
        ``detection_threshold``. A BOP target names the object and how many instances of it
        the image holds, which is what the score threshold guesses in an image nobody has
        annotated; the estimator takes the best ``inst_count`` boxes of the target's object.
        (On the real LM-O images the detector trained on renders scores most true boxes below
        its threshold: docs/training.md §4.)"""
        threshold = self.config.detection_threshold
        return self.boxes(rgb, scene_id, im_id, TARGETED_THRESHOLD if threshold is None
                          else threshold), 0.0  # fmt: skip
