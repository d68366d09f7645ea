"""The run folder itself: :class:`Run` reads and writes config.json, the weights, the
training state and the objects folder (the layout is in :mod:`ncf.runs`)."""

from __future__ import annotations

import functools
import hashlib
import json
import os
import shutil
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from ncf.bop import ModelInfo, load_models_info, model_filename, save_models_info
from ncf.bop.files import atomic_path, write_text
from ncf.bop.ply import read_ply
from ncf.config import ModelConfig, ZoomConfig, model_config_from_dict, upgrade_train_dict
from ncf.config.bounds import bounds_of
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh
from ncf.runs.records import append_csv, rows_up_to
from ncf.runs.state import TrainingState

CONFIG, WEIGHTS, STATE = "config.json", "weights.safetensors", "state.safetensors"
OBJECTS = "objects"
SHIPPED_MODELS = Path(__file__).resolve().parents[1] / "weights" / OBJECTS
"""The models folder that the runs shipped in the package share."""
FORMAT = 2
"""config.json's ``format``; runs of earlier versions are refused with a clear message."""


def vertices_digest(mesh: Mesh) -> str:
    """A short hash of a model's vertices (float32, mm): the same model in another dataset has
    the same digest."""
    return hashlib.sha256(np.ascontiguousarray(mesh.vertices, np.float32).tobytes()).hexdigest()[
        :16
    ]


@dataclass(frozen=True)
class RunObject:
    """What inference needs of one of a run's objects (mm).

    Attributes:
        obj_id: the object's id in the training dataset.
        coord_centre, coord_half: (3,) the network predicts (y − centre) / half.
        depth_range: (near, far) the camera-Z range of the object in the training images,
            widened by its radius: the default query range of full-image inference.
        digest: :func:`vertices_digest` of the training model.
        box_ratio: the median, over the training instances, of the bounding sphere's projected
            radius over half the diagonal of the GT box (bbox_obj): a box's diagonal then gives
            the object's distance (zoom mode).
    """

    obj_id: int
    coord_centre: tuple[float, float, float]
    coord_half: tuple[float, float, float]
    depth_range: tuple[float, float]
    digest: str
    box_ratio: float


