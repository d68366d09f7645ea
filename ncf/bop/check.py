"""Validation of a BOP dataset folder, and the summary ``ncf check-dataset`` prints.

Every problem is one line naming the file and the field. Checks: models load and match their
models_info (diameter within 5 %), every scene's JSON parses (K pinhole, rotations orthonormal),
GT obj_ids are known, scene_gt_info is aligned with scene_gt, every view has an rgb or gray image
whose size is the camera's, depth and masks (when present) have that size too, and test targets
name known objects and existing test views. Optional parts that are absent are counted, never
reported as problems.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset, BopScene, ModelInfo
from ncf.bop.images import image_format, role_problem
from ncf.bop.ply import read_ply
from ncf.bop.records import VISIBILITY_BINS
from ncf.errors import DataError
from ncf.geometry.mesh import diameter

#: Relative tolerance between a model's vertex diameter and models_info's diameter.
DIAMETER_TOLERANCE = 0.05


@dataclass
class SplitCounts:
    """Counts for one split; ``visib_hist`` has 10 bins of visib_fract over [0, 1]."""

    name: str
    scenes: int = 0
    images: int = 0
    instances: int = 0
    images_with_depth: int = 0
    instances_with_mask: int = 0
    instances_with_mask_visib: int = 0
    scenes_without_gt: int = 0
    scenes_without_gt_info: int = 0
    visib_hist: np.ndarray = field(default_factory=lambda: np.zeros(10, np.int64))


@dataclass
class DatasetReport:
    """What :func:`check_dataset` found: the problems (one line each) and the counts."""

    root: Path
    obj_ids: list[int] = field(default_factory=list)
    model_folders: list[str] = field(default_factory=list)
    splits: list[SplitCounts] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def check_dataset(
    root: str | Path,
    split: str | None = None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> DatasetReport:
    """Validates the dataset at ``root`` (all splits, or only ``split``).

    Args:
        root: dataset folder.
        split: one split folder name (e.g. ``test``), or None for every split.
        progress: called with (scenes checked, scenes) after each scene.

    Returns:
        A :class:`DatasetReport`; it raises only when ``root`` or ``split`` does not exist.
    """
    dataset = BopDataset(root)
    report = DatasetReport(root=dataset.root, model_folders=dataset.model_folders())
    known = _check_models(dataset, report)
    report.obj_ids = sorted(known)
    splits = [split] if split is not None else dataset.splits()
    if split is not None:
        dataset.split_path(split)  # raises with the list of splits if it does not exist
    if not splits:
        report.problems.append(f"{dataset.root}: no split folder with scenes found")
    test_views: set[tuple[int, int]] = set()
    for name in splits:
        summary = SplitCounts(name)
        sensor = _guard(report, lambda name=name: dataset.sensor_camera(name))
        size = None if sensor is None else (sensor.width, sensor.height)
        scene_ids = dataset.scene_ids(name)
        for done, scene_id in enumerate(scene_ids, start=1):
            scene = _guard(report, lambda name=name, s=scene_id: dataset.scene(name, s))
            if scene is not None:
                _check_scene(scene, known, size, summary, report)
                if name.startswith("test"):
                    test_views |= {(scene.scene_id, im_id) for im_id in scene.im_ids}
            progress(done, len(scene_ids))
        report.splits.append(summary)
    _check_targets(dataset, report, test_views)
    return report


def _guard(report: DatasetReport, fn: Callable):
    try:
        return fn()
    except DataError as err:
        report.problems.append(str(err))
        return None


def _check_models(dataset: BopDataset, report: DatasetReport) -> set[int]:
    known: set[int] = set()
    if not report.model_folders:
        report.problems.append(f"{dataset.root}: no models folder")
    for folder in report.model_folders:
        infos: dict[int, ModelInfo] | None = _guard(report, lambda f=folder: dataset.models_info(f))
        if infos is None:
            continue
        known |= set(infos)
        for obj_id, info in infos.items():
            path = dataset.model_path(obj_id, folder)
            mesh = _guard(report, lambda p=path: read_ply(p))
            if mesh is None:
                continue
            if len(mesh.faces) == 0:
                report.problems.append(f"{path}: face: no triangles")
            measured = diameter(mesh.vertices)
            if abs(measured - info.diameter) > DIAMETER_TOLERANCE * info.diameter:
                report.problems.append(
                    f'{dataset.root / folder / "models_info.json"}: "{obj_id}".diameter: '
                    f"{info.diameter:g} mm, but the model's vertices span {measured:.1f} mm"
                )
    return known


def _check_scene(
    scene: BopScene,
    known: set[int],
    size: tuple[int, int] | None,
    summary: SplitCounts,
    report: DatasetReport,
) -> None:
    summary.scenes += 1
    summary.images += len(scene.im_ids)
    if scene.gt is None:
        summary.scenes_without_gt += 1
    if scene.gt_info is None:
        summary.scenes_without_gt_info += 1
    gt_path, info_path = scene.path / "scene_gt.json", scene.path / "scene_gt_info.json"
    for im_id, gts in (scene.gt or {}).items():
        if im_id not in scene.camera:
            report.problems.append(f'{gt_path}: "{im_id}": image not in scene_camera.json')
        for gt_id, gt in enumerate(gts):
            if known and gt.obj_id not in known:
                report.problems.append(
                    f'{gt_path}: "{im_id}"[{gt_id}].obj_id: {gt.obj_id} is not in models_info'
                )
        summary.instances += len(gts)
        if scene.gt_info is not None:
            infos = scene.gt_info.get(im_id)
            if infos is None or len(infos) != len(gts):
                got = "missing" if infos is None else f"{len(infos)} entries"
                report.problems.append(
                    f'{info_path}: "{im_id}": {got}, scene_gt.json has {len(gts)} instances'
                )
            else:
                fracts = np.clip([i.visib_fract for i in infos], 0.0, 1.0)
                summary.visib_hist += np.histogram(fracts, VISIBILITY_BINS)[0]
    for im_id in scene.im_ids:
        size = _check_view(scene, im_id, size, summary, report)


def _check_view(
    scene: BopScene,
    im_id: int,
    size: tuple[int, int] | None,
    summary: SplitCounts,
    report: DatasetReport,
) -> tuple[int, int] | None:
    """Checks the image files of one view; returns the expected size for the next views."""
    image = scene.image_path("rgb", im_id) or scene.image_path("gray", im_id)
    if image is None:
        report.problems.append(f"{scene.path}: image {im_id}: no rgb/ or gray/ image")
        return size
    header = _guard(report, lambda: image_format(image))
    if header is None:
        return size
    found = header[:2]
    role = "rgb" if image.parent.name == "rgb" else "gray"
    if (problem := role_problem(image, role, header[2])) is not None:
        report.problems.append(problem)
    if size is None:
        size = found  # without camera.json, the first image fixes the size for the rest
    elif found != size:
        report.problems.append(
            f"{image}: size: {found[0]}×{found[1]}, camera says {size[0]}×{size[1]}"
        )
    others = [("depth", scene.image_path("depth", im_id))]
    for gt_id in range(len((scene.gt or {}).get(im_id, []))):
        for folder in ("mask", "mask_visib"):
            path = scene.image_path(folder, im_id, gt_id)
            if path is not None:
                others.append((folder, path))
    for folder, path in others:
        if path is None:
            continue
        summary.images_with_depth += folder == "depth"
        summary.instances_with_mask += folder == "mask"
        summary.instances_with_mask_visib += folder == "mask_visib"
        header = _guard(report, lambda p=path: image_format(p))
        if header is None:
            continue
        if (problem := role_problem(path, folder, header[2])) is not None:
            report.problems.append(problem)
        if header[:2] != size:
            report.problems.append(
                f"{path}: size: {header[0]}×{header[1]}, camera says {size[0]}×{size[1]}"
            )
    return size


def _check_targets(
    dataset: BopDataset, report: DatasetReport, test_views: set[tuple[int, int]]
) -> None:
    """Targets name known objects and, when a test split was checked, existing views."""
    for name in ("test_targets_bop19.json", "test_targets_bop24.json"):
        targets = _guard(report, lambda n=name: dataset.targets(n))
        if targets is None:
            continue
        for i, t in enumerate(targets):
            if test_views and (t.scene_id, t.im_id) not in test_views:
                report.problems.append(
                    f"{dataset.root / name}: [{i}]: scene {t.scene_id} image {t.im_id} is not "
                    "in any test split"
                )
            if t.obj_id is not None and report.obj_ids and t.obj_id not in report.obj_ids:
                report.problems.append(
                    f"{dataset.root / name}: [{i}].obj_id: {t.obj_id} is not in models_info"
                )


def format_report(report: DatasetReport) -> str:
    """The human-readable summary of a :class:`ncf.bop.check.DatasetReport`."""
    ids = ", ".join(str(i) for i in report.obj_ids) or "none"
    folders = ", ".join(report.model_folders) or "-"
    lines = [
        f"dataset   {report.root}",
        f"models    {len(report.obj_ids)} objects ({ids}) in {folders}",
    ]
    for s in report.splits:
        lines.append(
            f"split     {s.name}: {s.scenes} scenes, {s.images} images, {s.instances} instances"
        )
        lines.append(
            f"          depth for {s.images_with_depth}/{s.images} images; masks for "
            f"{s.instances_with_mask}/{s.instances} (visible: {s.instances_with_mask_visib}); "
            f"scenes without scene_gt: {s.scenes_without_gt}, without scene_gt_info: "
            f"{s.scenes_without_gt_info}"
        )
        if s.visib_hist.sum():
            peak = max(int(s.visib_hist.max()), 1)
            lines.append("          visib_fract histogram:")
            for i, count in enumerate(s.visib_hist):
                bar = "#" * round(30 * count / peak)
                lines.append(f"            {i / 10:.1f}-{(i + 1) / 10:.1f} {count:7d} {bar}")
    lines.append("status    " + ("ok" if report.ok else f"{len(report.problems)} problem(s)"))
    return "\n".join(lines)


def format_problems(report: DatasetReport, limit: int = 50) -> str:
    """The report's problems, one ``error:`` line each, at most ``limit`` of them."""
    lines = [f"error: {line}" for line in report.problems[:limit]]
    if len(report.problems) > limit:
        lines.append(f"error: ... and {len(report.problems) - limit} more")
    return "\n".join(lines)
