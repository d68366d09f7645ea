"""The test targets: ``test_targets_bop19.json`` / ``test_targets_bop24.json`` (:class:`Target`),
reader and writer."""

from __future__ import annotations

from pathlib import Path

from ncf.bop.fields import _entry, _number
from ncf.bop.files import load_json, save_json
from ncf.bop.records import Target
from ncf.errors import DataError


def load_targets(path: str | Path) -> list[Target]:
    """Reads ``test_targets_bop19.json`` or ``test_targets_bop24.json``."""
    path = Path(path)
    content = load_json(path)
    if not isinstance(content, list):
        raise DataError(path, None, "expected a list of targets")
    out = []
    for i, raw in enumerate(content):
        e = _entry(path, f"[{i}]", raw)
        f = f"[{i}]."
        has_obj = "obj_id" in e
        out.append(
            Target(
                scene_id=int(_number(path, f, e, "scene_id")),
                im_id=int(_number(path, f, e, "im_id")),
                obj_id=int(_number(path, f, e, "obj_id")) if has_obj else None,
                inst_count=int(_number(path, f, e, "inst_count", positive=True))
                if has_obj
                else None,
            )
        )
    return out


def save_targets(path: str | Path, targets: list[Target]) -> None:
    rows = []
    for t in targets:
        row: dict[str, int] = {"im_id": t.im_id, "scene_id": t.scene_id}
        if t.obj_id is not None:
            row["obj_id"] = t.obj_id
            row["inst_count"] = int(t.inst_count or 0)
        rows.append(row)
    save_json(path, rows)
