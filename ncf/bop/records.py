"""The JSON files of the BOP layout: typed records, readers that validate, BOP-style writers.

This is the only module that speaks BOP's ``cam_R_m2c`` / ``cam_t_m2c`` (and ``cam_R_w2c``);
everything it returns uses ``cam_R_obj`` / ``cam_t_obj`` (x_cam = cam_R_obj · x_obj + cam_t_obj,
mm). Readers raise :class:`ncf.errors.DataError` naming the file and the field (e.g.
``"3"[1].cam_R_m2c``). File formats: docs/evaluation.md §2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ncf.bop.files import load_json, save_json
from ncf.errors import DataError
from ncf.geometry.transforms import rotation_error

#: BOP'19 test targets are the instances at least this visible (visib_fract), as bop_toolkit's
#: enumerate_test_targets; training takes the same instances.
TARGET_MIN_VISIB_FRACT = 0.1

#: δ of the BOP visibility test (mm): a surface point is visible when it lies at most this far
#: behind the measured depth — calc_gt_info's default and VSD's δ on all but ITODD.
VISIBILITY_DELTA_MM = 15.0

#: Ten bins of the visible fraction: the per-visibility tables of ``ncf evaluate`` and the
#: histogram of ``ncf check-dataset``.
VISIBILITY_BINS = np.linspace(0.0, 1.0, 11)

#: Largest max|RᵀR − I| accepted for a rotation read from a file. Real GT is not exactly
#: orthonormal: the LM-O test GT reaches 0.0094.
ROTATION_TOLERANCE = 0.03


@dataclass(frozen=True)
class ContinuousSymmetry:
    """Rotation about ``axis`` (unit, object frame) through the point ``offset`` (mm)."""

    axis: np.ndarray
    offset: np.ndarray


@dataclass(frozen=True)
class ModelInfo:
    """One ``models_info.json`` entry. Lengths in mm.

    Attributes:
        diameter: largest distance between two model vertices.
        min_xyz: (3,) bounding-box minimum corner, or None when the file has no box (the BOP
            evaluation needs only the diameter).
        size_xyz: (3,) bounding-box extent, or None.
        symmetries_discrete: (K, 4, 4) model-frame transforms (translation in mm).
        symmetries_continuous: continuous rotational symmetries.
    """

    diameter: float
    min_xyz: np.ndarray | None
    size_xyz: np.ndarray | None
    symmetries_discrete: np.ndarray
    symmetries_continuous: tuple[ContinuousSymmetry, ...] = ()

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"diameter": float(self.diameter)}
        for i, axis in enumerate("xyz"):
            if self.min_xyz is not None and self.size_xyz is not None:
                out[f"min_{axis}"] = float(self.min_xyz[i])
                out[f"size_{axis}"] = float(self.size_xyz[i])
        if len(self.symmetries_discrete):
            out["symmetries_discrete"] = [m.reshape(16).tolist() for m in self.symmetries_discrete]
        if self.symmetries_continuous:
            out["symmetries_continuous"] = [
                {"axis": s.axis.tolist(), "offset": s.offset.tolist()}
                for s in self.symmetries_continuous
            ]
        return out


@dataclass(frozen=True)
class CameraInfo:
    """One ``scene_camera.json`` entry: K (3, 3) px, depth_scale (stored depth × it = mm),
    and the optional world → camera pose (cam_R_world (3, 3), cam_t_world (3,) mm)."""

    K: np.ndarray
    depth_scale: float
    cam_R_world: np.ndarray | None = None
    cam_t_world: np.ndarray | None = None


@dataclass(frozen=True)
class SensorCamera:
    """The dataset's ``camera.json``: nominal K (3, 3), image width × height, depth_scale."""

    K: np.ndarray
    width: int
    height: int
    depth_scale: float


@dataclass(frozen=True)
class GroundTruth:
    """One object instance in ``scene_gt.json``: cam_R_obj (3, 3), cam_t_obj (3,) mm."""

    obj_id: int
    cam_R_obj: np.ndarray
    cam_t_obj: np.ndarray


