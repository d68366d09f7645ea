"""Going on with a stopped run: its training config read back from its folder, and the command
line that continues it."""

from __future__ import annotations

import dataclasses
import shlex
import typing
from pathlib import Path
from typing import Any

from ncf.config import LossConfig, SampleConfig, TrainConfig, ZoomSampleConfig, upgrade_train_dict
from ncf.errors import DataError
from ncf.runs import CONFIG, Run, first_training_change


def train_config_from_dict(content: dict[str, Any], **changes: Any) -> TrainConfig:
    """The inverse of ``dataclasses.asdict`` for a :class:`TrainConfig` (a run's config.json
    ``train``, in this version's layout or an earlier one's: :func:`upgrade_train_dict`), with
    ``changes`` applied; settings of a later version are refused by the dataclass (TypeError),
    missing ones take their defaults."""
    content = {**upgrade_train_dict(content), **changes}
    nested = {"samples": SampleConfig, "zoom_samples": ZoomSampleConfig, "loss": LossConfig}
    hints = typing.get_type_hints(TrainConfig)
    fields = {}
    for name, value in content.items():
        if name in nested and isinstance(value, dict):
            value = nested[name](**value)
        elif isinstance(value, list) and "tuple" in str(hints.get(name)):
            value = tuple(value)
        fields[name] = value
    return TrainConfig(**fields)


def stored_train_config(out: str | Path, **changes: Any) -> TrainConfig:
    """The training config of the run in ``out`` (its config.json), with ``changes``: only
    settings a resumed run may change (``runs.RESUMABLE_CHANGES``), DataError otherwise."""
    run = Run.read(out)
    stored = dict(run.train)
    try:
        cfg = train_config_from_dict(stored, **changes, out=str(out))
    except TypeError as error:
        raise DataError(Path(out) / CONFIG, "train", f"not a training config ({error})") from None
    change = first_training_change(stored, dataclasses.asdict(cfg))
    if change:
        key, old, new = change
        raise DataError(f"--{key.split('.')[0].replace('_', '-')}", None,
                        f"the run was trained with {old!r}, not {new!r}; a resumed run "
                        "keeps it (train into a new --out to change it)")  # fmt: skip
    return cfg


def continue_command(out: str | Path, world: int = 1) -> str:
    """The shell command that continues the run in ``out`` from its last checkpoint, with the
    settings its config.json records (under torchrun with ``world`` processes, as it ran)."""
    tail = ["train", "--resume", "--out", str(out)]
    if world > 1:
        return shlex.join(["torchrun", "--nproc-per-node", str(world), "-m", "ncf", *tail])
    return shlex.join(["ncf", *tail])
