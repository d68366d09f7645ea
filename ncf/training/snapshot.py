"""A portable snapshot of a run: one safetensors file that continues it on another machine.

``ncf snapshot RUN FILE`` writes, from the run's last checkpoint:

- tensors: the :class:`~ncf.runs.state.TrainingState` (the model's weights, the optimizer's
  moments, the random generators, the step and the seconds trained), in float32 as trained, so
  that the run goes on bit for bit;
- metadata (text): the run's config.json, its log.csv and val.csv, and the
  :class:`~ncf.training.data_recipe.SplitRecipe` of its training and validation splits (the
  digests of their files and, for rendered splits, the ``ncf synth`` settings that make them
  again).

No copy of the data and none of the models: the data is rendered again from its recipe where it
is missing, and the run's models come with it (the dataset's ``models`` folder). So the file
is the size of the training state: the weights and two moments per weight for Adam (about
12 bytes per parameter: 3.7 MB for the LM-O eight-object ``zoom`` network).

A larger network (``zoom-lite0``: 3.1 M parameters, 37 MB so) keeps its optimizer's moments in
bfloat16 (``moments="auto"``: whenever the float32 state would pass :data:`COMPACT_ABOVE_BYTES`;
8 bytes per parameter, 25 MB for ``zoom-lite0``). The weights stay float32, so only the
moments' rounding (2⁻⁹ relative) separates the continued run from the run never carried; the
first Adam steps after the carry see it, and it fades as the moments are updated
(tests/training/test_long_runs.py bounds it).

``ncf train --from-snapshot FILE --out DIR`` (:func:`restore`) checks (or renders) the data,
writes the run folder and trains on from the snapshot's step.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ncf.bop.files import atomic_path, write_text
from ncf.errors import DataError
from ncf.runs import CONFIG, STATE, Run, first_training_change, rows_up_to
from ncf.runs.state import TrainingState
from ncf.training import data_recipe
from ncf.training.data_recipe import SplitRecipe

FORMAT = "ncf-snapshot-1"
LOGS = ("log.csv", "val.csv")
MOMENTS = ("auto", "float32", "bfloat16")
COMPACT_ABOVE_BYTES = 8_000_000
"""With ``moments="auto"``, a training state above this size in float32 keeps its optimizer's
moments in bfloat16."""


@dataclass
class Snapshot:
    """A snapshot as read back."""

    state: TrainingState
    config: dict[str, Any]
    """The run's config.json."""
    logs: dict[str, str]
    """{log.csv / val.csv: its text} ('' when the run had none)."""
    train_data: SplitRecipe
    val_data: SplitRecipe | None

    @property
    def target_steps(self) -> int:
        return int(self.config["train"]["steps"])


def write_snapshot(run_dir: str | Path, file: str | Path, moments: str = "auto") -> Snapshot:
    """Writes the snapshot of the run in ``run_dir`` at its last checkpoint to ``file``
    (atomically); returns what it holds. The log rows past the checkpoint (a run killed
    between two checkpoints) are left out: the continued run logs them again. ``moments``:
    the optimizer moments' precision, float32, bfloat16 or auto (see the module docstring)."""
    if moments not in MOMENTS:
        raise DataError("--moments", None, f"{moments!r}: choose from {', '.join(MOMENTS)}")
    run = Run.read(run_dir)
    if not run.has_checkpoint():
        raise DataError(run.path / STATE, None, "not found: the run has no checkpoint yet")
    state = run.load_state()
    content = json.loads((run.path / CONFIG).read_text(encoding="utf-8"))
    logs = {name: rows_up_to(_text(run.path / name), state.step) for name in LOGS}
    train = run.train
    train_data = data_recipe.record(train["dataset"], train["split"])
    val_data = None
    if train.get("val_split") is not None:
        val_data = data_recipe.record(train["dataset"], train["val_split"])
    snapshot = Snapshot(state, content, logs, train_data, val_data)
    metadata = {
        "format": FORMAT,
        "step": str(state.step),
        "config": json.dumps(content, sort_keys=True),
        "data": json.dumps({"train": train_data.to_json(),
                            "val": None if val_data is None else val_data.to_json()}),
        **logs,
    }  # fmt: skip
    stored = state
    full_bytes = sum(v.numel() * v.element_size() for v in state.tensors().values())
    if moments == "bfloat16" or (moments == "auto" and full_bytes > COMPACT_ABOVE_BYTES):
        stored = dataclasses.replace(state, optimizer={
            index: {name: _in_bfloat16(value) for name, value in entries.items()}
            for index, entries in state.optimizer.items()
        })  # fmt: skip
    with atomic_path(Path(file)) as tmp:
        save_file(stored.tensors(), str(tmp), metadata=metadata)
    return snapshot


def _in_bfloat16(value: torch.Tensor) -> torch.Tensor:
    """An optimizer's moment in bfloat16; its step count (a scalar) as it is."""
    return value.to(torch.bfloat16) if value.dtype.is_floating_point and value.dim() > 0 else value


