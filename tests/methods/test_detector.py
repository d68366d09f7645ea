"""The 2D detection stage: targets, decoding, learning a batch, evaluation, the CLI."""

import json

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.bop.detections import Detection, load_detections, save_detections
from ncf.config import DetectorConfig, TrainConfig, preset
from ncf.datasets.detections import DetectorExamples, centre_targets
from ncf.eval.detections import evaluate_detections
from ncf.inference.detections import GtDetections
from ncf.methods.base import Targets
from ncf.methods.detector import decode
from ncf.methods.registry import load_estimator, method_of
from ncf.models.detector import STRIDE, DetectorOutput
from ncf.training.loop import train

CFG = DetectorConfig(width=96, height=72)


def test_centre_targets_mark_the_box_centre_size_and_offset():
    boxes = np.array([[10.0, 20.0, 30.0, 12.0], [60.0, 8.0, 16.0, 16.0]])
    t = centre_targets(boxes, np.array([0, 1]), np.array([0.8, 0.05]), 2, CFG)
    cx, cy = (10 + 15) / STRIDE, (20 + 6) / STRIDE
    row, col = int(cy), int(cx)
    assert t["heat"][0, row, col] == 1.0 and t["mask"][row, col] == 1.0
    np.testing.assert_allclose(t["size"][:, row, col], np.log([30.0, 12.0]))
    np.testing.assert_allclose(t["offset"][:, row, col], [cx - col, cy - row])
    assert t["mask"].sum() == 1  # the hidden (5 % visible) box is no positive...
    assert 0.5 < t["heat"][1].max() < 1.0  # ...but softens the negatives around it


def test_decoding_a_planted_output_gives_the_box_back():
    h, w = CFG.height // STRIDE, CFG.width // STRIDE
    heat = torch.full((1, 2, h, w), -10.0)
    size = torch.zeros(1, 2, h, w)
    offset = torch.zeros(1, 2, h, w)
    heat[0, 1, 5, 7] = 5.0
    size[0, :, 5, 7] = torch.log(torch.tensor([20.0, 10.0]))
    offset[0, :, 5, 7] = torch.tensor([0.25, 0.5])
    (found,) = decode(DetectorOutput(heat, size, offset), CFG, top=3)
    ((k, box, score),) = found
    cx, cy = (7 + 0.25) * STRIDE, (5 + 0.5) * STRIDE
    assert k == 1 and score > 0.99
    np.testing.assert_allclose(box, [cx - 10, cy - 5, 20, 10], atol=1e-4)


def test_the_detector_learns_a_batch(toy_root):
    torch.manual_seed(0)
    cfg = preset("detector-tiny")
    method = method_of("detector", cfg)
    train_cfg = TrainConfig(str(toy_root), "test", (1, 2), "", preset="detector-tiny",
                            method="detector")  # fmt: skip
    data = method.dataset(train_cfg, "test", cfg, False, 0)
    batch = method.collate([data[(0, i)] for i in range(len(data))])
    model = method.network(cfg, 2)
    targets = Targets.of(data, torch.device("cpu"))
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = method.loss(model, batch, targets, cfg, "fp32").total.item()
    for _ in range(300):
        optimizer.zero_grad()
        method.loss(model, batch, targets, cfg, "fp32").total.backward()
        optimizer.step()
    assert method.loss(model, batch, targets, cfg, "fp32").total.item() < 0.2 * first
    errors = method.errors(model, batch, targets, cfg)
    assert np.mean(errors["detection_recall"]) == 1.0
    assert np.nanmean(errors["centre_error_px"]) < 2.0


