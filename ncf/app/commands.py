"""The bodies of the commands that combine several stages (the CLI parses and prints; these do
the work and are usable from Python as they are).

``ncf estimate``, ``ncf detect`` and ``ncf visualize`` take one :class:`EstimateJob`; each reads
its input once and hands it down the data path (image → detection → zoom → method → pose → CSV or
JSON), never back up.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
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

Progress = Callable[[int, int], None]
"""Called with (done, in all) after each image."""


def _quiet(done: int, total: int) -> None:
    """A progress callback that shows nothing."""


@dataclass(frozen=True)
class EstimateJob:
    """What ``ncf estimate``, ``ncf detect`` and ``ncf visualize`` are asked to do: the runs,
    the input (a BOP split, one view of it, or one image file) and where the results go.

    The input is ``dataset`` (with ``split``; ``scene_id`` and ``im_id`` for one view) or
    ``image`` (with ``K``).
    """

    runs: tuple[Path, ...]
    """Run folders of ``ncf train`` (one per object, or a multi-object run, and a detector run
    for zoom mode); ``detect`` and ``visualize`` use the first."""
    out: Path | None = None
    """The results CSV of a split, the JSON of an image, the detections JSON of ``detect``, or
    the folder of ``visualize``'s pictures."""
    dataset: Path | None = None
    split: str = "test"
    scene_id: int | None = None
    im_id: int | None = None
    targets: Path | None = None
    """Targets file (default: DATASET/test_targets_bop19.json)."""
    image: Path | None = None
    K: np.ndarray | None = None
    """Intrinsics (3, 3) of ``image``, pixels."""
    obj_id: int | None = None
    """The object of ``image`` or of the view (default: the runs' first)."""
    box: tuple[float, float, float, float] | None = None
    """Zoom-mode runs on ``image``: the object's box x, y, w, h px (default: the detector's)."""
    depth_range: tuple[float, float] | None = None
    """(near, far) camera Z to search, mm (default: the run's or the split's)."""
    detections: str | None = None
    """Zoom-mode runs on a split: a BOP detections JSON or ``gt`` (default: the detector run)."""
    correspondences: Path | None = None
    """Folder to save each target's correspondences in (for ``ncf analyze``)."""
    overlay: Path | None = None
    """PNG of ``image`` with the pose drawn."""
    strict: bool = False
    """Refuse a dataset whose models differ from the runs'."""
    device: str = "auto"
    config: InferenceConfig | None = None
    zoom: dict[str, float] | None = None
    """Test-time zoom settings in place of the runs' (:func:`load_estimator`)."""
    models: Path | None = None
    """A BOP models folder for runs shipped without their meshes (default: the dataset's)."""

    @property
    def models_folder(self) -> Path | None:
        """Where runs shipped without their meshes take them from: ``models``, else the
        dataset's ``models`` folder, else none."""
        if self.models is not None:
            return self.models
        return self.dataset / "models" if self.dataset is not None else None


def load_runs(
    runs: list[Path], device: str = "auto", config: InferenceConfig | None = None,
    zoom: dict[str, float] | None = None, models: Path | None = None,
) -> tuple[dict[int, PoseEstimator], TrainedDetector | None]:
    """(obj_id → the pose estimator of the run that knows it, the detector among the runs or
    None); DataError when two runs know one object or two are detectors. ``zoom`` and
    ``models``: see :func:`ncf.methods.registry.load_estimator`."""
    estimators: dict[int, PoseEstimator] = {}
    detector = None
    for path in runs:
        estimator = load_estimator(path, device=device, config=config, zoom=zoom, models=models)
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


def visualize(job: EstimateJob):
    """``ncf visualize``: the pictures of one estimate of the run ``job.runs[0]`` into the
    folder ``job.out``, on the dataset view (``job.scene_id``, ``job.im_id``; GT drawn too,
    zoom-mode runs look through the GT box) or on ``job.image``. Returns
    :class:`ncf.viz.figures.Figures`."""
    from ncf.viz.figures import write_figures

    estimator = load_estimator(job.runs[0], device=job.device, config=job.config,
                               models=job.models_folder)
    obj_id = estimator.obj_ids[0] if job.obj_id is None else job.obj_id
    gt, near_far, boxes = None, job.depth_range, []
    if job.dataset is None:
        rgb, K = read_rgb(job.image), job.K
    else:
        data = BopDataset(job.dataset)
        scene = data.scene(job.split, job.scene_id)
        if job.im_id not in scene.camera:
            raise DataError(scene.path / "scene_camera.json", f'"{job.im_id}"', "no such image")
        rgb, K = scene.load_rgb(job.im_id), scene.camera[job.im_id].K
        if rgb is None:
            raise DataError(scene.path / "rgb", None, f"image {job.im_id} not found")
        gts = [g for g in (scene.gt or {}).get(job.im_id, []) if g.obj_id == obj_id]
        gt = (gts[0].cam_R_obj, gts[0].cam_t_obj) if gts else None
        near_far = near_far or split_depth_range(data, job.split)
        if estimator.needs_boxes:
            found = GtDetections(data, job.split).detect(job.scene_id, job.im_id, rgb, K)[0]
            boxes = [d for d in found if d.obj_id == obj_id]
    return write_figures(estimator, rgb, K, obj_id, job.out, estimator.run.load_model(obj_id),
                         gt, near_far, boxes)  # fmt: skip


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


