"""Estimate every target of a BOP split; resumable, never half-written.

Each target's object is estimated by the estimator that knows it (one run per object, or one
multi-object run for several). Zoom-mode estimators get the image's detections of the object
(from a :class:`ncf.inference.detections.DetectionSource`). Finished images are appended to
``OUT.partial`` as one JSON line each (a line cut short by a kill does not parse and is dropped);
a rerun with the same settings skips them, and the results CSV is written atomically only when
every image is done, after which the partial file is removed. The time of an image is the wall
time of all its objects (detection, features, field and RANSAC), as the BOP rules ask.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset
from ncf.bop.records import Target
from ncf.bop.results import Estimate, write_results
from ncf.errors import DataError
from ncf.inference.correspondence_files import correspondence_path, save_correspondences
from ncf.inference.detections import DetectionSource
from ncf.inference.estimate import PoseEstimate, PoseEstimator


@dataclass
class SplitSummary:
    images: int
    estimates: int
    skipped_images: int
    """Images already done by an earlier, interrupted call."""
    seconds_per_image: float
    """Median wall time per image of this call (NaN when none was processed)."""


def split_depth_range(dataset: BopDataset, split: str) -> tuple[float, float]:
    """(near, far) mm: the range of GT object distances (camera Z of the model origins) in the
    split, widened by each object's radius so the whole surface lies inside."""
    infos = dataset.models_info("models")
    near, far = np.inf, -np.inf
    for scene_id in dataset.scene_ids(split):
        for gts in (dataset.scene(split, scene_id).gt or {}).values():
            for gt in gts:
                radius = infos[gt.obj_id].diameter / 2.0 if gt.obj_id in infos else 0.0
                near = min(near, float(gt.cam_t_obj[2]) - radius)
                far = max(far, float(gt.cam_t_obj[2]) + radius)
    if not np.isfinite(near):
        why = "no ground truth to take the depth range from; give --depth-range"
        raise DataError(dataset.split_path(split), None, why)
    return max(near, 1.0), far


def split_targets(dataset: BopDataset, split: str, targets_file: Path | None) -> list[Target]:
    """The BOP'19 targets (``targets_file`` or the split's targets file, see
    :meth:`BopDataset.targets_path`) of the split's scenes; without a targets file, every GT
    object instance of every image."""
    scene_ids = set(dataset.scene_ids(split))
    if targets_file is not None or dataset.targets_path(split).is_file():
        from ncf.bop.targets import load_targets

        path = targets_file or dataset.targets_path(split)
        targets = [t for t in load_targets(path) if t.scene_id in scene_ids]
        if any(t.obj_id is None for t in targets):
            raise DataError(path, "obj_id", "BOP'24 targets (no obj_id) are not supported")
        return targets
    counts: dict[tuple[int, int, int], int] = defaultdict(int)
    for scene_id in sorted(scene_ids):
        for im_id, gts in sorted((dataset.scene(split, scene_id).gt or {}).items()):
            for gt in gts:
                counts[(scene_id, im_id, gt.obj_id)] += 1
    return [Target(s, i, o, n) for (s, i, o), n in counts.items()]


def _read_partial(path: Path, settings: dict) -> dict[tuple[int, int], list[dict]]:
    """Finished images of an earlier call with the same settings (others start over)."""
    if not path.is_file():
        return {}
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        if json.loads(lines[0]) != {"settings": settings}:
            return {}
    except (IndexError, ValueError):
        return {}
    done = {}
    for line in lines[1:]:
        try:
            entry = json.loads(line)
            done[(int(entry["scene_id"]), int(entry["im_id"]))] = entry["rows"]
        except (ValueError, KeyError, TypeError):
            continue  # a line cut short by an interruption
    return done


def _rows(scene_id: int, im_id: int, obj_id: int, estimates: list[PoseEstimate]) -> list[dict]:
    return [
        {
            "scene_id": scene_id,
            "im_id": im_id,
            "obj_id": obj_id,
            "score": e.score,
            "R": e.cam_R_obj.ravel().tolist(),
            "t": e.cam_t_obj.tolist(),
        }
        for e in estimates
        if e.has_pose
    ]