@dataclass(frozen=True)
class GroundTruthInfo:
    """One ``scene_gt_info.json`` entry; boxes are [x, y, w, h] px, [-1]*4 when not visible,
    None when the file has none (the BOP evaluation reads only ``visib_fract``)."""

    bbox_obj: tuple[int, int, int, int] | None
    bbox_visib: tuple[int, int, int, int] | None
    px_count_all: int
    px_count_valid: int
    px_count_visib: int
    visib_fract: float

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "px_count_all": int(self.px_count_all),
            "px_count_valid": int(self.px_count_valid),
            "px_count_visib": int(self.px_count_visib),
            "visib_fract": float(self.visib_fract),
        }
        if self.bbox_obj is not None:
            out["bbox_obj"] = [int(v) for v in self.bbox_obj]
        if self.bbox_visib is not None:
            out["bbox_visib"] = [int(v) for v in self.bbox_visib]
        return out


@dataclass(frozen=True)
class Target:
    """A test target. BOP'19 targets name an object and its instance count; BOP'24 targets
    name only the image (obj_id and inst_count are None)."""

    scene_id: int
    im_id: int
    obj_id: int | None = None
    inst_count: int | None = None


# ---------------------------------------------------------------------------------- parsing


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


def load_scene_camera(path: str | Path) -> dict[int, CameraInfo]:
    """Reads ``scene_camera.json`` into {im_id: CameraInfo}."""
    path = Path(path)
    out = {}
    for im_id, raw in _int_keyed(path, load_json(path)).items():
        f = f'"{im_id}".'
        entry = _entry(path, f'"{im_id}"', raw)
        if "cam_K" not in entry:
            why = (
                "missing (cam_model cameras are not supported)"
                if "cam_model" in entry
                else "missing"
            )
            raise DataError(path, f + "cam_K", why)
        K = _floats(path, f + "cam_K", entry["cam_K"], 9).reshape(3, 3)
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]):
            raise DataError(path, f + "cam_K", "not a pinhole K (fx, fy > 0, last row 0 0 1)")
        R = t = None
        if "cam_R_w2c" in entry:
            R = _rotation(path, f + "cam_R_w2c", entry["cam_R_w2c"])
            t = _floats(path, f + "cam_t_w2c", entry.get("cam_t_w2c"), 3)
        scale = (
            _number(path, f, entry, "depth_scale", positive=True) if "depth_scale" in entry else 1.0
        )
        out[im_id] = CameraInfo(K=K, depth_scale=scale, cam_R_world=R, cam_t_world=t)
    return out


def load_sensor_camera(path: str | Path) -> SensorCamera:
    """Reads the dataset-level ``camera.json`` (fx, fy, cx, cy, width, height, depth_scale)."""
    path = Path(path)
    entry = _entry(path, None, load_json(path))
    fx, fy, cx, cy = (_number(path, "", entry, k, positive=k in ("fx", "fy")) for k in
                      ("fx", "fy", "cx", "cy"))  # fmt: skip
    return SensorCamera(
        K=np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]),
        width=int(_number(path, "", entry, "width", positive=True)),
        height=int(_number(path, "", entry, "height", positive=True)),
        depth_scale=_number(path, "", entry, "depth_scale", positive=True)
        if "depth_scale" in entry
        else 1.0,
    )


def load_scene_gt(path: str | Path) -> dict[int, list[GroundTruth]]:
    """Reads ``scene_gt.json`` into {im_id: [GroundTruth, ...]} (list position = gt_id)."""
    path = Path(path)
    out = {}
    for im_id, instances in _int_keyed(path, load_json(path)).items():
        if not isinstance(instances, list):
            raise DataError(path, f'"{im_id}"', "expected a list of instances")
        gts = []
        for gt_id, raw in enumerate(instances):
            f = f'"{im_id}"[{gt_id}].'
            entry = _entry(path, f[:-1], raw)
            obj_id = entry.get("obj_id")
            if isinstance(obj_id, bool) or not isinstance(obj_id, int):
                raise DataError(path, f + "obj_id", f"expected an integer, got {obj_id!r:.40}")
            gts.append(
                GroundTruth(
                    obj_id=obj_id,
                    cam_R_obj=_rotation(path, f + "cam_R_m2c", entry.get("cam_R_m2c")),
                    cam_t_obj=_floats(path, f + "cam_t_m2c", entry.get("cam_t_m2c"), 3),
                )
            )
        out[im_id] = gts
    return out


