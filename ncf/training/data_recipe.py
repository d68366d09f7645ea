"""What a run trained on, recorded well enough to check it, or to render it again elsewhere.

A :class:`SplitRecipe` names a split of a BOP dataset, holds the SHA-256 digests of its files
(one per part: ``models``, ``models_eval``, ``camera.json`` and each scene folder, so that a
mismatch says where), and, for a split that ``ncf synth`` rendered, the settings it stored in
``synth_config.json``: the same settings and seed give the same files on any number of
workers, so a run carried to a fresh machine (:mod:`ncf.training.snapshot`) renders its data
again and checks the digests before it trains on a single image.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ncf.errors import DataError

SYNTH_CONFIG = "synth_config.json"


@dataclass(frozen=True)
class SplitRecipe:
    """A training or validation split, as a run used it."""

    dataset: str
    """The dataset folder as the run's config names it."""
    split: str
    digests: dict[str, str]
    """{part: SHA-256}: see :func:`split_digests`."""
    synth: dict[str, Any] | None
    """The split's settings in the dataset's synth_config.json (None: not rendered by
    ``ncf synth``, e.g. a real dataset, which cannot be made again)."""

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, content: dict[str, Any]) -> SplitRecipe:
        return cls(str(content["dataset"]), str(content["split"]), dict(content["digests"]),
                   content.get("synth"))  # fmt: skip


def split_digests(dataset: Path, split: str) -> dict[str, str]:
    """SHA-256 of each part of a split that training reads: the ``models`` and ``models_eval``
    folders, ``camera.json`` and, in every scene folder of ``split``, each of its folders
    (``rgb``, ``depth``, ``mask``, ``mask_visib``) and files (each over its files' relative paths
    and bytes, in sorted order): a difference says which kind of file differs where (the pixels
    of the images alone, or the geometry too). DataError when the split is missing."""
    dataset = Path(dataset)
    if not (dataset / split).is_dir():
        raise DataError(dataset / split, None, "split folder not found")
    parts = [dataset / "models", dataset / "models_eval", dataset / "camera.json"]
    for scene in sorted(p for p in (dataset / split).iterdir() if p.is_dir()):
        parts += sorted(scene.iterdir())
    return {p.relative_to(dataset).as_posix(): _digest(p) for p in parts if p.exists()}


def scene_folders(recipe: SplitRecipe) -> list[str]:
    """The split's scene folders the recipe records (``SPLIT/SCENE``)."""
    prefix = f"{recipe.split}/"
    return sorted({"/".join(p.split("/")[:2]) for p in recipe.digests if p.startswith(prefix)})


def _digest(path: Path) -> str:
    sha = hashlib.sha256()
    files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
    for file in files:
        sha.update(file.relative_to(path.parent).as_posix().encode() + b"\0")
        with open(file, "rb") as f:
            while chunk := f.read(1 << 20):
                sha.update(chunk)
        sha.update(b"\0")
    return sha.hexdigest()


def record(dataset: str, split: str) -> SplitRecipe:
    """The recipe of ``split`` of ``dataset`` as it is on disk now."""
    settings = None
    config = Path(dataset) / SYNTH_CONFIG
    if config.is_file():
        try:
            settings = json.loads(config.read_text(encoding="utf-8")).get(split)
        except ValueError:
            raise DataError(config, None, "not JSON") from None
    return SplitRecipe(dataset, split, split_digests(Path(dataset), split), settings)


def check(recipe: SplitRecipe, dataset: Path) -> None:
    """DataError naming the first part of the split in ``dataset`` whose files differ from the
    recipe's (or that one of them lacks): training would go on from other data."""
    found = split_digests(dataset, recipe.split)
    for part in sorted(set(found) | set(recipe.digests)):
        if found.get(part) != recipe.digests.get(part):
            how = "missing" if part not in found else "not in the recorded data"
            if part in found and part in recipe.digests:
                how = "differs from the data the run trained on"
            raise DataError(dataset / part, None, f"{how} (split {recipe.split}): train on the "
                            "run's own data, or start a new run")  # fmt: skip


def regenerate(recipe: SplitRecipe, dataset: Path, models: Path | None, workers: int,
               progress: Callable[[int], None] = lambda done: None) -> None:  # fmt: skip
    """Renders (or completes) the split in ``dataset`` with its recorded ``ncf synth`` settings,
    then :func:`check` s it. ``models``: the folder of source models it was rendered from
    (None: the one its settings name). DataError for a split that ``ncf synth`` did not render
    or whose models are not found."""
    from ncf.synth.job import BUILTIN_MODELS
    from ncf.synth.writer import synthesize

    if recipe.synth is None:
        why = f"split {recipe.split} was not rendered by `ncf synth`, so it cannot be made again"
        raise DataError(dataset / recipe.split, None, f"not found; {why}: copy it there")
    source = models
    if source is None:
        named = recipe.synth.get("models")
        if named is None:
            why = "its synth_config.json entry names no models folder: give --models"
            raise DataError(dataset / SYNTH_CONFIG, recipe.split, why)
        source = None if named == BUILTIN_MODELS else Path(named)
    synthesize(synth_job(dataset, recipe.synth), source, workers=workers, progress=progress)
    check(recipe, dataset)


def synth_job(out: Path, settings: dict[str, Any]):
    """The ``SynthJob`` that a split's synth_config.json entry records (its inverse)."""
    from ncf.synth.config import SynthConfig
    from ncf.synth.job import SynthJob
    from ncf.synth.tabletop import TabletopConfig

    config = {
        key: np.asarray(value, np.float64) if key == "K" else _tuples(value)
        for key, value in settings["config"].items()
    }
    fields = {f.name for f in dataclasses.fields(SynthJob)} - {"out", "config"}
    job = {key: _tuples(value) for key, value in settings.items() if key in fields}
    if job.get("backgrounds") is not None:
        job["backgrounds"] = Path(job["backgrounds"])
    if "tabletop" in job:
        job["tabletop"] = TabletopConfig(**{k: _tuples(v) for k, v in job["tabletop"].items()})
    return SynthJob(out=Path(out), config=SynthConfig(**config), **job)


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value