def estimate_split(
    estimators: dict[int, PoseEstimator],
    dataset_root: str | Path | BopDataset,
    split: str,
    out_csv: str | Path,
    targets_file: str | Path | None = None,
    depth_range: tuple[float, float] | None = None,
    correspondences_dir: str | Path | None = None,
    progress: Callable[[int, int], None] = lambda done, total: None,
    detections: DetectionSource | None = None,
) -> SplitSummary:
    """Writes a BOP19 results CSV for every target whose object has an estimator.

    Args:
        estimators: obj_id → the :class:`PoseEstimator` that knows it.
        dataset_root: the BOP dataset's folder, or the dataset already open.
        detections: where zoom-mode estimators get their boxes (required when one needs them).
        depth_range: (near, far) mm; default :func:`split_depth_range`.
        correspondences_dir: also save each target's correspondences for ``ncf analyze``.
        progress: called with (images done, images in all) after each image.
    """
    dataset = dataset_root if isinstance(dataset_root, BopDataset) else BopDataset(dataset_root)
    out_csv = Path(out_csv)
    targets = [t for t in split_targets(dataset, split, targets_file and Path(targets_file))
               if t.obj_id in estimators]  # fmt: skip
    if not targets:
        raise DataError(dataset.split_path(split), None,
                        f"no target of objects {sorted(estimators)} in the split")  # fmt: skip
    if detections is None and any(e.needs_boxes for e in estimators.values()):
        raise DataError("--detections", None, "zoom-mode runs need detections")
    near_far = depth_range or split_depth_range(dataset, split)
    by_image: dict[tuple[int, int], list[Target]] = defaultdict(list)
    for target in targets:
        by_image[(target.scene_id, target.im_id)].append(target)
    settings = {
        "split": split, "depth_range": list(near_far),
        "objects": sorted(estimators), "targets": len(targets),
        "inference": [repr(estimators[k].config) for k in sorted(estimators)],
        "detections": type(detections).__name__ if detections is not None else None,
    }  # fmt: skip
    partial = out_csv.with_name(out_csv.name + ".partial")
    done = _read_partial(partial, settings)
    skipped = len(done)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    if not done:
        partial.write_text(json.dumps({"settings": settings}) + "\n", encoding="utf-8")
    times = []
    with open(partial, "a", encoding="utf-8") as log:
        scene = None
        for count, (scene_id, im_id) in enumerate(sorted(by_image), start=1):
            if (scene_id, im_id) in done:
                progress(count, len(by_image))
                continue
            if scene is None or scene.scene_id != scene_id:
                scene = dataset.scene(split, scene_id)
            rgb = scene.load_rgb(im_id)
            if rgb is None:
                raise DataError(scene.path / "rgb", None, f"image {im_id} not found")
            K = scene.camera[im_id].K
            began = time.perf_counter()
            boxes, elsewhere = [], 0.0
            if detections is not None and any(e.needs_boxes for e in estimators.values()):
                boxes, elsewhere = detections.detect(scene_id, im_id, rgb, K)
            rows: list[dict] = []
            for target in by_image[(scene_id, im_id)]:
                estimator = estimators[target.obj_id]
                found = estimator.estimate(
                    rgb, K, target.obj_id, depth_range=near_far,
                    boxes=[b for b in boxes if b.obj_id == target.obj_id],
                    max_instances=max(target.inst_count or 1, 1),
                    return_correspondences=correspondences_dir is not None,
                )  # fmt: skip
                rows += _rows(scene_id, im_id, target.obj_id, found)
                corr = found[0].correspondences
                if correspondences_dir is not None and corr is not None:
                    path = correspondence_path(correspondences_dir, scene_id, im_id, target.obj_id)
                    path.parent.mkdir(parents=True, exist_ok=True)
                    points = corr.pts_cam if corr.pts_cam is not None else corr.uv
                    save_correspondences(path, points, corr.pts_obj)
            seconds = time.perf_counter() - began + elsewhere
            times.append(seconds)
            for row in rows:
                row["time"] = seconds
            entry = {"scene_id": scene_id, "im_id": im_id, "rows": rows}
            log.write(json.dumps(entry) + "\n")
            log.flush()
            done[(scene_id, im_id)] = rows
            progress(count, len(by_image))
    estimates = [
        Estimate(
            r["scene_id"],
            r["im_id"],
            r["obj_id"],
            r["score"],
            np.array(r["R"]).reshape(3, 3),
            np.array(r["t"]),
            r["time"],
        )
        for key in sorted(done)
        for r in done[key]
    ]
    write_results(out_csv, estimates)
    partial.unlink()
    return SplitSummary(len(by_image), len(estimates), skipped,
                        float(np.median(times)) if times else float("nan"))  # fmt: skip
