"""The bodies of the commands that combine several stages (the CLI parses and prints; these do
the work and are usable from Python as they are)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset
from ncf.bop.detections import Detection
from ncf.bop.files import save_json, write_text
from ncf.bop.images import read_rgb, write_rgb
from ncf.config import InferenceConfig
from ncf.errors import DataError
from ncf.inference.detections import DetectionSource, FileDetections, GtDetections
from ncf.inference.estimate import PoseEstimate, PoseEstimator
from ncf.inference.split import split_depth_range
from ncf.methods.registry import load_estimator


def load_estimators(
    runs: list[Path], device: str = "auto", config: InferenceConfig | None = None
) -> dict[int, PoseEstimator]:
    """obj_id → the estimator of the run that knows it; DataError when two runs know one."""
    estimators: dict[int, PoseEstimator] = {}
    for path in runs:
        estimator = load_estimator(path, device=device, config=config)
        for obj_id in estimator.obj_ids:
            if obj_id in estimators:
                raise DataError(path, None, f"a second run for obj_id {obj_id}")
            estimators[obj_id] = estimator
    return estimators


def detection_source(spec: str | None, dataset: BopDataset | None, split: str,
                     obj_ids: set[int]) -> DetectionSource | None:  # fmt: skip
    """``gt`` (the GT boxes: an oracle), a BOP detections JSON file, or None."""
    if spec is None:
        return None
    if spec == "gt":
        if dataset is None:
            raise DataError("--detections gt", None, "needs --dataset (the GT boxes)")
        return GtDetections(dataset, split)
    return FileDetections(spec, dataset, obj_ids)


def check_model(estimator: PoseEstimator, dataset: BopDataset, obj_id: int,
                strict: bool = False) -> str | None:  # fmt: skip
    """A warning when the dataset's model of ``obj_id`` is not the run's (another diameter or
    other vertices), None when they agree; with ``strict`` a DataError instead."""
    from ncf.runs import vertices_digest

    run_info = estimator.run.models_info()[obj_id]
    info = dataset.models_info("models").get(obj_id)
    if info is None:
        return None
    digest = vertices_digest(dataset.load_model(obj_id))
    if digest == estimator.run.objects[obj_id].digest:
        return None
    message = (f"obj_id {obj_id} of {dataset.root} is not the model {estimator.run.path} was "
               f"trained on (diameter {info.diameter:.1f} vs {run_info.diameter:.1f} mm)"
               )  # fmt: skip
    if strict:
        raise DataError(dataset.root / "models", f'"{obj_id}"', message)
    return message


def pose_json(obj_id: int, estimates: list[PoseEstimate]) -> dict:
    """The JSON of ``ncf estimate --image``: the best estimate's fields at the top level, and
    every estimate (several for several detections) under ``estimates``."""

    def entry(e: PoseEstimate) -> dict:
        return {"has_pose": e.has_pose, "reason": e.reason,
                "cam_R_obj": e.cam_R_obj.ravel().tolist(), "cam_t_obj": e.cam_t_obj.tolist(),
                "score": e.score, "num_correspondences": e.num_correspondences,
                "num_inliers": e.num_inliers, "num_queries": e.num_queries,
                "timings": e.timings}  # fmt: skip

    return {"obj_id": obj_id, **entry(estimates[0]), "estimates": [entry(e) for e in estimates]}


def estimate_image(estimator: PoseEstimator, image: Path, K: np.ndarray, obj_id: int,
                   json_out: Path, overlay: Path | None = None,
                   depth_range: tuple[float, float] | None = None,
                   boxes: list[Detection] | tuple = ()) -> list[PoseEstimate]:  # fmt: skip
    """Estimates ``obj_id`` in one image; writes the JSON (and the overlay PNG, drawn with the
    run's own copy of the model) only when everything succeeded."""
    from ncf.viz.overlay import pose_overlay

    rgb = read_rgb(image)
    estimates = estimator.estimate(rgb, K, obj_id, depth_range=depth_range, boxes=boxes)
    picture = None
    if overlay is not None:
        best = estimates[0]
        pose = (best.cam_R_obj, best.cam_t_obj) if best.has_pose else None
        picture = pose_overlay(rgb, estimator.run.load_model(obj_id), K, pose)
    write_text(json_out, json.dumps(pose_json(obj_id, estimates), indent=1))
    if picture is not None:
        write_rgb(overlay, picture)
    return estimates


def visualize_view(estimator: PoseEstimator, out: Path, dataset: Path, split: str,
                   scene_id: int, im_id: int, obj_id: int | None = None,
                   depth_range: tuple[float, float] | None = None):  # fmt: skip
    """The pictures of one estimate on a dataset view (GT drawn too); zoom-mode runs look
    through the GT box. Returns :class:`ncf.viz.figures.Figures`."""
    from ncf.viz.figures import write_figures

    data = BopDataset(dataset)
    scene = data.scene(split, scene_id)
    if im_id not in scene.camera:
        raise DataError(scene.path / "scene_camera.json", f'"{im_id}"', "no such image")
    rgb = scene.load_rgb(im_id)
    if rgb is None:
        raise DataError(scene.path / "rgb", None, f"image {im_id} not found")
    obj_id = estimator.obj_ids[0] if obj_id is None else obj_id
    gts = [g for g in (scene.gt or {}).get(im_id, []) if g.obj_id == obj_id]
    gt = (gts[0].cam_R_obj, gts[0].cam_t_obj) if gts else None
    near_far = depth_range or split_depth_range(data, split)
    boxes = []
    if estimator.needs_boxes:
        found = GtDetections(data, split).detect(scene_id, im_id, rgb, scene.camera[im_id].K)[0]
        boxes = [d for d in found if d.obj_id == obj_id]
    return write_figures(estimator, rgb, scene.camera[im_id].K, obj_id, out,
                         estimator.run.load_model(obj_id), gt, near_far, boxes)  # fmt: skip


def visualize_image(estimator: PoseEstimator, out: Path, image: Path, K: np.ndarray,
                    obj_id: int | None = None, depth_range: tuple[float, float] | None = None,
                    boxes: list[Detection] | tuple = ()):  # fmt: skip
    """The pictures of one estimate on an image file."""
    from ncf.viz.figures import write_figures

    obj_id = estimator.obj_ids[0] if obj_id is None else obj_id
    return write_figures(estimator, read_rgb(image), K, obj_id, out,
                         estimator.run.load_model(obj_id), None, depth_range, boxes)  # fmt: skip


def analyze(dataset: Path, results: list[Path], out: Path, split: str = "test",
            correspondences: Path | None = None, targets: Path | None = None,
            ) -> tuple[str, list[str]]:  # fmt: skip
    """The paper's occlusion analyses into ``out``; returns (the AR table as markdown, notes)."""
    from ncf.eval import analysis
    from ncf.eval.evaluate import evaluate, markdown_table
    from ncf.eval.params import parse_result_filename

    evaluations, notes = {}, []
    for path in results:
        try:
            method = parse_result_filename(path.name)[0]
        except ValueError:
            method = path.stem
        evaluations[method] = evaluate(dataset, split, path, targets)
        notes += [f"({method}) {note}" for note in evaluations[method].notes]
    diameters = {i: m.diameter for i, m in BopDataset(dataset).models_info("models_eval").items()}
    table = analysis.ar_table(evaluations)
    mssd = analysis.mssd_by_visibility(evaluations, diameters)
    inliers = None
    if correspondences is not None:
        inliers = analysis.inlier_fractions(dataset, split, correspondences)
        save_json(out / "inliers_by_visibility.json", inliers.__dict__)
    save_json(out / "ar_table.json", table)
    write_text(out / "ar_table.md", markdown_table(table))
    save_json(out / "mssd_by_visibility.json", {"bins": analysis.bin_labels(), **mssd})
    analysis.plot(out / "analysis.png", inliers, mssd)
    return markdown_table(table), notes
