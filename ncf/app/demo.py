"""``ncf demo``: the whole method on the built-in objects, from nothing to a report.

Synthesises an occluded test split of the four built-in objects (any seed: the scores must hold
on every draw of the distribution), estimates every target with NCF and both 2D-3D baselines
(the runs shipped in ``ncf/weights``, trained by :func:`train_models` — what
``experiments/train_demo_weights.py`` runs), evaluates them with the BOP metrics on the targets
of the objects every method has a model for, runs the occlusion analyses and writes
``report.html``. Zoom-mode runs look through the shipped detector;
an extra row gives NCF through the GT boxes (an oracle: what a perfect detector would give).
Every step is resumable: rerunning continues where an interrupted run stopped.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ncf.config import PresetName, TrainConfig, ZoomSampleConfig
from ncf.runs import Run, is_run_folder
from ncf.synth.scene import SynthConfig
from ncf.synth.writer import SynthJob, synthesize

WEIGHTS = Path(__file__).resolve().parent.parent / "weights"
METHODS = ("ncf", "bl-full", "bl-visib")
OBJECTS = (1, 2, 3, 4)
METHOD_NAMES = {"ncf": "NCF", "bl-full": "BL-full", "bl-visib": "BL-visib"}


POSE_TRAINING = TrainConfig(
    dataset="", split="", obj_ids=(1,), out="", preset="zoom", steps=20_000,
    batch_size=16,
    lr=1e-3, optimizer="adam", schedule="cosine", warmup_steps=500, precision="auto",
    roll_deg=180.0, jitter_scale=0.25, val_every=1250, val_examples=48, val_poses=48,
    checkpoint_every=625,
    log_every=50,
)


@dataclass(frozen=True)
class ObjectTraining:
    """What one object's pose runs (every method alike) change in the recipe's ``pose``."""

    preset: PresetName | None = None
    """The network (and zoom size) in place of ``pose.preset``."""
    zoom_samples: ZoomSampleConfig | None = None
    """The query points in place of ``pose.zoom_samples``."""
    ncf_ray_band: float = 0.0
    """The NCF run's test-time ray band B (0: none), chosen on a tuning draw and stored with
    the run once it is trained (:meth:`ncf.runs.Run.with_test_defaults`)."""
    ncf_seed: int | None = None
    """The NCF run's training seed in place of ``pose.seed`` (the baselines keep it): the seed
    of the run that was measured and shipped, where that is not the recipe's."""


THIN_OBJECT = ObjectTraining(
    preset="zoom-96-large", zoom_samples=ZoomSampleConfig(along_rays=4_000), ncf_ray_band=2,
    ncf_seed=1,
)
"""The ruler's runs: query points also on the camera rays through its surface (without them its
field marked up to ±100 mm of empty ray as surface and its estimates lay a median 89 mm too far),
a 96 px zoom (its 28 mm width is ~9 px of a 64 px one) and the larger network (F 128 channels,
f_NCF's first layer 256 wide: NCF gained more from it than BL-full); NCF keeps, per viewing ray, the
correspondences within 2 voxels of the ray's median depth (chosen on a tuning draw), and its
shipped run is the second training seed measured (docs/training.md §4)."""
DETECTOR_TRAINING = TrainConfig(
    dataset="", split="", obj_ids=OBJECTS, out="", preset="detector", method="detector",
    steps=8_000, batch_size=16, lr=1e-3, optimizer="adam", schedule="cosine", warmup_steps=300,
    precision="auto", val_every=500, val_examples=64, checkpoint_every=250, log_every=50,
)


