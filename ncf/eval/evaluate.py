"""``ncf evaluate``: BOP'19 scores of a results CSV on a BOP split, as bop_toolkit computes them.

Writes ``scores_bop19.json`` with the toolkit's keys, recall tables per object and per
visibility bin (JSON and markdown), and the per-estimate errors in the toolkit's layout
(``error=TYPE_ntop=-1[_delta=…_tau=…]/errors_SCENE.json``), so both can be compared file by file.
Without depth images VSD cannot be computed: the VSD keys are left out and the mean of AR_MSSD
and AR_MSPD is reported as ``average_recall_mssd_mspd`` instead.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ncf.bop import BopDataset, load_targets
from ncf.bop.files import save_json, write_text
from ncf.bop.records import ROTATION_TOLERANCE, VISIBILITY_BINS
from ncf.bop.results import Estimate, read_results
from ncf.errors import DataError
from ncf.eval.params import DATASETS, VSD_DELTA_DEFAULT, VSD_TAUS, parse_result_filename
from ncf.eval.pose_errors import EstimateErrors, compute_errors
from ncf.eval.scoring import GTInstance, Scores, average_time, score, valid_gts
from ncf.geometry.transforms import rotation_error

BOP19_ERRORS = ("vsd", "mssd", "mspd")


@dataclass
class Evaluation:
    """What :func:`evaluate` found. ``scores`` has the toolkit's keys; ``notes`` says what could
    not be computed and why."""

    scores: dict[str, float]
    per_object: list[dict]
    per_visibility: list[dict]
    records: list[EstimateErrors]
    error_types: list[str]
    vsd_delta: float
    notes: list[str] = field(default_factory=list)


def evaluate(
    dataset_root: str | Path,
    split: str,
    results_path: str | Path,
    targets_path: str | Path | None = None,
    error_types: Iterable[str] = BOP19_ERRORS,
    dataset_name: str | None = None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> Evaluation:
    """Evaluates ``results_path`` on ``split`` of the dataset (docs/evaluation.md §5–7).

    Args:
        dataset_name: a BOP dataset name (lm, lmo, ycbv, ...) for the nominal image size and VSD δ;
            by default taken from the results file name (METHOD_DATASET-SPLIT.csv), else the
            size comes from camera.json (or the first depth image) and δ = 15 mm.

    Raises:
        DataError: bad results file (line number given), missing targets, unknown objects.
    """
    dataset = BopDataset(dataset_root)
    results_path = Path(results_path)
    estimates = read_results(results_path)
    infos = dataset.models_info("models_eval")
    _check_estimates(results_path, estimates, infos)
    targets_path = Path(targets_path) if targets_path else dataset.targets_path(split)
    if not targets_path.is_file():
        raise DataError(targets_path, None, "targets file not found (pass --targets)")
    targets = [t for t in load_targets(targets_path) if t.obj_id is not None]
    if not targets:
        raise DataError(targets_path, None, "no BOP'19 targets (obj_id, inst_count) in the file")
    width, height, delta = _params(dataset, split, results_path, dataset_name)

    scenes = {s: dataset.scene(split, s) for s in sorted({t.scene_id for t in targets})}
    gts, gt_infos = {}, {}
    for t in targets:
        scene = scenes[t.scene_id]
        if scene.gt is None or t.im_id not in scene.gt:
            raise DataError(scene.path / "scene_gt.json", f'"{t.im_id}"', "target image has no GT")
        gts[(t.scene_id, t.im_id)] = scene.gt[t.im_id]
        info = (scene.gt_info or {}).get(t.im_id)
        if info is None:
            raise DataError(scene.path / "scene_gt_info.json", f'"{t.im_id}"', "missing")
        gt_infos[(t.scene_id, t.im_id)] = info

    error_types = list(dict.fromkeys(error_types))
    notes = []
    if "vsd" in error_types:
        missing = sum(
            scenes[s].image_path("depth", i) is None
            for s, i in {(t.scene_id, t.im_id) for t in targets}
        )
        if missing:
            error_types.remove("vsd")
            notes.append(
                f"VSD not computed: {missing} target image(s) of split {split!r} have no depth; "
                "reporting average_recall_mssd_mspd = (AR_MSSD + AR_MSPD) / 2 instead of "
                "bop19_average_recall"
            )
    records = compute_errors(
        dataset, split, estimates, targets, error_types, width, height, delta, progress, scenes
    )
    instances = valid_gts(targets, gts, gt_infos)
    diameters = {i: info.diameter for i, info in infos.items()}
    bop_types = [e for e in error_types if e in BOP19_ERRORS]
    scores = score(records, instances, bop_types, diameters, width)
    times = {(e.scene_id, e.im_id): e.time for e in estimates}
    summary = _summary(scores, bop_types, average_time(times))
    return Evaluation(
        scores=summary,
        per_object=_table(scores, bop_types, instances, "obj_id"),
        per_visibility=_table(scores, bop_types, instances, "visibility"),
        records=records,
        error_types=error_types,
        vsd_delta=delta,
        notes=notes,
    )


def _check_estimates(path: Path, estimates: list[Estimate], infos: dict) -> None:
    for e in estimates:
        if e.obj_id not in infos:
            raise DataError(path, f"line {e.line}.obj_id", f"{e.obj_id} is not in models_eval")
        if rotation_error(e.cam_R_obj) > ROTATION_TOLERANCE:
            raise DataError(path, f"line {e.line}.R", "not a rotation matrix")


def _params(dataset: BopDataset, split: str, results: Path, name: str | None):
    if name is None:
        try:
            name = parse_result_filename(results.name).dataset
        except ValueError:
            name = None
    if name in DATASETS:
        p = DATASETS[name]
        return p.width, p.height, p.vsd_delta
    camera = dataset.sensor_camera(split)
    if camera is not None:
        return camera.width, camera.height, VSD_DELTA_DEFAULT
    from ncf.bop.images import image_size

    for scene_id in dataset.scene_ids(split):
        scene = dataset.scene(split, scene_id)
        for im_id in scene.im_ids:
            path = scene.image_path("depth", im_id) or scene.image_path("rgb", im_id)
            if path is not None:
                w, h = image_size(path)
                return w, h, VSD_DELTA_DEFAULT
    raise DataError(dataset.root, "camera.json", "image size unknown: no camera.json, no images")


def _summary(scores: Scores, error_types: list[str], time: float) -> dict[str, float]:
    out = {f"bop19_average_recall_{e}": scores.recall(e) for e in error_types}
    if all(e in error_types for e in BOP19_ERRORS):
        out["bop19_average_recall"] = float(
            np.mean([out[f"bop19_average_recall_{e}"] for e in BOP19_ERRORS])
        )
    elif "mssd" in error_types and "mspd" in error_types:
        out["average_recall_mssd_mspd"] = float(
            np.mean([out["bop19_average_recall_mssd"], out["bop19_average_recall_mspd"]])
        )
    out["bop19_average_time_per_image"] = time
    return out


def _table(scores: Scores, error_types: list[str], instances: list[GTInstance], by: str):
    rows = []
    if by == "obj_id":
        groups = [
            (f"{o}", lambda g, o=o: g.obj_id == o) for o in sorted({g.obj_id for g in instances})
        ]
    else:  # bins [lo, hi), the last one closed: a fully visible instance is in 0.9-1.0
        top = float(VISIBILITY_BINS[-1])

        def in_bin(g: GTInstance, lo: float, hi: float) -> bool:
            return lo <= g.visib_fract < hi or (hi == top and g.visib_fract == hi)

        groups = [
            (f"{lo:.1f}-{hi:.1f}", lambda g, lo=lo, hi=hi: in_bin(g, lo, hi))
            for lo, hi in itertools.pairwise(VISIBILITY_BINS.tolist())
        ]
    for name, where in groups:
        count = sum(1 for g in instances if where(g))
        if count == 0:
            continue
        row = {by: name, "instances": count}
        for e in error_types:
            row[f"ar_{e}"] = scores.recall(e, where)
        row["ar"] = float(np.mean([row[f"ar_{e}"] for e in error_types])) if error_types else 0.0
        if "mssd" in error_types:  # the classic single-threshold figure (CORRECT_THRESHOLDS[1])
            row["recall_mssd_0.1d"] = scores.recall_at("mssd", 1, where)
        rows.append(row)
    return rows


def markdown_table(rows: list[dict]) -> str:
    if not rows:
        return "(no valid GT instances)\n"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "|".join("---" for _ in keys) + "|"]
    for r in rows:
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in r.values()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_evaluation(out: str | Path, ev: Evaluation) -> None:
    """scores_bop19.json, per_object.{json,md}, per_visibility.{json,md}, notes.txt and the
    per-estimate errors in the toolkit's folder layout, all written atomically."""
    out = Path(out)
    save_json(out / "scores_bop19.json", ev.scores)
    for name, rows in (("per_object", ev.per_object), ("per_visibility", ev.per_visibility)):
        save_json(out / f"{name}.json", rows)
        write_text(out / f"{name}.md", markdown_table(rows))
    if ev.notes:
        write_text(out / "notes.txt", "\n".join(ev.notes) + "\n")
    for err in ev.error_types:
        vsd_name = f"error=vsd_ntop=-1_delta={ev.vsd_delta:.3f}_tau={{:.3f}}"
        folders = (
            [(vsd_name.format(tau), k) for k, tau in enumerate(VSD_TAUS)]
            if err == "vsd"
            else [(f"error={err}_ntop=-1", 0)]
        )
        for folder, k in folders:
            by_scene: dict[int, list] = {}
            for r in ev.records:
                ordered = sorted(r.errors[err].items(), key=lambda item: str(item[0]))
                entry = {
                    "errors": {str(g): [v[k]] for g, v in ordered},
                    "est_id": r.est_id,
                    "gt_visib_fracts": {str(g): f for g, f in r.gt_visib_fracts.items()},
                    "im_id": r.im_id,
                    "obj_id": r.obj_id,
                    "scene_id": r.scene_id,
                    "score": r.score,
                }  # fmt: skip
                by_scene.setdefault(r.scene_id, []).append(entry)
            for scene_id, entries in by_scene.items():
                save_json(out / folder / f"errors_{scene_id:06d}.json", entries)


