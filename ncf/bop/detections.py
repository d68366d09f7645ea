"""2D detections in the BOP format: the default detections BOP provides per dataset (BOP 2023+)
and what ``ncf detect`` writes.

A detections file is a JSON list of {scene_id, image_id, category_id (= obj_id), bbox [x, y, w, h]
in pixels, score, time (seconds for the whole image)}; entries may carry more keys (e.g.
``segmentation``), which are ignored. Reading validates every entry and names the file and the
entry of the first problem.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from ncf.bop.files import load_json, write_text
from ncf.errors import DataError


@dataclass(frozen=True)
class Detection:
    """One detected object instance: its box [x, y, w, h] (px, top-left corner and size)."""

    scene_id: int
    im_id: int
    obj_id: int
    bbox: tuple[float, float, float, float]
    score: float = 1.0
    time: float = -1.0
    """Seconds the detector spent on the whole image (−1: unknown)."""

    @property
    def centre(self) -> tuple[float, float]:
        x, y, w, h = self.bbox
        return x + w / 2.0, y + h / 2.0


def _number(path: Path, where: str, entry: dict, key: str) -> float:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DataError(path, f"{where}.{key}", f"expected a number, got {value!r}"[:120])
    if not math.isfinite(float(value)):
        raise DataError(path, f"{where}.{key}", f"not finite ({value})")
    return float(value)


def _integer(path: Path, where: str, entry: dict, key: str) -> int:
    value = entry.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise DataError(path, f"{where}.{key}", f"expected a non-negative integer, got {value!r}")
    return value


def load_detections(
    path: str | Path,
    image_sizes: dict[tuple[int, int], tuple[int, int]] | None = None,
    obj_ids: set[int] | None = None,
) -> list[Detection]:
    """Reads a BOP detections JSON file.

    Args:
        image_sizes: (scene_id, im_id) → (width, height): boxes must overlap their image.
        obj_ids: the known objects: a category_id outside them is refused.

    Raises:
        DataError: the file is not that format, or an entry has a missing or non-finite
            field, a box of zero size or outside its image, or an unknown obj_id.
    """
    path = Path(path)
    content = load_json(path)
    if not isinstance(content, list):
        raise DataError(path, None, "expected a JSON list of detections")
    out = []
    for i, entry in enumerate(content):
        where = f"[{i}]"
        if not isinstance(entry, dict):
            raise DataError(path, where, f"expected an object, got {type(entry).__name__}")
        scene_id = _integer(path, where, entry, "scene_id")
        im_id = _integer(path, where, entry, "image_id")
        obj_id = _integer(path, where, entry, "category_id")
        if obj_ids is not None and obj_id not in obj_ids:
            raise DataError(path, f"{where}.category_id", f"unknown obj_id {obj_id}")
        box = entry.get("bbox")
        if not isinstance(box, list) or len(box) != 4:
            raise DataError(path, f"{where}.bbox", f"expected [x, y, w, h], got {box!r}"[:120])
        bbox = tuple(_number(path, where, {"bbox": v}, "bbox") for v in box)
        x, y, w, h = bbox
        if w <= 0 or h <= 0:
            raise DataError(path, f"{where}.bbox", f"zero or negative size ({w:g} × {h:g})")
        size = (image_sizes or {}).get((scene_id, im_id))
        if size is not None and (x >= size[0] or y >= size[1] or x + w <= 0 or y + h <= 0):
            raise DataError(path, f"{where}.bbox", f"outside the {size[0]}×{size[1]} image")
        score = _number(path, where, entry, "score") if "score" in entry else 1.0
        time = _number(path, where, entry, "time") if "time" in entry else -1.0
        out.append(Detection(scene_id, im_id, obj_id, bbox, score, time))  # type: ignore[arg-type]
    return out


def save_detections(path: str | Path, detections: list[Detection]) -> None:
    """Writes detections as BOP's JSON list (atomically)."""
    rows = [
        {"scene_id": d.scene_id, "image_id": d.im_id, "category_id": d.obj_id,
         "bbox": [round(float(v), 3) for v in d.bbox], "score": float(d.score),
         "time": float(d.time)}
        for d in detections
    ]  # fmt: skip
    write_text(path, "[\n" + ",\n".join(json.dumps(r) for r in rows) + ("\n" if rows else "") + "]")


def by_image(detections: list[Detection]) -> dict[tuple[int, int], list[Detection]]:
    """(scene_id, im_id) → that image's detections, best score first."""
    out: dict[tuple[int, int], list[Detection]] = defaultdict(list)
    for d in detections:
        out[(d.scene_id, d.im_id)].append(d)
    for key in out:
        out[key].sort(key=lambda d: -d.score)
    return dict(out)