@dataclass(frozen=True)
class DemoRecipe:
    """Everything that defines the demo's data and models (the shipped weights used these)."""

    width: int = 320
    height: int = 240
    depth_range: tuple[float, float] = (300.0, 700.0)
    azimuth_range: tuple[float, float] = (0.0, 6.283185307179586)
    elevation_range: tuple[float, float] = (0.2, 1.3)
    """Radians: the objects are seen from the upper hemisphere (as in LM / LM-O), any roll."""
    test_images: int = 100
    test_seed: int = 12
    train_split: str = "train_big"
    train_images: int = 10_000
    train_seed: int = 20
    val_split: str = "val_zoom"
    val_images: int = 200
    val_seed: int = 13
    pose: TrainConfig = POSE_TRAINING
    """The pose methods' training (NCF, BL-full and BL-visib alike: the same budget), one run per
    object of ``pose_objects``."""
    pose_objects: tuple[int, ...] = OBJECTS
    """One run per pose method and object (``<object>_<method>``, e.g. ``pebble_ncf``): measured
    on this CPU, one network for four objects needs about four times the views of one object and
    sees fewer views per second, so per-object runs reach a useful pose sooner
    (docs/training.md). ``ncf/weights`` holds the runs trained so far."""
    pose_objects_training: tuple[tuple[int, ObjectTraining], ...] = ((4, THIN_OBJECT),)
    """(obj_id, what its runs change in ``pose``) of the objects not trained with ``pose`` alone."""
    ncf_near_weight: float = 0.1
    """λ_n of the NCF runs' near-surface head (``TrainConfig.near_weight``; the baselines have
    no SDF, so none): trained beside the SDF, it decides which query points are correspondences.
    With the rest of the recipe unchanged it raised the four-draw AR of the box's, the can's and
    the ruler's NCF runs and left the pebble's level (docs/training.md §4)."""
    detector: TrainConfig = DETECTOR_TRAINING
    """The detection stage's training."""

    def synth_config(self) -> SynthConfig:
        return SynthConfig(
            width=self.width,
            height=self.height,
            depth_range=self.depth_range,
            azimuth_range=self.azimuth_range,
            elevation_range=self.elevation_range,
        )

    def object_training(self, obj_id: int) -> ObjectTraining:
        """What ``obj_id``'s runs change in ``pose`` (nothing for most objects)."""
        return dict(self.pose_objects_training).get(obj_id, ObjectTraining())

    def test_split(self, seed: int | None = None) -> str:
        """The test split's folder: ``test`` for the default seed, ``test<seed>`` for others."""
        return "test" if seed in (None, self.test_seed) else f"test{seed}"


def synthesize_split(
    out: Path, split: str, images: int, seed: int, recipe: DemoRecipe, workers: int,
    progress: Callable[[int], None] = lambda done: None,
) -> Path:  # fmt: skip
    """Writes (or completes) ``split`` of the demo dataset in ``out``; returns ``out``."""
    job = SynthJob(out=out, split=split, num_images=images, config=recipe.synth_config(),
                   seed=seed)  # fmt: skip
    synthesize(job, None, workers=workers, progress=progress)
    return out


def run_name(method: str, obj_id: int) -> str:
    """The recipe's run of ``method`` for built-in object ``obj_id``: ``pebble_ncf``, ...."""
    from ncf.synth.objects import builtin_objects

    return f"{builtin_objects()[obj_id].name}_{method}"


def training_configs(data: Path, runs: Path, recipe: DemoRecipe = DemoRecipe()
                     ) -> dict[str, TrainConfig]:  # fmt: skip
    """run name → the config that trains it: one run per pose method and object, and the
    detector of all four objects."""
    common = {"dataset": str(data), "split": recipe.train_split, "val_split": recipe.val_split}
    configs = {}
    for obj_id in recipe.pose_objects:
        changes = recipe.object_training(obj_id)
        pose = dataclasses.replace(
            recipe.pose,
            preset=changes.preset or recipe.pose.preset,
            zoom_samples=changes.zoom_samples or recipe.pose.zoom_samples,
        )
        ncf_seed = pose.seed if changes.ncf_seed is None else changes.ncf_seed
        for method in METHODS:
            name = run_name(method, obj_id)
            near = recipe.ncf_near_weight if method == "ncf" else 0.0
            seed = ncf_seed if method == "ncf" else pose.seed
            configs[name] = dataclasses.replace(pose, method=method, obj_ids=(obj_id,),
                                                near_weight=near, seed=seed,
                                                out=str(runs / name), **common)  # fmt: skip
    configs["detector"] = dataclasses.replace(recipe.detector, out=str(runs / "detector"),
                                              **common)  # fmt: skip
    return configs