def test_gt_boxes_as_detections_score_full_recall(toy_root, tmp_path):
    found = []
    from ncf.bop import BopDataset

    source = GtDetections(BopDataset(toy_root), "test")
    for im_id in range(3):
        found += source.detect(1, im_id, None, None)[0]
    save_detections(tmp_path / "gt.json", found)
    scores = evaluate_detections(toy_root, "test", tmp_path / "gt.json")
    rows = {r["obj_id"]: r for r in scores.rows}
    assert rows["all"]["recall_bbox_obj"] == 1.0 and rows["all"]["centre_error_px"] == 0.0
    shifted = [Detection(d.scene_id, d.im_id, d.obj_id,
                         (d.bbox[0] + d.bbox[2], d.bbox[1], d.bbox[2], d.bbox[3]))
               for d in found]  # fmt: skip
    save_detections(tmp_path / "off.json", shifted)
    scores = evaluate_detections(toy_root, "test", tmp_path / "off.json")
    assert {r["obj_id"]: r for r in scores.rows}["all"]["recall_bbox_obj"] == 0.0


def test_only_the_best_inst_count_boxes_of_a_target_object_count(toy_root, tmp_path):
    from ncf.bop import BopDataset

    source = GtDetections(BopDataset(toy_root), "test")
    found = [d for im_id in range(3) for d in source.detect(1, im_id, None, None)[0]]
    # every GT box, but each behind a better-scored wrong box of its object: a file of every
    # peak must not find more than the boxes a pose estimate looks through
    decoys = [Detection(d.scene_id, d.im_id, d.obj_id,
                        (d.bbox[0] + d.bbox[2], d.bbox[1], d.bbox[2], d.bbox[3]), 0.9)
              for d in found]  # fmt: skip
    truths = [Detection(d.scene_id, d.im_id, d.obj_id, d.bbox, 0.1) for d in found]

    def recall(detections: list[Detection]) -> float:
        save_detections(tmp_path / "d.json", detections)
        rows = evaluate_detections(toy_root, "test", tmp_path / "d.json").rows
        return {r["obj_id"]: r for r in rows}["all"]["recall_bbox_obj"]

    assert recall(truths) == 1.0
    assert recall(decoys + truths) == 0.0


def test_precision_recall_by_hand():
    from ncf.eval.detections import PrecisionRecall

    # three valid instances; detections: hit, false, hit, an ignored one (a hidden instance)
    curve = PrecisionRecall(np.array([0.9, 0.8, 0.7, 0.6]), np.array([1, 0, 1, -1], np.int8), 3)
    assert curve.at(0.85) == {"threshold": 0.85, "detections": 1, "precision": 1.0,
                              "recall": pytest.approx(1 / 3), "f1": pytest.approx(0.5)}
    assert curve.at(0.6)["detections"] == 3  # the ignored detection counts neither way
    assert curve.at(0.95)["precision"] == 1.0 and curve.at(0.95)["recall"] == 0.0
    best = curve.best_f1()
    assert best["threshold"] == 0.7 and best["f1"] == pytest.approx(2 / 3)
    # precisions 1, 1/2, 2/3 at the three counted ones; envelope 1, 2/3, 2/3; the hits' sum / 3
    assert curve.average_precision() == pytest.approx((1 + 2 / 3) / 3)


def test_decoys_cost_precision_not_recall_and_the_best_threshold_drops_them(toy_root, tmp_path):
    from ncf.bop import BopDataset
    from ncf.eval.detections import precision_recall

    source = GtDetections(BopDataset(toy_root), "test")
    found = [d for im_id in range(3) for d in source.detect(1, im_id, None, None)[0]]
    truths = [Detection(d.scene_id, d.im_id, d.obj_id, d.bbox, 0.9) for d in found]
    decoys = [Detection(d.scene_id, d.im_id, d.obj_id,
                        (d.bbox[0] + d.bbox[2], d.bbox[1], d.bbox[2], d.bbox[3]), 0.5)
              for d in found]  # fmt: skip
    save_detections(tmp_path / "d.json", truths + decoys)
    curve = precision_recall(toy_root, "test", tmp_path / "d.json")
    assert curve.instances == len(found) > 0
    assert curve.at(0.4)["precision"] == 0.5 and curve.at(0.4)["recall"] == 1.0
    assert curve.at(0.6)["precision"] == 1.0 and curve.at(0.6)["recall"] == 1.0
    assert curve.best_f1()["threshold"] == 0.9 and curve.average_precision() == 1.0
    # the decoys ranked first: every true box behind a false one
    save_detections(tmp_path / "d.json", [Detection(d.scene_id, d.im_id, d.obj_id, d.bbox,
                                                    1.0 - d.score) for d in truths + decoys])
    worse = precision_recall(toy_root, "test", tmp_path / "d.json")
    assert worse.average_precision() == pytest.approx(0.5)
    assert worse.best_f1()["threshold"] == pytest.approx(0.1)


