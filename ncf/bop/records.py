"""The typed records of the BOP layout's JSON files, the format's constants and its file names.

Everything here uses ``cam_R_obj`` / ``cam_t_obj`` (x_cam = cam_R_obj · x_obj + cam_t_obj, mm);
the readers and writers, one module per file kind, are :mod:`ncf.bop.models_info`,
:mod:`ncf.bop.cameras`, :mod:`ncf.bop.scene_gt` (the only one that speaks BOP's ``cam_R_m2c`` /
``cam_t_m2c``) and :mod:`ncf.bop.targets`, all re-exported by :mod:`ncf.bop`. File formats:
docs/evaluation.md §2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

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


def model_filename(obj_id: int) -> str:
    return f"obj_{obj_id:06d}.ply"


def mask_filename(im_id: int, gt_id: int) -> str:
    return f"{im_id:06d}_{gt_id:06d}.png"