def load_scene_gt_info(path: str | Path) -> dict[int, list[GroundTruthInfo]]:
    """Reads ``scene_gt_info.json`` into {im_id: [GroundTruthInfo, ...]} aligned with scene_gt."""
    path = Path(path)
    out = {}
    for im_id, instances in _int_keyed(path, load_json(path)).items():
        if not isinstance(instances, list):
            raise DataError(path, f'"{im_id}"', "expected a list of instances")
        infos = []
        for gt_id, raw in enumerate(instances):
            f = f'"{im_id}"[{gt_id}].'
            e = _entry(path, f[:-1], raw)
            infos.append(
                GroundTruthInfo(
                    bbox_obj=_box(path, f + "bbox_obj", e.get("bbox_obj")),
                    bbox_visib=_box(path, f + "bbox_visib", e.get("bbox_visib")),
                    px_count_all=int(_number(path, f, e, "px_count_all")),
                    px_count_valid=int(_number(path, f, e, "px_count_valid")),
                    px_count_visib=int(_number(path, f, e, "px_count_visib")),
                    visib_fract=_number(path, f, e, "visib_fract"),
                )
            )
        out[im_id] = infos
    return out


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


# ---------------------------------------------------------------------------------- writing


def save_models_info(path: str | Path, infos: dict[int, ModelInfo]) -> None:
    save_json(path, {obj_id: info.to_json() for obj_id, info in infos.items()})


def save_scene_camera(path: str | Path, cameras: dict[int, CameraInfo]) -> None:
    content = {}
    for im_id, cam in cameras.items():
        entry: dict[str, Any] = {
            "cam_K": np.asarray(cam.K, np.float64).reshape(9).tolist(),
            "depth_scale": float(cam.depth_scale),
        }
        if cam.cam_R_world is not None:
            entry["cam_R_w2c"] = np.asarray(cam.cam_R_world).reshape(9).tolist()
            entry["cam_t_w2c"] = np.asarray(cam.cam_t_world).reshape(3).tolist()
        content[im_id] = entry
    save_json(path, content)


def save_scene_gt(path: str | Path, gts: dict[int, list[GroundTruth]]) -> None:
    save_json(
        path,
        {
            im_id: [
                {
                    "cam_R_m2c": np.asarray(g.cam_R_obj, np.float64).reshape(9).tolist(),
                    "cam_t_m2c": np.asarray(g.cam_t_obj, np.float64).reshape(3).tolist(),
                    "obj_id": int(g.obj_id),
                }
                for g in instances
            ]
            for im_id, instances in gts.items()
        },
    )


def save_scene_gt_info(path: str | Path, infos: dict[int, list[GroundTruthInfo]]) -> None:
    save_json(path, {im_id: [i.to_json() for i in items] for im_id, items in infos.items()})


def save_targets(path: str | Path, targets: list[Target]) -> None:
    rows = []
    for t in targets:
        row: dict[str, int] = {"im_id": t.im_id, "scene_id": t.scene_id}
        if t.obj_id is not None:
            row["obj_id"] = t.obj_id
            row["inst_count"] = int(t.inst_count or 0)
        rows.append(row)
    save_json(path, rows)


def save_sensor_camera(path: str | Path, cam: SensorCamera) -> None:
    K = np.asarray(cam.K, np.float64)
    save_json(
        path,
        {
            "cx": float(K[0, 2]), "cy": float(K[1, 2]), "fx": float(K[0, 0]), "fy": float(K[1, 1]),
            "depth_scale": float(cam.depth_scale), "width": int(cam.width),
            "height": int(cam.height),
        },
    )  # fmt: skip


def model_filename(obj_id: int) -> str:
    return f"obj_{obj_id:06d}.ply"


def mask_filename(im_id: int, gt_id: int) -> str:
    return f"{im_id:06d}_{gt_id:06d}.png"
