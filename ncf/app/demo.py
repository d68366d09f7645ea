"""``ncf demo``: the whole method on the built-in objects, from nothing to a report.

Synthesises an occluded test split of the four built-in objects, estimates every target with
NCF and both 2D-3D baselines (weights shipped in ``ncf/weights``, trained by :func:`train_models`
— the recipe ``experiments/builtin_benchmark.sh`` runs), evaluates them with the BOP metrics,
runs the occlusion analyses and writes ``report.html``. Every step is resumable: rerunning
continues where an interrupted run stopped.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ncf.config import SampleConfig
from ncf.synth.scene import SynthConfig
from ncf.synth.writer import SynthJob, synthesize

WEIGHTS = Path(__file__).resolve().parent.parent / "weights"
METHODS = ("ncf", "bl-full", "bl-visib")
OBJECTS = (1, 2, 3, 4)
METHOD_NAMES = {"ncf": "NCF", "bl-full": "BL-full", "bl-visib": "BL-visib"}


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
    train_images: int = 1500
    train_seed: int = 10
    val_images: int = 40
    val_seed: int = 11
    preset: str = "tiny"
    steps: int = 1500
    batch_size: int = 4
    lr: float = 1e-3
    optimizer: str = "adam"
    precision: str = "bf16"
    roll_deg: float = 0.0
    """Camera-roll augmentation of the training images (TrainConfig.roll_deg)."""

    def synth_config(self) -> SynthConfig:
        return SynthConfig(
            width=self.width,
            height=self.height,
            depth_range=self.depth_range,
            azimuth_range=self.azimuth_range,
            elevation_range=self.elevation_range,
        )


def run_name(method: str, obj_id: int) -> str:
    return f"{method}_obj{obj_id:02d}"


def synthesize_split(
    out: Path, split: str, images: int, seed: int, recipe: DemoRecipe, workers: int,
    progress: Callable[[int], None] = lambda done: None,
) -> Path:  # fmt: skip
    """Writes (or completes) ``split`` of the demo dataset in ``out``; returns ``out``."""
    job = SynthJob(out=out, split=split, num_images=images, config=recipe.synth_config(),
                   seed=seed)  # fmt: skip
    synthesize(job, None, workers=workers, progress=progress)
    return out


def train_models(
    data: Path,
    runs: Path,
    recipe: DemoRecipe = DemoRecipe(),
    methods: tuple[str, ...] = METHODS,
    objects: tuple[int, ...] = OBJECTS,
    progress: Callable[[str, int, int], None] = lambda name, step, total: None,
) -> dict[str, Path]:
    """Trains (or resumes) every (method, object) run of the recipe on ``data``'s train split."""
    from ncf.training.loop import TrainConfig, train

    done = {}
    for method in methods:
        for obj_id in objects:
            name = run_name(method, obj_id)
            cfg = TrainConfig(
                dataset=str(data), split="train_synth", obj_id=obj_id, out=str(runs / name),
                preset=recipe.preset, method=method, steps=recipe.steps,
                batch_size=recipe.batch_size, lr=recipe.lr, optimizer=recipe.optimizer,
                precision=recipe.precision, val_split="val_synth", val_every=500,
                checkpoint_every=250, samples=SampleConfig(), roll_deg=recipe.roll_deg,
            )  # fmt: skip
            total = cfg.steps
            train(cfg, resume=True, progress=lambda log, n=name, k=total: progress(n, log.step, k))
            done[name] = runs / name
    return done


def shipped_runs(runs: Path | None = None) -> dict[str, Path]:
    """The run folders to use: ``runs`` (e.g. freshly trained) or the weights in the package."""
    folder = runs or WEIGHTS
    found = {}
    for method in METHODS:
        for obj_id in OBJECTS:
            path = folder / run_name(method, obj_id)
            if (path / "weights.safetensors").is_file():
                found[run_name(method, obj_id)] = path
    return found


def trained_steps(run: Path) -> int | None:
    """The step a run's weights were saved at (their metadata, else the last val.csv row)."""
    from safetensors import safe_open

    with safe_open(str(run / "weights.safetensors"), "pt") as f:
        step = (f.metadata() or {}).get("step")
    if step is not None:
        return int(step)
    val = run / "val.csv"
    if val.is_file():
        rows = val.read_text(encoding="utf-8").strip().splitlines()[1:]
        return int(rows[-1].split(",")[0]) if rows else None
    return None


