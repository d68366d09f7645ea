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
from ncf.methods.detector import TrainedDetector
from ncf.methods.registry import load_estimator


def load_runs(
    runs: list[Path], device: str = "auto", config: InferenceConfig | None = None,
    zoom: dict[str, float] | None = None,
) -> tuple[dict[int, PoseEstimator], TrainedDetector | None]:
    """(obj_id → the pose estimator of the run that knows it, the detector among the runs or
    None); DataError when two runs know one object or two are detectors. ``zoom``: test-time
    zoom settings in place of the runs' (:func:`ncf.methods.registry.load_estimator`)."""
    estimators: dict[int, PoseEstimator] = {}
    detector = None
    for path in runs:
        estimator = load_estimator(path, device=device, config=config, zoom=zoom)
        if isinstance(estimator, TrainedDetector):
            if detector is not None:
                raise DataError(path, None, "a second detector run")
            detector = estimator
            continue
        for obj_id in estimator.obj_ids:
            if obj_id in estimators:
                raise DataError(path, None, f"a second run for obj_id {obj_id}")
            estimators[obj_id] = estimator
    if not estimators and detector is None:
        raise DataError("--run", None, "no run given")
    return estimators, detector


def load_estimators(
    runs: list[Path], device: str = "auto", config: InferenceConfig | None = None
) -> dict[int, PoseEstimator]:
    """The pose estimators of :func:`load_runs` (a detector among the runs is refused)."""
    estimators, detector = load_runs(runs, device, config)
    if detector is not None:
        raise DataError(detector.run.path, None, "a detector run, not a pose estimator")
    return estimators


def detection_source(spec: str | None, dataset: BopDataset | None, split: str,
                     obj_ids: set[int], detector: TrainedDetector | None = None,
                     ) -> DetectionSource | None:  # fmt: skip
    """``gt`` (the GT boxes: an oracle), a BOP detections JSON file, or without ``spec`` the
    trained ``detector`` (None when there is none)."""
    if spec is None:
        return detector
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
            method = parse_result_filename(path.name).method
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


def estimate_image_command(estimators: dict[int, PoseEstimator], detector: TrainedDetector | None,
                           image: Path, K: np.ndarray, obj_id: int | None, json_out: Path,
                           overlay: Path | None, depth_range: tuple[float, float] | None,
                           box: tuple[float, float, float, float] | None) -> str:  # fmt: skip
    """``ncf estimate --image``: the poses of one object in one image (zoom-mode runs look
    through ``box`` or the detector's boxes); returns the line to print."""
    if not estimators:
        raise DataError("--run", None, "no pose estimation run given")
    obj = min(estimators) if obj_id is None else obj_id
    if obj not in estimators:
        raise DataError("--obj-id", None, f"no run knows obj_id {obj}")
    estimator = estimators[obj]
    boxes: list[Detection] = []
    if estimator.needs_boxes:
        if box is not None:
            boxes = [Detection(0, 0, obj, box)]
        elif detector is not None:
            boxes = [d for d in detector.boxes(read_rgb(image)) if d.obj_id == obj]
        else:
            raise DataError("--box", None, "a zoom-mode run needs --box or a detector --run")
    found = estimate_image(estimator, image, K, obj, json_out, overlay, depth_range, boxes)
    best = found[0]
    status = f"{best.num_inliers} inliers" if best.has_pose else best.reason
    return f"obj {obj}: {status} in {best.timings.get('total', 0):.2f} s → {json_out}"


def estimate_dataset(estimators: dict[int, PoseEstimator], detector: TrainedDetector | None,
                     dataset: Path, split: str, out: Path, targets: Path | None,
                     depth_range: tuple[float, float] | None, detections: str | None,
                     correspondences: Path | None, strict: bool, progress,
                     ) -> list[str]:  # fmt: skip
    """``ncf estimate --dataset``: a BOP19 results CSV for the split's targets; returns the
    lines to print (warnings first)."""
    from ncf.inference.split import estimate_split

    if not estimators:
        raise DataError("--run", None, "no pose estimation run given")
    data = BopDataset(dataset)
    lines = []
    for obj in sorted(estimators):
        warning = check_model(estimators[obj], data, obj, strict)
        if warning:
            lines.append(f"warning: {warning}")
    source = detection_source(detections, data, split, set(estimators), detector)
    summary = estimate_split(estimators, dataset, split, out, targets, depth_range,
                             correspondences, progress, source)  # fmt: skip
    resumed = f" ({summary.skipped_images} done before)" if summary.skipped_images else ""
    lines.append(f"{summary.estimates} estimates for {summary.images} images{resumed}, "
                 f"median {summary.seconds_per_image:.2f} s per image → {out}")  # fmt: skip
    return lines


def detect(run: Path, out: Path, dataset: Path | None, split: str, image: Path | None,
           device: str = "auto", progress=lambda done, total: None,
           config: InferenceConfig | None = None) -> tuple[int, int]:  # fmt: skip
    """``ncf detect``: BOP detections of a detector run for every image of a split (or one
    image, as scene 0, image 0) into ``out``; returns (detections, images)."""
    from ncf.bop.detections import save_detections

    detector = load_estimator(run, device=device, config=config)
    if not isinstance(detector, TrainedDetector):
        raise DataError(run, None, "not a detector run (`ncf train --method detector`)")
    found: list[Detection] = []
    if image is not None:
        found = detector.boxes(read_rgb(image))
        save_detections(out, found)
        return len(found), 1
    data = BopDataset(dataset)
    views = [(s, i) for s in data.scene_ids(split) for i in data.scene(split, s).im_ids]
    scene = None
    for done, (scene_id, im_id) in enumerate(views, start=1):
        if scene is None or scene.scene_id != scene_id:
            scene = data.scene(split, scene_id)
        rgb = scene.load_rgb(im_id)
        if rgb is None:
            raise DataError(scene.path / "rgb", None, f"image {im_id} not found")
        found += detector.boxes(rgb, scene_id, im_id)
        progress(done, len(views))
    save_detections(out, found)
    return len(found), len(views)


def synthesize(job, models: Path | None, workers: int, progress) -> str:
    """``ncf synth``: renders (or completes) the job's split; returns the line to print."""
    from ncf.synth.writer import synthesize as render

    counts = render(job, models, workers=workers, progress=progress)
    kept = f" (kept {counts['resumed_images']} finished)" if counts["resumed_images"] else ""
    return f"wrote {counts['images']} images in {counts['scenes']} scenes to " \
        f"{job.out / job.split}{kept}"