def evaluate_to_folder(
    dataset_root: str | Path,
    results_path: str | Path,
    out: str | Path,
    split: str | None = None,
    targets_path: str | Path | None = None,
    errors: str = ",".join(BOP19_ERRORS),
    dataset_name: str | None = None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> tuple[Evaluation, Path]:
    """``ncf evaluate``, as bop_toolkit's eval_bop19_pose.py: dataset, split and split type come
    from the results file's name (``METHOD_DATASET-SPLIT[-SPLITTYPE].csv``; ``--split`` and
    ``--dataset-name`` override them), a name whose dataset is a BOP dataset of another image
    size than the dataset folder's is refused, and the evaluation goes to OUT/RESULT_NAME/ so
    that several methods share one ``out``. Returns the evaluation and its folder."""
    kinds = [e.strip() for e in errors.split(",") if e.strip()]
    unknown = [e for e in kinds if e not in BOP19_ERRORS]
    if unknown:
        why = f"BOP'19 scores need vsd, mssd or mspd; got {', '.join(unknown)}"
        raise DataError("--errors", None, why)
    results_path = Path(results_path)
    try:
        name = parse_result_filename(results_path.name)
    except ValueError:
        if dataset_name is None or split is None:
            why = "not METHOD_DATASET-SPLIT.csv: rename it, or give --dataset-name and --split"
            raise DataError(results_path, None, why) from None
        name = None
    split = split or name.split_folder
    if dataset_name is None and name is not None:
        _check_dataset_name(BopDataset(dataset_root), split, results_path, name.dataset)
    ev = evaluate(dataset_root, split, results_path, targets_path, kinds, dataset_name, progress)
    folder = Path(out) / results_path.stem
    write_evaluation(folder, ev)
    return ev, folder


def _check_dataset_name(dataset: BopDataset, split: str, results: Path, name: str) -> None:
    """DataError when the file's dataset name is a BOP dataset whose image size is not the
    dataset folder's (its δ and MSPD normalisation would be wrong)."""
    if name not in DATASETS:
        return
    params = DATASETS[name]
    width, height, _ = _params(dataset, split, results, "")
    if (width, height) != (params.width, params.height):
        why = (f"the name says dataset {name} ({params.width}×{params.height}) but "
               f"{dataset.root} has {width}×{height} images; rename the file or pass "
               f"--dataset-name")  # fmt: skip
        raise DataError(results, None, why)


def format_evaluation(ev: Evaluation) -> str:
    """What ``ncf evaluate`` prints: the scores, the per-object and per-visibility tables."""
    lines = [f"{key:34s} {value:.4f}" for key, value in ev.scores.items()]
    return "\n".join([*lines, "", "per object:", markdown_table(ev.per_object),
                      "per visible fraction:", markdown_table(ev.per_visibility)])  # fmt: skip


PRECISION_THRESHOLDS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
"""The scores at which ``ncf evaluate --detections`` tabulates precision and recall."""


def evaluate_detections_to_folder(dataset_root: str | Path, detections: str | Path,
                                  out: str | Path, split: str | None = None,
                                  targets: str | Path | None = None) -> str:  # fmt: skip
    """``ncf evaluate --detections``: writes detection_scores.{json,md} (recall per object) and
    detection_precision.{json,md} (the precision-recall sweep, its average precision and the
    threshold of the best F1) into ``out`` and returns the tables (see
    :mod:`ncf.eval.detections`)."""
    from ncf.eval.detections import evaluate_detections, precision_recall

    split = split or "test"
    scores = evaluate_detections(dataset_root, split, detections, targets)
    curve = precision_recall(dataset_root, split, detections, targets)
    best = curve.best_f1()
    sweep = [curve.at(t) for t in PRECISION_THRESHOLDS]
    precision = {"average_precision": curve.average_precision(), "instances": curve.instances,
                 "best_f1": best, "sweep": sweep}  # fmt: skip
    table = markdown_table(scores.rows)
    chosen = {**best, "threshold": f"{best['threshold']:.3f} (best F1)"}
    sweep_table = markdown_table([*sweep, chosen])
    save_json(Path(out) / "detection_scores.json", scores.rows)
    write_text(Path(out) / "detection_scores.md", table)
    save_json(Path(out) / "detection_precision.json", precision)
    write_text(Path(out) / "detection_precision.md",
               f"average precision {precision['average_precision']:.4f}\n\n{sweep_table}")
    return (f"detections of {detections}:\n{table}"
            f"precision against the score (AP {precision['average_precision']:.4f}, every "
            f"detection of a target object):\n{sweep_table}"
            f"wrote {Path(out) / 'detection_scores.json'}, detection_precision.json")
