"""``models_info.json``: reader and writer (:class:`ModelInfo` per object; lengths in mm)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ncf.bop.fields import _box_part, _entry, _floats, _int_keyed, _list, _number, _rotation
from ncf.bop.files import load_json, save_json
from ncf.bop.records import ContinuousSymmetry, ModelInfo
from ncf.errors import DataError


def load_models_info(path: str | Path) -> dict[int, ModelInfo]:
    """Reads ``models_info.json`` into {obj_id: ModelInfo}."""
    path = Path(path)
    out = {}
    for obj_id, raw in _int_keyed(path, load_json(path)).items():
        f = f'"{obj_id}".'
        entry = _entry(path, f'"{obj_id}"', raw)
        disc = [
            _floats(path, f"{f}symmetries_discrete[{i}]", m, 16).reshape(4, 4)
            for i, m in enumerate(_list(path, f"{f}symmetries_discrete", entry))
        ]
        for i, m in enumerate(disc):
            _rotation(path, f"{f}symmetries_discrete[{i}]", m[:3, :3])
        cont = []
        for i, s in enumerate(_list(path, f"{f}symmetries_continuous", entry)):
            s = _entry(path, f"{f}symmetries_continuous[{i}]", s)
            axis = _floats(path, f"{f}symmetries_continuous[{i}].axis", s.get("axis"), 3)
            if np.linalg.norm(axis) == 0:
                raise DataError(path, f"{f}symmetries_continuous[{i}].axis", "zero axis")
            offset = _floats(path, f"{f}symmetries_continuous[{i}].offset", s.get("offset"), 3)
            cont.append(ContinuousSymmetry(axis / np.linalg.norm(axis), offset))
        out[obj_id] = ModelInfo(
            diameter=_number(path, f, entry, "diameter", positive=True),
            min_xyz=_box_part(path, f, entry, "min"),
            size_xyz=_box_part(path, f, entry, "size"),
            symmetries_discrete=np.asarray(disc).reshape(-1, 4, 4),
            symmetries_continuous=tuple(cont),
        )
    return out


def save_models_info(path: str | Path, infos: dict[int, ModelInfo]) -> None:
    save_json(path, {obj_id: info.to_json() for obj_id, info in infos.items()})