def estimate(job: EstimateJob, progress: Progress = _quiet) -> list[str]:
    """``ncf estimate``: the poses of one object in ``job.image`` (→ the JSON ``job.out``, and
    ``job.overlay``) or a BOP19 results CSV ``job.out`` for every target of ``job.split``;
    returns the lines to print (warnings first)."""
    estimators, detector = load_runs(list(job.runs), job.device, job.config, job.zoom,
                                     job.models_folder)
    if not estimators:
        raise DataError("--run", None, "no pose estimation run given")
    if job.image is not None:
        return [_estimate_image(job, estimators, detector)]
    return _estimate_dataset(job, estimators, detector, progress)


def _estimate_image(job: EstimateJob, estimators: dict[int, PoseEstimator],
                    detector: TrainedDetector | None) -> str:  # fmt: skip
    """The image read once → its boxes (``job.box`` or the detector's, for zoom-mode runs) →
    the estimates → the JSON (and the overlay PNG, drawn with the run's own copy of the model),
    written only when everything succeeded."""
    from ncf.viz.overlay import pose_overlay

    obj = min(estimators) if job.obj_id is None else job.obj_id
    if obj not in estimators:
        raise DataError("--obj-id", None, f"no run knows obj_id {obj}")
    estimator = estimators[obj]
    if estimator.needs_boxes and job.box is None and detector is None:
        raise DataError("--box", None, "a zoom-mode run needs --box or a detector --run")
    rgb = read_rgb(job.image)
    boxes: list[Detection] = []
    if estimator.needs_boxes:
        if job.box is not None:
            boxes = [Detection(0, 0, obj, job.box)]
        else:
            boxes = [d for d in detector.boxes(rgb) if d.obj_id == obj]
    found = estimator.estimate(rgb, job.K, obj, depth_range=job.depth_range, boxes=boxes)
    best = found[0]
    picture = None
    if job.overlay is not None:
        pose = (best.cam_R_obj, best.cam_t_obj) if best.has_pose else None
        picture = pose_overlay(rgb, estimator.run.load_model(obj), job.K, pose)
    write_text(job.out, json.dumps(pose_json(obj, found), indent=1))
    if picture is not None:
        write_rgb(job.overlay, picture)
    status = f"{best.num_inliers} inliers" if best.has_pose else best.reason
    return f"obj {obj}: {status} in {best.timings.get('total', 0):.2f} s → {job.out}"


def _estimate_dataset(job: EstimateJob, estimators: dict[int, PoseEstimator],
                      detector: TrainedDetector | None, progress: Progress) -> list[str]:
    """The dataset opened once → its models checked against the runs' → the detection source
    → :func:`ncf.inference.split.estimate_split` → the CSV."""
    from ncf.inference.split import estimate_split

    data = BopDataset(job.dataset)
    lines = []
    for obj in sorted(estimators):
        warning = check_model(estimators[obj], data, obj, job.strict)
        if warning:
            lines.append(f"warning: {warning}")
    source = detection_source(job.detections, data, job.split, set(estimators), detector)
    summary = estimate_split(estimators, data, job.split, job.out, job.targets, job.depth_range,
                             job.correspondences, progress, source)  # fmt: skip
    resumed = f" ({summary.skipped_images} done before)" if summary.skipped_images else ""
    lines.append(f"{summary.estimates} estimates for {summary.images} images{resumed}, "
                 f"median {summary.seconds_per_image:.2f} s per image → {job.out}")  # fmt: skip
    return lines


def detect(job: EstimateJob, progress: Progress = _quiet) -> tuple[int, int]:
    """``ncf detect``: BOP detections of the detector run ``job.runs[0]`` for every image of
    ``job.split`` (or ``job.image``, as scene 0, image 0) into ``job.out``; returns
    (detections, images)."""
    from ncf.bop.detections import save_detections

    run = job.runs[0]
    detector = load_estimator(run, device=job.device, config=job.config,
                              models=job.models_folder)
    if not isinstance(detector, TrainedDetector):
        raise DataError(run, None, "not a detector run (`ncf train --method detector`)")
    found: list[Detection] = []
    if job.image is not None:
        found = detector.boxes(read_rgb(job.image))
        save_detections(job.out, found)
        return len(found), 1
    data = BopDataset(job.dataset)
    views = [(s, i) for s in data.scene_ids(job.split) for i in data.scene(job.split, s).im_ids]
    scene = None
    for done, (scene_id, im_id) in enumerate(views, start=1):
        if scene is None or scene.scene_id != scene_id:
            scene = data.scene(job.split, scene_id)
        rgb = scene.load_rgb(im_id)
        if rgb is None:
            raise DataError(scene.path / "rgb", None, f"image {im_id} not found")
        found += detector.boxes(rgb, scene_id, im_id)
        progress(done, len(views))
    save_detections(job.out, found)
    return len(found), len(views)


def synthesize(job, models: Path | None, workers: int, progress) -> str:
    """``ncf synth``: renders (or completes) the job's split; returns the line to print."""
    from ncf.synth.writer import synthesize as render

    counts = render(job, models, workers=workers, progress=progress)
    kept = f" (kept {counts['resumed_images']} finished)" if counts["resumed_images"] else ""
    return f"wrote {counts['images']} images in {counts['scenes']} scenes to " \
        f"{job.out / job.split}{kept}"
