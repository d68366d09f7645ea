"""What one ``ncf synth`` run writes (:class:`SynthJob`), and the settings that a split records
in ``synth_config.json`` so that resuming or extending it never mixes settings."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ncf.bop.files import write_text
from ncf.config.bounds import POSITIVE, bounded
from ncf.errors import DataError
from ncf.synth.config import SynthConfig
from ncf.synth.tabletop import TabletopConfig


@dataclass(frozen=True)
class SynthJob:
    """What ``ncf synth`` writes. ``obj_ids`` are the targets (None = every model); the other
    models appear as annotated distractors."""

    out: Path
    """Dataset folder to write (or resume, or extend)."""
    split: str
    """Split folder name, e.g. train_synth or test."""
    num_images: int = dataclasses.field(metadata={"bounds": POSITIVE})
    """Images in the split."""
    config: SynthConfig = dataclasses.field(default_factory=SynthConfig)
    obj_ids: tuple[int, ...] | None = None
    """Target obj_ids (default: every model)."""
    seed: int = 0
    """The same seed gives the same files, with any number of workers."""
    scene_size: int = bounded(1000, POSITIVE)
    """Images per scene folder."""
    rgb_format: Literal["jpg", "png"] = "jpg"
    depth_scale: float = bounded(0.1, POSITIVE)
    """mm per stored depth unit."""
    backgrounds: Path | None = None
    """Folder of photos for background crops (default: scikit-image's sample photos)."""
    composition: Literal["scatter", "tabletop"] = "scatter"
    """How a scene is built: objects scattered in the frustum before a background or on a
    table (scatter), or set down in clutter on a table like BOP's real test scenes (tabletop,
    docs/usage.md, "The tabletop composition")."""
    tabletop: TabletopConfig = dataclasses.field(default_factory=TabletopConfig)

    def settings(self) -> dict:
        """The JSON-able settings a resumed run must match."""
        cfg = dataclasses.asdict(self.config)
        cfg["K"] = np.asarray(cfg["K"]).tolist()
        out = {
            "split": self.split, "num_images": self.num_images, "obj_ids": self.obj_ids,
            "seed": self.seed, "scene_size": self.scene_size, "rgb_format": self.rgb_format,
            "depth_scale": self.depth_scale, "config": cfg,
            "backgrounds": None if self.backgrounds is None else str(self.backgrounds),
        }  # fmt: skip
        if self.composition != "scatter":  # splits of earlier versions keep their settings
            out["composition"] = self.composition
            out["tabletop"] = dataclasses.asdict(self.tabletop)
        return out


BUILTIN_MODELS = "builtin"
"""synth_config.json's ``models`` of a split rendered from the built-in objects."""


def check_settings(out: Path, job: SynthJob, models: str) -> None:
    """Stores the split's settings and its models' source (``models``: the folder as given,
    or :data:`BUILTIN_MODELS`) in synth_config.json, after checking that a split already
    there was started with the same settings. The source is the first one recorded (the same
    folder may be named otherwise from elsewhere); a split of an earlier version, which did not
    record it, gets it now."""
    path = out / "synth_config.json"
    settings = {**job.settings(), "models": models}
    # Round trip through JSON so that tuples and lists compare equal.
    settings = json.loads(json.dumps(settings))
    if path.is_file():
        try:
            stored = json.loads(path.read_text())
        except json.JSONDecodeError:
            stored = None
        before = (stored or {}).get(job.split, settings)
        differ = [key for key in _differences(before, settings) if key != "models"]
        settings["models"] = before.get("models", models)
        if differ == ["num_images"] and settings["num_images"] > before["num_images"]:
            differ = []  # more images of the same settings: the split is extended
        if differ:
            shown = "; ".join(f"{key}: {_at(before, key)} before, {_at(settings, key)} now"
                              for key in differ[:3])  # fmt: skip
            raise DataError(
                path, job.split, f"this split was started with other settings ({shown}); use "
                "the same options to resume or extend it, or another --out / --split",
            )  # fmt: skip
        merged = {**(stored or {}), job.split: settings}
    else:
        merged = {job.split: settings}
    write_text(path, json.dumps(merged, indent=1, sort_keys=True))


def _differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """The dotted keys whose values differ between two settings dicts."""
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differences(x, y, f"{prefix}{key}.")
        elif x != y:
            out.append(prefix + key)
    return out


def _at(settings: dict, dotted: str):
    for part in dotted.split("."):
        settings = settings.get(part) if isinstance(settings, dict) else None
    return settings
