"""The demo's data and models: :class:`DemoRecipe` (what the shipped weights in ``ncf/weights``
were trained on, and with which of :data:`ncf.training.recipes.RECIPES`), the training of its
runs (:func:`train_models`, what ``experiments/train_demo_weights.py`` runs) and the runs found
in a folder."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ncf.config import TrainConfig
from ncf.runs import Run, is_run_folder
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.writer import synthesize
from ncf.training.recipes import recipe as named_recipe

WEIGHTS = Path(__file__).resolve().parent.parent / "weights"
METHODS = ("ncf", "bl-full", "bl-visib")
OBJECTS = (1, 2, 3, 4)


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
    pose_objects: tuple[int, ...] = OBJECTS
    """One run per pose method and object (``<object>_<method>``, e.g. ``pebble_ncf``): measured
    on this CPU, one network for four objects needs about four times the views of one object and
    sees fewer views per second, so per-object runs reach a useful pose sooner
    (docs/training.md). ``ncf/weights`` holds the runs trained so far."""
    thin_objects: tuple[int, ...] = (4,)
    """The objects trained with the thin object's recipes (the ruler: ``demo-ncf-thin``,
    ``demo-pose-thin``); the others with ``demo-ncf`` (NCF) and ``demo-pose`` (the baselines)."""
    ray_bands: tuple[tuple[int, float], ...] = ((4, 2.0),)
    """(obj_id, B): the test-time ray band stored with the object's NCF run once it is trained
    (:meth:`ncf.runs.Run.with_test_defaults`; chosen on a tuning draw, docs/training.md §4)."""
    detector_recipe: str = "demo-detector"

    def synth_config(self) -> SynthConfig:
        return SynthConfig(
            width=self.width,
            height=self.height,
            depth_range=self.depth_range,
            azimuth_range=self.azimuth_range,
            elevation_range=self.elevation_range,
        )

    def pose_recipe(self, method: str, obj_id: int) -> str:
        """The name of the recipe that trains ``method``'s run of ``obj_id``."""
        kind = "ncf" if method == "ncf" else "pose"
        return f"demo-{kind}{'-thin' if obj_id in self.thin_objects else ''}"

    def ray_band(self, obj_id: int) -> float:
        """The test-time ray band of ``obj_id``'s NCF run (0: none)."""
        return dict(self.ray_bands).get(obj_id, 0.0)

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
        for method in METHODS:
            name = run_name(method, obj_id)
            configs[name] = named_recipe(recipe.pose_recipe(method, obj_id)).config(
                method=method, obj_ids=(obj_id,), out=str(runs / name), **common)
    configs["detector"] = named_recipe(recipe.detector_recipe).config(
        obj_ids=OBJECTS, out=str(runs / "detector"), **common)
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
                Run.read(cfg.out).with_test_defaults(ray_band=recipe.ray_band(cfg.obj_ids[0]))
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
    near = sorted({run.train.get("loss", {}).get("near_weight", 0.0) for run in runs})
    settings["near_weight"] = " / ".join(f"{w:g}" for w in near) if any(near) else ""
    bands = [(run.model.zoom.ray_band, run.obj_ids) for run in runs
             if run.model.zoom is not None and run.model.zoom.ray_band > 0]  # fmt: skip
    settings["ray_band"] = ", ".join(
        f"{band:g} (object{'s' if len(ids) > 1 else ''} {', '.join(map(str, ids))})"
        for band, ids in sorted(bands)
    )
    return settings