def recipe_of(runs: dict[str, Path]) -> dict:
    """The training settings of the runs (from their config.json), for the report; ``steps``
    is the steps the weights actually had (per run, as text)."""
    any_run = next(iter(runs.values()))
    train = json.loads((any_run / "config.json").read_text(encoding="utf-8"))["train"]
    settings = {k: train[k] for k in ("preset", "batch_size", "lr", "optimizer")}
    settings["roll_deg"] = train.get("roll_deg", 0.0)  # runs from before the option: none
    steps = sorted({trained_steps(path) or train["steps"] for path in runs.values()})
    settings["steps"] = " / ".join(str(s) for s in steps)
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
) -> DemoResult:
    """Data → (training) → estimates of the three methods → BOP evaluation → analyses → report.

    Args:
        train: retrain every model from scratch with ``recipe`` instead of the shipped weights.
        runs_dir: use the runs in this folder (named like the shipped ones) instead.
        say: receives one line per stage (the CLI prints them).
        progress_factory: (description, total) → a callable(done) for progress bars, or None.
    """
    from ncf.app.report import write_report
    from ncf.eval import analysis
    from ncf.eval.evaluate import evaluate, write_evaluation
    from ncf.inference.split import estimate_split
    from ncf.methods.baseline import load_estimator

    out = Path(out)
    data = out / "data"

    def bar(description: str, total: int):
        return progress_factory(description, total) if progress_factory else (lambda *done: None)

    say(f"1. synthesising {recipe.test_images} occluded test images of the built-in objects")
    synthesize_split(data, "test", recipe.test_images, recipe.test_seed, recipe, workers,
                     bar("synth test", recipe.test_images))  # fmt: skip
    if train:
        say(f"   training data: {recipe.train_images} + {recipe.val_images} images")
        synthesize_split(data, "train_synth", recipe.train_images, recipe.train_seed, recipe,
                         workers, bar("synth train", recipe.train_images))  # fmt: skip
        synthesize_split(data, "val_synth", recipe.val_images, recipe.val_seed, recipe, workers)
        say(f"2. training {len(METHODS) * len(OBJECTS)} models ({recipe.preset} preset, "
            f"{recipe.steps} steps each) in {out / 'runs'}")  # fmt: skip
        runs = train_models(data, out / "runs", recipe)
    else:
        runs = shipped_runs(runs_dir)
        say(f"2. using the {len(runs)} models in {runs_dir or WEIGHTS}")
    if not runs:
        from ncf.errors import DataError

        raise DataError(WEIGHTS, None, "no shipped weights; run `ncf demo --train`")
    evaluations, results = {}, {}
    for method in METHODS:
        estimators = {}
        for obj_id in OBJECTS:
            if run_name(method, obj_id) in runs:
                estimators[obj_id] = load_estimator(runs[run_name(method, obj_id)])
        if not estimators:
            continue
        name = METHOD_NAMES[method]
        csv = out / "results" / f"{method.replace('-', '')}_demo-test.csv"
        say(f"3. estimating with {name} ({len(estimators)} objects) → {csv}")
        estimate_split(estimators, data, "test", csv, depth_range=recipe.depth_range,
                       correspondences_dir=out / "correspondences" / method,
                       progress=bar(f"estimate {name}", recipe.test_images))  # fmt: skip
        results[name] = csv
        evaluations[name] = evaluate(data, "test", csv)
        write_evaluation(out / "eval" / method, evaluations[name])
        ar = evaluations[name].scores.get("bop19_average_recall", float("nan"))
        say(f"   {name}: AR {ar:.3f}")
    say("4. occlusion analyses and the report")
    diameters = {i: m.diameter for i, m in _infos(data).items()}
    mssd = analysis.mssd_by_visibility(evaluations, diameters)
    inliers = {
        METHOD_NAMES[m]: analysis.inlier_fractions(data, "test", out / "correspondences" / m)
        for m in METHODS
        if (out / "correspondences" / m).is_dir()
    }
    report = write_report(out, data, runs, evaluations, mssd, inliers, recipe)
    say(f"done: open {report}")
    return DemoResult(out, report, {k: v.scores for k, v in evaluations.items()})


def _infos(data: Path):
    from ncf.bop import BopDataset

    return BopDataset(data).models_info("models_eval")
