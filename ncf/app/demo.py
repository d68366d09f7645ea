"""``ncf demo``: the whole method on the built-in objects, from nothing to a report.

Synthesises an occluded test split of the four built-in objects, estimates every target with
NCF and both 2D-3D baselines (weights shipped in ``ncf/weights``, trained by :func:`train_models`
— the recipe ``experiments/builtin_benchmark.sh`` runs), evaluates them with the BOP metrics,
runs the occlusion analyses and writes ``report.html``. Every step is resumable: rerunning
continues where an interrupted run stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ncf.config import SampleConfig
from ncf.runs import Run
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
    """The folder name of a demo run trained by :func:`train_models`."""
    return f"{method}_obj{obj_id:02d}"


def train_models(
    data: Path,
    runs: Path,
    recipe: DemoRecipe = DemoRecipe(),
    methods: tuple[str, ...] = METHODS,
    objects: tuple[int, ...] = OBJECTS,
    progress: Callable[[str, int, int], None] = lambda name, step, total: None,
) -> dict[str, Path]:
    """Trains (or resumes) every (method, object) run of the recipe on ``data``'s train split."""
    from ncf.config import TrainConfig
    from ncf.training.loop import train

    done = {}
    for method in methods:
        for obj_id in objects:
            name = run_name(method, obj_id)
            cfg = TrainConfig(
                dataset=str(data), split="train_synth", obj_ids=(obj_id,), out=str(runs / name),
                preset=recipe.preset, method=method, steps=recipe.steps,
                batch_size=recipe.batch_size, lr=recipe.lr, optimizer=recipe.optimizer,
                precision=recipe.precision, val_split="val_synth", val_every=500,
                checkpoint_every=250, samples=SampleConfig(), roll_deg=recipe.roll_deg,
            )  # fmt: skip
            total = cfg.steps
            train(cfg, resume=True, progress=lambda log, n=name, k=total: progress(n, log.step, k))
            done[name] = runs / name
    return done


def find_runs(folder: Path | None = None) -> dict[str, list[Run]]:
    """method → the runs in ``folder`` (default: the shipped weights), read from each run
    folder's config (any folder name)."""
    folder = folder or WEIGHTS
    found: dict[str, list[Run]] = {}
    for path in sorted(p for p in folder.iterdir() if (p / "weights.safetensors").is_file()):
        run = Run.read(path)
        found.setdefault(run.method, []).append(run)
    return found


def recipe_of(runs: list[Run]) -> dict:
    """The training settings of the runs, for the report; ``steps`` is the steps the weights
    actually had (per run, as text)."""
    train = runs[0].train
    settings = {k: train[k] for k in ("preset", "batch_size", "lr", "optimizer")}
    settings["roll_deg"] = train.get("roll_deg", 0.0)
    steps = sorted({run.trained_steps() or run.train["steps"] for run in runs})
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
    from ncf.app.commands import load_estimators
    from ncf.app.report import DemoMethod, write_report
    from ncf.eval import analysis
    from ncf.eval.evaluate import evaluate, write_evaluation
    from ncf.inference.split import estimate_split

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
        train_models(data, out / "runs", recipe)
        runs = find_runs(out / "runs")
    else:
        runs = find_runs(runs_dir)
        count = sum(len(v) for v in runs.values())
        say(f"2. using the {count} models in {runs_dir or WEIGHTS}")
    if not runs:
        from ncf.errors import DataError

        raise DataError(runs_dir or WEIGHTS, None, "no runs found; run `ncf demo --train`")
    methods: dict[str, DemoMethod] = {}
    for method in METHODS:
        if method not in runs:
            continue
        estimators = load_estimators([run.path for run in runs[method]])
        name = METHOD_NAMES[method]
        csv = out / "results" / f"{method.replace('-', '')}_demo-test.csv"
        say(f"3. estimating with {name} ({len(estimators)} objects) → {csv}")
        estimate_split(estimators, data, "test", csv, depth_range=recipe.depth_range,
                       correspondences_dir=out / "correspondences" / method,
                       progress=bar(f"estimate {name}", recipe.test_images))  # fmt: skip
        evaluation = evaluate(data, "test", csv)
        write_evaluation(out / "eval" / method, evaluation)
        methods[name] = DemoMethod(estimators, evaluation, recipe_of(runs[method]))
        ar = evaluation.scores.get("bop19_average_recall", float("nan"))
        say(f"   {name}: AR {ar:.3f}")
    say("4. occlusion analyses and the report")
    evaluations = {name: m.evaluation for name, m in methods.items()}
    diameters = {i: m.diameter for i, m in _infos(data).items()}
    mssd = analysis.mssd_by_visibility(evaluations, diameters)
    inliers = {
        METHOD_NAMES[m]: analysis.inlier_fractions(data, "test", out / "correspondences" / m)
        for m in METHODS
        if (out / "correspondences" / m).is_dir()
    }
    report = write_report(out, data, methods, mssd, inliers, recipe)
    say(f"done: open {report}")
    return DemoResult(out, report, {k: v.scores for k, v in evaluations.items()})


def _infos(data: Path):
    from ncf.bop import BopDataset

    return BopDataset(data).models_info("models_eval")