def test_targeted_keeps_the_best_boxes_of_each_target_object():
    from ncf.eval.detections import targeted

    found = [Detection(1, 0, obj, (0, 0, 1, 1), score)
             for obj, score in ((1, 0.9), (2, 0.8), (1, 0.7), (1, 0.5), (3, 0.4))]  # fmt: skip
    kept = targeted(found, {1: 2, 3: 1})
    assert [(d.obj_id, d.score) for d in kept] == [(1, 0.9), (1, 0.7), (3, 0.4)]


@pytest.fixture(scope="module")
def detector_run(toy_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("detector") / "run"
    train(TrainConfig(str(toy_root), "test", (1, 2), str(out), preset="detector-tiny",
                      method="detector", steps=4, batch_size=2, lr=1e-3, optimizer="adam",
                      checkpoint_every=4, val_split="test", val_every=4))  # fmt: skip
    return out


def test_a_detector_run_detects_and_is_refused_as_a_pose_run(detector_run, toy_root, tmp_path):
    runner = CliRunner()
    out = tmp_path / "d.json"
    result = runner.invoke(app, ["detect", "--run", str(detector_run), "--dataset",
                                 str(toy_root), "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert isinstance(json.loads(out.read_text()), list)
    load_detections(out)  # valid BOP detections
    val = (detector_run / "val.csv").read_text()
    assert "detection_recall" in val and "centre_error_px" in val
    refused = runner.invoke(app, ["estimate", "--run", str(detector_run), "--dataset",
                                  str(toy_root), "--out",
                                  str(tmp_path / "r_toy-test.csv")])  # fmt: skip
    assert refused.exit_code == 2 and "no pose estimation run" in refused.stderr
    estimator = load_estimator(detector_run)
    image = np.zeros((240, 320, 3), np.uint8)
    assert all(isinstance(d, Detection) for d in estimator.boxes(image))


def test_the_detector_gives_a_splits_targets_every_peak(detector_run):
    from ncf.config import InferenceConfig

    def peaks(detections: list[Detection]) -> list[tuple]:
        return [(d.obj_id, tuple(map(float, d.bbox)), d.score) for d in detections]

    estimator = load_estimator(detector_run)
    image = np.random.default_rng(0).integers(0, 255, (240, 320, 3), np.uint8)
    cfg = estimator.cfg.detector
    everything = peaks(estimator.detect(1, 0, image, None)[0])
    assert len(everything) == cfg.max_per_object * len(estimator.run.obj_ids)
    scores = [score for *_, score in everything]
    assert scores == sorted(scores, reverse=True)
    threshold = float(np.median(scores))
    above = [p for p in everything if p[2] >= threshold]
    assert 0 < len(above) < len(everything)
    assert peaks(estimator.boxes(image, threshold=threshold)) == above  # the same, thresholded
    assert peaks(estimator.boxes(image)) == [p for p in everything if p[2] >= cfg.score_threshold]
    asked = load_estimator(detector_run, config=InferenceConfig(detection_threshold=threshold))
    assert peaks(asked.detect(1, 0, image, None)[0]) == above


def test_the_detector_images_are_the_split_images(toy_root):
    data = DetectorExamples(toy_root, "test", (1, 2), CFG, augment_images=False)
    assert len(data) == 3 and len(data.examples) == 6  # 3 images, 6 instances
    item = data[0]
    assert item["image"].shape == (3, 72, 96) and item["heat"].shape == (2, 18, 24)
    assert (item["box_obj"] >= 0).sum() == item["mask"].sum() or item["mask"].sum() > 0
