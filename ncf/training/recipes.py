"""The named training recipes, as data: each one the :class:`TrainConfig` settings it fixes (the
data — dataset, split, objects, validation split — and the run folder are the caller's).

``ncf train --recipe NAME`` starts from one, and every option given on the command line changes
it; ``ncf train --recipe list`` prints the names with what each is for. The demo trains its
shipped runs with them (:func:`ncf.app.demo_training.training_configs`), and the experiments
name them instead of spelling their settings out. Why each setting: docs/recipe.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ncf.config import LossConfig, TrainConfig, ZoomSampleConfig
from ncf.errors import DataError


@dataclass(frozen=True)
class Recipe:
    """A named set of training settings."""

    purpose: str
    """One line: what the recipe trains (``ncf train --recipe list`` prints it)."""
    settings: dict[str, Any]
    """{TrainConfig field: value}; nested configs as the whole config."""

    def config(self, **fields: Any) -> TrainConfig:
        """The TrainConfig of this recipe with ``fields`` (the data and the run folder, and any
        change) on top of its settings."""
        return TrainConfig(**{**self.settings, **fields})


DEMO_POSE: dict[str, Any] = dict(
    preset="zoom", steps=20_000, batch_size=16, lr=1e-3, optimizer="adam", schedule="cosine",
    warmup_steps=500, precision="auto", roll_deg=180.0, jitter_scale=0.25, val_every=1250,
    val_examples=48, val_poses=48, checkpoint_every=625, log_every=50,
)  # fmt: skip
"""The demo's pose budget, alike for NCF, BL-full and BL-visib (zoom mode, 320k views)."""
THIN: dict[str, Any] = dict(preset="zoom-96-large", zoom_samples=ZoomSampleConfig(along_rays=4_000))
"""A thin object's changes (the ruler): query points also on the camera rays through its
surface, a 96 px zoom and the larger network (docs/recipe.md)."""
HEAD: dict[str, Any] = dict(loss=LossConfig(near_weight=0.1))
"""NCF's near-surface head, λ_n = 0.1."""

RECIPES: dict[str, Recipe] = {
    "demo-ncf": Recipe("the demo's NCF runs (pebble, box, can): the pose budget and the "
                       "near-surface head", {**DEMO_POSE, **HEAD}),
    "demo-ncf-thin": Recipe("the demo's NCF run of a thin object (the ruler; its shipped run "
                            "is training seed 1)", {**DEMO_POSE, **THIN, **HEAD, "seed": 1}),
    "demo-pose": Recipe("the demo's pose budget for any --method (its BL-full and BL-visib "
                        "runs; NCF without the head)", DEMO_POSE),
    "demo-pose-thin": Recipe("demo-pose for a thin object (the ruler's BL-full and BL-visib)",
                             {**DEMO_POSE, **THIN}),
    "demo-detector": Recipe("the demo's detector of all its objects", dict(
        preset="detector", method="detector", steps=8_000, batch_size=16, lr=1e-3,
        optimizer="adam", schedule="cosine", warmup_steps=300, precision="auto", val_every=500,
        val_examples=64, checkpoint_every=250, log_every=50)),
    "zoom-lever": Recipe("the levers' base (experiments/levers.sh): zoom mode, Adam at a "
                         "constant 1e-3, any roll; --steps, --batch-size and intervals given",
                         dict(preset="zoom", optimizer="adam", lr=1e-3, precision="auto",
                              roll_deg=180.0, val_examples=48, val_poses=48, log_every=50)),
}  # fmt: skip


def recipe(name: str) -> Recipe:
    """The recipe ``name``; DataError naming ``--recipe`` and the known names otherwise."""
    if name not in RECIPES:
        raise DataError("--recipe", None, f"unknown recipe {name!r}; choose from "
                        f"{', '.join(RECIPES)} (`ncf train --recipe list`)")  # fmt: skip
    return RECIPES[name]


def describe() -> str:
    """The recipes, one a line: the name and what it trains."""
    width = max(map(len, RECIPES))
    return "\n".join(f"{name:{width}s}  {r.purpose}" for name, r in RECIPES.items())


def with_changes(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    """``base`` settings with ``changes``; a change of a nested config (a dict of its fields)
    changes only those fields of the base's."""
    out = dict(base)
    defaults = TrainConfig(dataset="", split="", obj_ids=(), out="")
    for name, value in changes.items():
        if isinstance(value, dict):
            value = dataclasses.replace(out.get(name, getattr(defaults, name)), **value)
        out[name] = value
    return out
