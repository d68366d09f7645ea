"""What resuming a run may change and keep: the training settings a resumed run may change,
the first one it may not, and the test-time defaults it keeps."""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from safetensors import safe_open

from ncf.config import ModelConfig, TrainConfig, upgrade_train_dict
from ncf.errors import DataError
from ncf.runs.folder import CONFIG, STATE, TEST_DEFAULTS, Run

RESUMABLE_CHANGES = frozenset({
    "out", "dataset", "steps", "epochs", "device", "precision", "workers", "val_split",
    "val_every", "val_examples", "val_poses", "checkpoint_every", "log_every",
})  # fmt: skip
"""Training settings a resumed run may change: where its files are, how long it trains, the
machine it runs on and how it reports. Any other change would go on from weights trained under
other settings as if they were this run's."""


def kept_test_defaults(model: ModelConfig, path: str | Path) -> ModelConfig:
    """``model`` with the test-time defaults (:data:`TEST_DEFAULTS`) of the run already in
    ``path``, if there is one, so that resuming its training keeps what
    :meth:`Run.with_test_defaults` stored."""
    if model.zoom is None or not (Path(path) / CONFIG).is_file():
        return model
    stored = Run.read(path).model.zoom
    if stored is None:
        return model
    kept = {name: getattr(stored, name) for name in TEST_DEFAULTS}
    return replace(model, zoom=replace(model.zoom, **kept))


def checkpoint_step(path: str | Path) -> int | None:
    """The step of the training state in run folder ``path``, None without a readable one
    (resuming reports why)."""
    try:
        with safe_open(str(Path(path) / STATE), "pt") as f:
            return int(f.get_tensor("step"))
    except Exception:  # a missing or foreign file
        return None


def _filled(stored: Any, default: Any) -> Any:
    """``stored`` with the settings it lacks (at any depth) taken from ``default``; settings
    ``default`` does not know (a later version's) are dropped."""
    if not (isinstance(stored, dict) and isinstance(default, dict)):
        return stored
    return {key: _filled(stored.get(key, value), value) for key, value in default.items()}


def first_training_change(stored: dict[str, Any], asked: dict[str, Any]
                          ) -> tuple[str, Any, Any] | None:  # fmt: skip
    """(dotted key, stored value, asked value) of the first training setting (in key order) that
    ``asked`` (a ``TrainConfig`` as a dict) changes in ``stored`` (a run's config.json ``train``),
    beyond :data:`RESUMABLE_CHANGES`; None if none. A setting ``stored`` lacks (a run of an
    earlier version of ncf) counts as its default, the behaviour that version had; one only
    ``stored`` has (a later version's) is not compared."""
    asked = json.loads(json.dumps(asked))  # tuples → lists, as stored
    stored = upgrade_train_dict(stored)
    defaults = json.loads(json.dumps(asdict(TrainConfig(dataset="", split="", obj_ids=(), out=""))))
    stored = _filled(stored, defaults)

    def first_change(old: Any, new: Any, key: str) -> tuple[str, Any, Any] | None:
        if isinstance(old, dict) and isinstance(new, dict):
            for name in sorted(old.keys() & new.keys()):
                change = first_change(old[name], new[name], f"{key}.{name}")
                if change:
                    return change
            return None
        return None if old == new else (key, old, new)

    for name in sorted((stored.keys() & asked.keys()) - RESUMABLE_CHANGES):
        change = first_change(stored[name], asked[name], name)
        if change:
            return change
    return None


def check_resume(path: str | Path, train: dict[str, Any]) -> None:
    """DataError naming the first setting of RUN/config.json's training config that ``train``
    (a ``TrainConfig`` as a dict) changes (:func:`first_training_change`); a folder without a
    training state (a new run) has nothing to check."""
    if not (Path(path) / STATE).is_file():
        return
    change = first_training_change(Run.read(path).train, train)
    if change:
        key, old, new = change
        raise DataError(Path(path) / CONFIG, f"train.{key}",
                        f"the run was trained with {old!r}, this call asks for {new!r}: "
                        "resume with the run's settings or train into a new --out")  # fmt: skip
