"""Validating parsers of the fields of BOP's JSON files, shared by the readers of each file kind:
each raises :class:`ncf.errors.DataError` naming the file and the field (e.g.
``"3"[1].cam_R_m2c``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ncf.bop.records import ROTATION_TOLERANCE
from ncf.errors import DataError
from ncf.geometry.transforms import rotation_error


def _floats(path: Path, field: str, value: Any, count: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise DataError(path, field, f"expected {count} numbers, got {value!r:.60}") from None
    if arr.size != count:
        raise DataError(path, field, f"expected {count} numbers, got {arr.size}")
    if not np.isfinite(arr).all():
        raise DataError(path, field, "contains NaN or infinity")
    return arr


def _rotation(path: Path, field: str, value: Any) -> np.ndarray:
    R = _floats(path, field, value, 9).reshape(3, 3)
    err = rotation_error(R)
    if err > ROTATION_TOLERANCE:
        why = "determinant is not positive" if err == np.inf else f"max|RᵀR − I| = {err:.2g}"
        raise DataError(path, field, f"not a rotation matrix ({why})")
    return R


def _number(path: Path, field: str, entry: dict, key: str, positive: bool = False) -> float:
    if key not in entry:
        raise DataError(path, field + key, "missing")
    value = entry[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
        raise DataError(path, field + key, f"expected a number, got {value!r:.60}")
    if positive and value <= 0:
        raise DataError(path, field + key, f"must be positive, got {value}")
    return float(value)


def _finite(value: int | float) -> bool:
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an int beyond float range
        return False


def _int_keyed(path: Path, content: Any) -> dict[int, Any]:
    if not isinstance(content, dict) or not all(isinstance(k, int) for k in content):
        raise DataError(path, None, "expected an object keyed by integer ids")
    return content


def _entry(path: Path, field: str, entry: Any) -> dict:
    if not isinstance(entry, dict):
        raise DataError(path, field, f"expected an object, got {type(entry).__name__}")
    return entry


def _list(path: Path, field: str, entry: dict) -> list:
    """entry[key] for the last part of ``field``: a list, [] when absent."""
    value = entry.get(field.rsplit(".", 1)[-1], [])
    if not isinstance(value, list):
        raise DataError(path, field, f"expected a list, got {type(value).__name__}")
    return value


def _box(path: Path, field: str, value: Any) -> tuple[int, int, int, int] | None:
    return None if value is None else tuple(int(v) for v in _floats(path, field, value, 4))


def _box_part(path: Path, field: str, entry: dict, part: str) -> np.ndarray | None:
    keys = [f"{part}_{a}" for a in "xyz"]
    if not any(k in entry for k in keys):
        return None
    return np.array([_number(path, field, entry, k) for k in keys])