@dataclass(frozen=True)
class Run:
    """A run folder, read (:meth:`read`) or about to be written (:meth:`create`)."""

    path: Path
    method: str
    model: ModelConfig
    train: dict[str, Any]
    """The resolved training config (``TrainConfig`` as a dict)."""
    objects: dict[int, RunObject]
    models: str = OBJECTS
    """The run's BOP models folder, relative to the run folder: its own ``objects`` or, after
    :meth:`share_models`, one shared with runs beside it (e.g. ``../objects``)."""

    # -- reading ------------------------------------------------------------------------------

    @classmethod
    def read(cls, path: str | Path) -> Run:
        """Reads RUN/config.json; DataError naming the file and field when it is not a run."""
        path = Path(path)
        config = path / CONFIG
        if not config.is_file():
            raise DataError(config, None, "not found (is this a run folder of `ncf train`?)")
        try:
            content = json.loads(config.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as error:
            raise DataError(config, None, f"not JSON ({error})") from None
        if not isinstance(content, dict):
            raise DataError(config, None, "not a run config (expected a JSON object)")
        if content.get("format") != FORMAT:
            why = f"format {content.get('format')!r}, this version reads {FORMAT}: retrain"
            raise DataError(config, "format", why)
        field = "model"
        try:
            model = model_config_from_dict(content["model"])
            field = "objects"
            objects = {
                int(key): RunObject(
                    obj_id=int(key),
                    coord_centre=_triple(value["coord_centre"]),
                    coord_half=_triple(value["coord_half"]),
                    depth_range=_pair(value["depth_range"]),
                    digest=str(value["digest"]),
                    box_ratio=float(value["box_ratio"]),
                )
                for key, value in content["objects"].items()
            }
            field = "method"
            method, train = str(content["method"]), upgrade_train_dict(content["train"])
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise DataError(config, field, f"not a run config ({error!r})") from None
        if not objects:
            raise DataError(config, "objects", "empty")
        models = content.get("models", OBJECTS)
        if not isinstance(models, str) or not models or Path(models).is_absolute():
            raise DataError(config, "models", f"{models!r} is not a path relative to the run")
        return cls(path, method, model, train, objects, models)

    @property
    def obj_ids(self) -> tuple[int, ...]:
        return tuple(sorted(self.objects))

    @functools.cached_property
    def models_folder(self) -> Path:
        """The folder ``models`` names; for a run that shares one (a shipped run) copied to
        where that folder is not, the shipped runs' own (:data:`SHIPPED_MODELS`) when it holds
        the run's models (the same vertices digests)."""
        named = self.path / self.models
        if self.models == OBJECTS or (named / "models_info.json").is_file():
            return named
        if self._models_in(SHIPPED_MODELS):
            return SHIPPED_MODELS
        return named

    def with_models_from(self, folder: str | Path | None) -> Run:
        """The run, its models taken from ``folder`` (a BOP models folder, e.g. a dataset's
        ``models``) where its own models folder is absent: a run shipped without the meshes
        it was trained on (the shipped LM-O runs), whose meshes are the user's dataset's. The
        folder must hold every model of the run with the same vertices (digests); DataError
        otherwise. A run with its own models, or without ``folder``, is returned as it is
        (asking it for a model then says where to find them)."""
        if folder is None or self._has_models():
            return self
        folder = Path(folder)
        if not self._models_in(folder):
            raise DataError(self.path / CONFIG, "models", f"{folder} does not hold this run's "
                            f"models (obj_ids {', '.join(map(str, self.obj_ids))} with the "
                            "vertices it was trained on): give the models of its training "
                            "data")  # fmt: skip
        return replace(self, models=str(folder.resolve()))

    def _has_models(self) -> bool:
        return (self.models_folder / "models_info.json").is_file()

    def _require_models(self) -> None:
        """DataError naming what to give when the run's models folder is absent."""
        if not self._has_models():
            raise DataError(self.path / CONFIG, "models", f"{self.models_folder} not found: "
                            "this run was shipped without the meshes it was trained on; give "
                            "--dataset (its models folder) or --models FOLDER")  # fmt: skip

    def _models_in(self, folder: Path) -> bool:
        """Whether ``folder`` holds every model of the run, by their vertices digests."""
        if not (folder / "models_info.json").is_file():
            return False
        paths = {obj_id: folder / model_filename(obj_id) for obj_id in self.objects}
        return all(
            path.is_file() and vertices_digest(read_ply(path)) == self.objects[obj_id].digest
            for obj_id, path in paths.items()
        )

    def models_info(self) -> dict[int, ModelInfo]:
        """The run's objects' models_info (diameter, bounding box, symmetries)."""
        self._require_models()
        infos = load_models_info(self.models_folder / "models_info.json")
        missing = sorted(set(self.objects) - set(infos))
        if missing:
            raise DataError(self.models_folder / "models_info.json", None,
                            f"no entry for obj_id {missing[0]} of the run")  # fmt: skip
        return {obj_id: infos[obj_id] for obj_id in self.obj_ids}

    def model_path(self, obj_id: int) -> Path:
        return self.models_folder / model_filename(obj_id)

    def load_model(self, obj_id: int) -> Mesh:
        """The training model of ``obj_id`` (a copy in the run's models folder)."""
        if obj_id not in self.objects:
            raise DataError(self.path / CONFIG, "objects", f"no obj_id {obj_id} in this run")
        self._require_models()
        return read_ply(self.model_path(obj_id))

    def weights(self) -> dict[str, torch.Tensor]:
        """The model's tensors from weights.safetensors (nothing is unpickled)."""
        return _load_safetensors(self.path / WEIGHTS, "weights")

    def trained_steps(self) -> int | None:
        """The step the weights were saved at (their metadata), None if unknown."""
        try:
            with safe_open(str(self.path / WEIGHTS), "pt") as f:
                step = (f.metadata() or {}).get("step")
        except Exception:  # a missing or foreign file: weights() reports it
            return None
        return int(step) if step is not None and str(step).isdigit() else None

    # -- writing ------------------------------------------------------------------------------

    @classmethod
    def create(
        cls, path: str | Path, method: str, model: ModelConfig, train: dict[str, Any],
        objects: dict[int, RunObject], infos: dict[int, ModelInfo],
        model_files: dict[int, Path],
    ) -> Run:  # fmt: skip
        """Writes config.json and the objects folder (models copied, with a texture file next
        to a model when it has one) and returns the run."""
        path = Path(path)
        run = cls(path, method, model, train, objects)
        folder = path / OBJECTS
        folder.mkdir(parents=True, exist_ok=True)
        for obj_id, source in model_files.items():
            with atomic_path(folder / model_filename(obj_id)) as tmp:
                shutil.copyfile(source, tmp)
            texture = read_ply(source).texture_file
            if texture is not None and texture.is_file():
                with atomic_path(folder / texture.name) as tmp:
                    shutil.copyfile(texture, tmp)
        save_models_info(folder / "models_info.json", infos)
        run.write_config()
        return run

    def write_config(self) -> None:
        content = {
            "format": FORMAT,
            "method": self.method,
            "model": asdict(self.model),
            "train": self.train,
            "objects": {str(k): asdict(v) for k, v in sorted(self.objects.items())},
        }
        if self.models != OBJECTS:
            content["models"] = self.models
        write_text(self.path / CONFIG, json.dumps(content, indent=1, sort_keys=True))

    def with_test_defaults(self, **changes: float | int) -> Run:
        """The run with other test-time defaults of its zoom (:data:`TEST_DEFAULTS`: a
        setting chosen after training, on a tuning split), written to config.json; returns
        the run as it now reads. ValueError as :meth:`with_test_time`."""
        changed = self.with_test_time(**changes)
        changed.write_config()
        return changed

    def with_test_time(self, **changes: float | int) -> Run:
        """The run with other test-time settings of its zoom (:data:`TEST_DEFAULTS`), in
        memory only (one estimate's). ValueError for a full-image run, a field that is not a
        test-time setting, a value out of the field's bounds, or the ray band on a run that is
        not NCF's."""
        if self.model.zoom is None:
            raise ValueError(f"{self.path}: a full-image run has no zoom defaults")
        unknown = sorted(set(changes) - TEST_DEFAULTS)
        if unknown:
            raise ValueError(f"{unknown[0]} is not a test-time default; choose from "
                             f"{', '.join(sorted(TEST_DEFAULTS))}")  # fmt: skip
        if "ray_band" in changes and self.method != "ncf":
            raise ValueError(f"{self.path}: the ray band is NCF's, this is a {self.method} run")
        for name, value in changes.items():
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            problem = bounds_of(ZoomConfig, name).problem(value) if number else "must be a number"
            if problem:
                raise ValueError(f"{name} {problem}" if number else f"{name} {problem}, "
                                 f"got {value!r}")  # fmt: skip
        zoom = replace(self.model.zoom, **changes)
        return replace(self, model=replace(self.model, zoom=zoom))

    def share_models(self, folder: str | Path) -> Run:
        """Moves the run's models (each file of its models folder, models_info.json's entries
        merged) into the BOP models folder ``folder``, which runs beside it may share, and
        points config.json there; returns the run as it now reads. A file or models_info
        entry ``folder`` already holds must be identical (DataError naming it otherwise), so
        runs trained on different versions of a model never share one. Nothing is changed
        before every check has passed."""
        folder, own = Path(folder), self.models_folder
        if folder.resolve() == own.resolve():
            return self
        infos = load_models_info(own / "models_info.json")
        shared_info = folder / "models_info.json"
        shared = load_models_info(shared_info) if shared_info.is_file() else {}
        for obj_id, info in infos.items():
            if obj_id in shared and shared[obj_id].to_json() != info.to_json():
                raise DataError(shared_info, f'"{obj_id}"', f"differs from {own}'s entry")
        files = sorted(p for p in own.iterdir() if p.is_file() and p.name != "models_info.json")
        for file in files:
            there = folder / file.name
            if there.exists() and there.read_bytes() != file.read_bytes():
                raise DataError(there, None, f"differs from {file}: not the run's model")
        folder.mkdir(parents=True, exist_ok=True)
        for file in files:
            if not (folder / file.name).exists():
                with atomic_path(folder / file.name) as tmp:
                    shutil.copyfile(file, tmp)
        save_models_info(shared_info, shared | infos)
        moved = replace(self, models=Path(os.path.relpath(folder, self.path)).as_posix())
        moved.write_config()
        if own.resolve() == (self.path / OBJECTS).resolve():
            shutil.rmtree(own)
        return moved

    def save_checkpoint(self, state: TrainingState) -> None:
        """state.safetensors (:class:`TrainingState`: all that resuming needs, in one atomic
        file, so a kill between two writes cannot mix steps), then weights.safetensors (the
        model alone, for inference), each atomically."""
        with atomic_path(self.path / STATE) as tmp:
            save_file(state.tensors(), str(tmp))
        with atomic_path(self.path / WEIGHTS) as tmp:
            save_file(state.model, str(tmp), metadata={"step": str(state.step)})

    def has_checkpoint(self) -> bool:
        return (self.path / STATE).is_file()

    def load_state(self) -> TrainingState:
        """The training state of state.safetensors."""
        path = self.path / STATE
        return TrainingState.from_tensors(_load_safetensors(path, "training state"), path)

    def append_csv(self, name: str, row: dict[str, Any]) -> None:
        """Appends a row to RUN/NAME (log.csv, val.csv), the header first in a new file."""
        append_csv(self.path / name, row)

    def drop_rows_after(self, name: str, step: int) -> None:
        """Removes the rows of RUN/NAME past ``step`` (atomically): a run killed after its last
        checkpoint logged steps that its resumption trains again."""
        path = self.path / name
        if not path.is_file():
            return
        text = path.read_text(encoding="utf-8")
        kept = rows_up_to(text, step)
        if kept != text:
            write_text(path, kept)


TEST_DEFAULTS = frozenset(f.name for f in fields(ZoomConfig) if f.metadata.get("test_time"))
"""The fields of a run's ZoomConfig that only inference reads: :meth:`Run.with_test_defaults`
may change them after training."""


def is_run_folder(path: str | Path) -> bool:
    """Whether ``path`` holds a run's config and weights."""
    return (Path(path) / CONFIG).is_file() and (Path(path) / WEIGHTS).is_file()


def _load_safetensors(path: Path, what: str) -> dict[str, torch.Tensor]:
    if not path.is_file():
        raise DataError(path, None, "not found (is this a run folder of `ncf train`?)")
    try:
        return load_file(str(path))
    except Exception as error:  # safetensors raises its own types for foreign files
        raise DataError(path, None, f"not a safetensors file, so not {what} ({error})") from None


def _triple(value) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in value)
    return a, b, c


def _pair(value) -> tuple[float, float]:
    a, b = (float(v) for v in value)
    return a, b