def due(run_dir: str | Path, file: str | Path, every_hours: float) -> float | None:
    """None when ``file`` should be (re)written now; else the hours of training it is behind
    the run in ``run_dir`` — when it is a snapshot of the same run (the same training settings
    but those a resumed run may change) less than ``every_hours`` of training behind."""
    file = Path(file)
    if every_hours <= 0 or not file.is_file():
        return None
    try:
        old = read_snapshot(file)
    except DataError:
        return None
    run = Run.read(run_dir)
    same = first_training_change(old.config["train"], run.train) is None
    behind = (run.load_state().seconds - old.state.seconds) / 3600.0
    return behind if same and 0 <= behind < every_hours else None


def read_snapshot(file: str | Path) -> Snapshot:
    """The snapshot in ``file``; DataError naming the file when it is not one."""
    file = Path(file)
    if not file.is_file():
        raise DataError(file, None, "not found")
    try:
        with safe_open(str(file), "pt") as f:
            metadata = f.metadata() or {}
        tensors = load_file(str(file))
    except Exception as error:  # safetensors raises its own types for foreign files
        raise DataError(file, None, f"not a safetensors file ({error})") from None
    if metadata.get("format") != FORMAT:
        why = f"{metadata.get('format')!r}, expected {FORMAT!r} (`ncf snapshot` writes it)"
        raise DataError(file, "format", why)
    field = "config"
    try:
        config = json.loads(metadata["config"])
        field = "data"
        data = json.loads(metadata["data"])
        train_data = SplitRecipe.from_json(data["train"])
        val_data = None if data["val"] is None else SplitRecipe.from_json(data["val"])
    except (KeyError, TypeError, ValueError) as error:
        raise DataError(file, field, f"not a snapshot's ({error!r})") from None
    # moments kept in bfloat16 train on in float32, as the optimizer holds them
    tensors = {k: v.float() if v.dtype == torch.bfloat16 else v for k, v in tensors.items()}
    state = TrainingState.from_tensors(tensors, file)
    return Snapshot(state, config, {n: metadata.get(n, "") for n in LOGS}, train_data, val_data)


def restore(snapshot: Snapshot, out: str | Path, dataset: str | None = None,
            models: Path | None = None, workers: int = 1,
            say: Callable[[str], None] = lambda line: None,
            progress: Callable[[str, int, int], None] = lambda what, done, total: None,
            ) -> dict[str, Any]:  # fmt: skip
    """Makes ``out`` the run folder of ``snapshot`` at its step, on the same data: the training
    (and validation) split of ``dataset`` (default: the one the run names) is checked against
    the recorded digests, or rendered first where it is missing (``models``: the source models
    folder; default: the recorded one; ``workers`` rendering processes). Nothing is written to
    ``out`` before the data has passed. Returns the run's training config (a dict) with ``out``
    and ``dataset`` as they now are: ``ncf train --resume`` goes on from there."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise DataError(out, None, "exists and is not empty: give a new --out (a run there "
                        "goes on with `ncf train --resume --out`)")  # fmt: skip
    folder = Path(dataset if dataset is not None else snapshot.train_data.dataset)
    recipes = [snapshot.train_data]
    if snapshot.val_data is not None and snapshot.val_data.split != snapshot.train_data.split:
        recipes.append(snapshot.val_data)
    for recipe in recipes:
        if _split_present(folder, recipe):
            say(f"checking {folder / recipe.split} against the snapshot's digests")
            data_recipe.check(recipe, folder)
        else:
            say(f"{folder / recipe.split} not found: rendering it from its recorded recipe")
            images = int((recipe.synth or {}).get("num_images", 0))
            data_recipe.regenerate(recipe, folder, models, workers,
                                   lambda done, r=recipe, n=images: progress(r.split, done, n))
    content = json.loads(json.dumps(snapshot.config))
    content["train"] |= {"out": str(out), "dataset": str(folder)}
    staging = out.with_name(out.name + ".restoring")
    shutil.rmtree(staging, ignore_errors=True)  # a restore killed before it finished
    staging.mkdir(parents=True)
    write_text(staging / CONFIG, json.dumps(content, indent=1, sort_keys=True))
    for name, text in snapshot.logs.items():
        if text:
            write_text(staging / name, text)
    Run.read(staging).save_checkpoint(snapshot.state)
    if out.is_dir():
        out.rmdir()  # empty (checked above): the staged folder takes its place
    os.replace(staging, out)
    return content["train"]


def _split_present(folder: Path, recipe: SplitRecipe) -> bool:
    """Whether the split has all the parts its recipe records (a split only begun is rendered
    on, as ``ncf synth`` resumes)."""
    split = folder / recipe.split
    scenes = data_recipe.scene_folders(recipe)
    complete = all((folder / p / "scene_gt_info.json").is_file() for p in scenes)
    return split.is_dir() and complete and (folder / "models").is_dir()


def _text(path: Path) -> str:
    return path.read_text(encoding="utf-8") if path.is_file() else ""