def recipe_ncf_run(data: Path, runs: Path, name: str) -> TrainConfig:
    """The config of the recipe's NCF run ``name`` (e.g. ``box_ncf``), the start of a lever's
    run; ValueError naming the recipe's NCF runs for any other name."""
    configs = training_configs(data, runs)
    if name not in configs or configs[name].method != "ncf":
        names = ", ".join(n for n, c in configs.items() if c.method == "ncf")
        raise ValueError(f"not an NCF run of the recipe: {name} (one of {names})")
    return configs[name]


def train_models(
    data: Path,
    runs: Path,
    recipe: DemoRecipe = DemoRecipe(),
    names: tuple[str, ...] | None = None,
    progress: Callable[[str, int, int], None] = lambda name, step, total: None,
) -> dict[str, Path]:
    """Trains (or resumes) the recipe's runs ``names`` (default: all of them) on ``data``'s
    training split."""
    from ncf.training.loop import train

    done = {}
    for name, cfg in training_configs(data, runs, recipe).items():
        if names is None or name in names:
            total = cfg.steps
            train(cfg, resume=True, progress=lambda log, n=name, k=total: progress(n, log.step, k))
            done[name] = Path(cfg.out)
            if cfg.method == "ncf":
                band = recipe.object_training(cfg.obj_ids[0]).ncf_ray_band
                Run.read(cfg.out).with_test_defaults(ray_band=band)
    return done


def find_runs(folder: Path | None = None) -> dict[str, list[Run]]:
    """method → the runs in ``folder`` (default: the shipped weights), read from each run
    folder's config (any folder name)."""
    folder = folder or WEIGHTS
    found: dict[str, list[Run]] = {}
    for path in sorted(p for p in folder.iterdir() if is_run_folder(p)):
        run = Run.read(path)
        found.setdefault(run.method, []).append(run)
    return found


def recipe_of(runs: list[Run]) -> dict:
    """The training settings of the runs, for the report; ``preset``, ``steps`` (the steps
    the weights actually had), ``near_weight`` (λ_n of NCF's near-surface head; "" for none)
    and ``ray_band`` (the test-time ray bands the runs carry and their objects; "" for none)
    are text, each distinct value of the runs once."""
    train = runs[0].train
    settings = {"preset": " / ".join(sorted({run.train["preset"] for run in runs}))}
    settings |= {k: train[k] for k in ("batch_size", "lr", "optimizer")}
    settings["roll_deg"] = train.get("roll_deg", 0.0)
    steps = sorted({run.trained_steps() or run.train["steps"] for run in runs})
    settings["steps"] = " / ".join(str(s) for s in steps)
    near = sorted({run.train.get("near_weight", 0.0) for run in runs})
    settings["near_weight"] = " / ".join(f"{w:g}" for w in near) if any(near) else ""
    bands = [(run.model.zoom.ray_band, run.obj_ids) for run in runs
             if run.model.zoom is not None and run.model.zoom.ray_band > 0]  # fmt: skip
    settings["ray_band"] = ", ".join(
        f"{band:g} (object{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))})"
        for band, ids in sorted(bands)
    )
    return settings


@dataclass
class DemoResult:
    out: Path
    report: Path
    scores: dict[str, dict[str, float]]
    """method → BOP scores (toolkit keys)."""


def run_demo(
    out: str | Path,
    train: bool = False,
    recipe: DemoRecipe = DemoRecipe(),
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
    from ncf.app.report import ORACLE, DemoMethod, slug, write_report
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
        from ncf.app.commands import detect
        from ncf.config import InferenceConfig
        from ncf.methods.detector import TARGETED_THRESHOLD

        # the boxes the pose rows look through: every peak, the best inst_count per target
        boxes = out / "detections" / f"detector_demo-{split}.json"
        detect(detector.run.path, boxes, data, split, None,
               config=InferenceConfig(detection_threshold=TARGETED_THRESHOLD))  # fmt: skip
        summary = evaluate_detections_to_folder(data, boxes, out / "eval" / "detector", split,
                                                targets)  # fmt: skip
        say("   " + summary.replace("\n", "\n   "))
    rows = [(m, METHOD_NAMES[m], detector) for m in METHODS if m in runs]
    if any(run.model.zoom is not None for run in runs.get("ncf", [])):
        rows.append(("ncf", ORACLE, GtDetections(_dataset(data), split)))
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
