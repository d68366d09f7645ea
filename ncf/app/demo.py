"""``ncf demo``: the whole method on the built-in objects, from nothing to a report.

Synthesises an occluded test split of the four built-in objects (any seed: the scores must hold
on every draw of the distribution), estimates every target with NCF and both 2D-3D baselines
(the runs shipped in ``ncf/weights``, trained by :func:`ncf.app.demo_training.train_models`,
what ``experiments/train_demo_weights.py`` runs), evaluates them with the BOP metrics on the
targets of the objects every method has a model for, runs the occlusion analyses and writes
``report.html``. Zoom-mode runs look through the shipped detector; extra rows give each of them
through the GT boxes (an oracle: what a perfect detector would give; the methods compared at
equal detection).
Every step is resumable: rerunning continues where an interrupted run stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ncf.app.demo_training import (
    METHODS,
    OBJECTS,
    WEIGHTS,
    DemoRecipe,
    find_runs,
    recipe_of,
    synthesize_split,
    train_models,
    training_configs,
)
from ncf.runs import Run

__all__ = ["OBJECTS", "DemoRecipe", "DemoResult", "find_runs", "run_demo", "train_models"]
DEMO = DemoRecipe()
METHOD_NAMES = {"ncf": "NCF", "bl-full": "BL-full", "bl-visib": "BL-visib"}


@dataclass
class DemoResult:
    out: Path
    report: Path
    scores: dict[str, dict[str, float]]
    """method → BOP scores (toolkit keys)."""


def run_demo(
    out: str | Path,
    train: bool = False,
    recipe: DemoRecipe = DEMO,
    runs_dir: Path | None = None,
    workers: int = 2,
    say: Callable[[str], None] = lambda line: None,
    progress_factory=None,
    test_seed: int | None = None,
) -> DemoResult:
    """Data → (training) → estimates of every method → BOP evaluation → analyses → report.

    Args:
        train: retrain every model from scratch with ``recipe`` instead of the shipped weights.
        runs_dir: use the runs in this folder instead.
        say: receives one line per stage (the CLI prints them).
        progress_factory: (description, total) → a callable(done) for progress bars, or None.
        test_seed: draw the test split with this seed (default: the recipe's).
    """
    from ncf.app.commands import load_runs
    from ncf.app.report import GT_BOXES, DemoMethod, slug, write_report
    from ncf.eval import analysis
    from ncf.eval.evaluate import evaluate, evaluate_detections_to_folder, write_evaluation
    from ncf.inference.detections import GtDetections
    from ncf.inference.split import estimate_split

    out, seed = Path(out), recipe.test_seed if test_seed is None else test_seed
    data, split = out / "data", recipe.test_split(seed)

    def bar(description: str, total: int):
        return progress_factory(description, total) if progress_factory else (lambda *done: None)

    say(f"1. synthesising {recipe.test_images} occluded test images of the built-in objects "
        f"(seed {seed}) → {data / split}")  # fmt: skip
    synthesize_split(data, split, recipe.test_images, seed, recipe, workers,
                     bar("synth test", recipe.test_images))  # fmt: skip
    if train:
        splits = ((recipe.train_split, recipe.train_images, recipe.train_seed),
                  (recipe.val_split, recipe.val_images, recipe.val_seed))  # fmt: skip
        for name, images, seed_of in splits:
            say(f"   training data: {name}, {images} images")
            synthesize_split(data, name, images, seed_of, recipe, workers, bar(name, images))
        count = len(training_configs(data, out / "runs", recipe))
        say(f"2. training {count} models in {out / 'runs'} (1–2 h each on one CPU core)")
        train_models(data, out / "runs", recipe)
        runs_dir = out / "runs"
    runs = find_runs(runs_dir)
    say(f"2. using the runs in {runs_dir or WEIGHTS}: "
        + ", ".join(f"{m} ({len(r)})" for m, r in sorted(runs.items())))  # fmt: skip
    if not set(runs) & set(METHODS):
        from ncf.errors import DataError

        raise DataError(runs_dir or WEIGHTS, None, "no runs found; run `ncf demo --train`")
    scored = _common_objects(runs)
    targets = _targets_of(data, split, scored, out / "eval" / f"targets_bop19_{split}.json")
    if targets is not None:
        say(f"   evaluating on the targets of objects {scored} (those every "
            f"method has a model for): {targets}")  # fmt: skip
    detector_paths = [r.path for r in runs.get("detector", [])]
    _, detector = load_runs(detector_paths) if detector_paths else ({}, None)
    if detector is not None:
        from ncf.app.commands import EstimateJob, detect
        from ncf.config import InferenceConfig
        from ncf.methods.detector import TARGETED_THRESHOLD

        # the boxes the pose rows look through: every peak, the best inst_count per target
        boxes = out / "detections" / f"detector_demo-{split}.json"
        detect(EstimateJob((detector.run.path,), boxes, dataset=data, split=split,
                           config=InferenceConfig(detection_threshold=TARGETED_THRESHOLD)))
        summary = evaluate_detections_to_folder(data, boxes, out / "eval" / "detector", split,
                                                targets)  # fmt: skip
        say("   " + summary.replace("\n", "\n   "))
    rows = [(m, METHOD_NAMES[m], detector) for m in METHODS if m in runs]
    # Every zoom method again through the GT boxes: the methods compared at equal detection.
    rows += [
        (m, METHOD_NAMES[m] + GT_BOXES, GtDetections(_dataset(data), split))
        for m in METHODS
        if any(run.model.zoom is not None for run in runs.get(m, []))
    ]
    methods: dict[str, DemoMethod] = {}
    for method, name, source in rows:
        estimators, _ = load_runs([run.path for run in runs[method]])
        folder = slug(name)
        csv = out / "results" / f"{folder.replace('-', '')}_demo-{split}.csv"
        say(f"3. estimating with {name} ({len(estimators)} objects) → {csv}")
        needs = any(e.needs_boxes for e in estimators.values())
        estimate_split(estimators, data, split, csv, depth_range=recipe.depth_range,
                       correspondences_dir=out / "correspondences" / folder,
                       progress=bar(f"estimate {name}", recipe.test_images),
                       detections=source if needs else None)  # fmt: skip
        evaluation = evaluate(data, split, csv, targets)
        write_evaluation(out / "eval" / folder, evaluation)
        own = _own_evaluation(data, split, csv, sorted(estimators), scored, out / "eval", folder)
        methods[name] = DemoMethod(estimators, evaluation, recipe_of(runs[method]),
                                   source if needs else None, own)  # fmt: skip
        ar = evaluation.scores.get("bop19_average_recall", float("nan"))
        say(f"   {name}: AR {ar:.3f}")
        if own is not None:
            per_object = ", ".join(f"{r['obj_id']}: {r['ar']:.3f}" for r in own.per_object)
            say(f"   {name} per object, every object it has a model for: {per_object}")
    say("4. occlusion analyses and the report")
    evaluations = {name: m.evaluation for name, m in methods.items()}
    diameters = {i: m.diameter for i, m in _dataset(data).models_info("models_eval").items()}
    mssd = analysis.mssd_by_visibility(evaluations, diameters)
    inliers = {
        name: analysis.inlier_fractions(data, split, out / "correspondences" / slug(name))
        for name in methods
        if (out / "correspondences" / slug(name)).is_dir()
    }
    report = write_report(out, data, methods, mssd, inliers, recipe, split,
                          scored if targets is not None else None)
    say(f"done: open {report}")
    return DemoResult(out, report, {k: v.scores for k, v in evaluations.items()})


def _common_objects(runs: dict[str, list[Run]]) -> list[int]:
    """The objects that every pose method among ``runs`` has a model for."""
    covered = [{i for run in rs for i in run.obj_ids} for m, rs in runs.items() if m in METHODS]
    return sorted(set.intersection(*covered))


def _own_evaluation(data: Path, split: str, csv: Path, objects: list[int], scored: list[int],
                    folder: Path, slug: str):  # fmt: skip
    """The evaluation of ``csv`` on the targets of every object the method has a model for,
    written to ``folder/<slug>-own-objects``, when those are more than the ``scored`` ones
    (the per-object table shows them); None otherwise."""
    from ncf.eval.evaluate import evaluate, write_evaluation

    if set(objects) <= set(scored):
        return None
    targets = _targets_of(data, split, objects, folder / f"targets_bop19_{split}_{slug}.json")
    evaluation = evaluate(data, split, csv, targets)
    write_evaluation(folder / f"{slug}-own-objects", evaluation)
    return evaluation


def _targets_of(data: Path, split: str, objects: list[int], path: Path
                ) -> Path | None:  # fmt: skip
    """Writes the split's BOP'19 targets of ``objects`` to ``path`` and returns it; None when they
    are all the split's targets. The method table scores the objects every method covers
    (methods that lack a model for an object would otherwise score its targets as misses, and
    the rows would not compare); the per-object table, all the objects a method covers."""
    from ncf.bop import load_targets, save_targets

    source = _dataset(data).targets_path(split)
    targets, wanted = load_targets(source), set(objects)
    kept = [t for t in targets if t.obj_id in wanted]
    if not kept:
        from ncf.errors import DataError

        raise DataError(source, None, f"no targets of objects {objects} (those the runs have "
                        "models for) in this split")  # fmt: skip
    if len(kept) == len(targets):
        return None
    save_targets(path, kept)
    return path


def _dataset(data: Path):
    from ncf.bop import BopDataset

    return BopDataset(data)
