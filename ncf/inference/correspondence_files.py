"""Correspondence files: what ``ncf estimate --save-correspondences`` writes for each target
and ``ncf analyze`` reads — one ``SCENE_IM_OBJ.safetensors`` per target, with float32 ``pts_cam``
(N, 3) mm (NCF) or ``uv`` (N, 2) input-image pixels (2D-3D baselines), and ``pts_obj`` (N, 3) mm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from safetensors.numpy import load_file, save_file

from ncf.bop.files import atomic_path
from ncf.errors import DataError


def correspondence_path(folder: str | Path, scene_id: int, im_id: int, obj_id: int) -> Path:
    return Path(folder) / f"{scene_id:06d}_{im_id:06d}_{obj_id:06d}.safetensors"


def save_correspondences(path: str | Path, points: np.ndarray, pts_obj: np.ndarray) -> None:
    """Writes correspondences atomically: ``points`` (N, 3) query points x, mm (NCF: 3D-3D), or
    (N, 2) input-image pixel coordinates (the baselines: 2D-3D), and (N, 3) predicted object
    coordinates y, mm."""
    points = np.asarray(points, np.float32)
    name = "pts_cam" if points.ndim == 2 and points.shape[1] == 3 else "uv"
    with atomic_path(path) as tmp:
        save_file({name: points, "pts_obj": np.asarray(pts_obj, np.float32)}, str(tmp))


def load_correspondences(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(points, pts_obj (N, 3)) float64; points is (N, 3) x in mm or (N, 2) pixels (see
    :func:`save_correspondences`). safetensors holds no code to run."""
    try:
        tensors = load_file(str(path))
        obj = tensors["pts_obj"]
        points = tensors["pts_cam"] if "pts_cam" in tensors else tensors["uv"]
    except Exception as err:  # safetensors raises its own error types for corrupt files
        raise DataError(path, None, f"not a correspondence file: {err}") from None
    width = 3 if "pts_cam" in tensors else 2
    if points.ndim != 2 or points.shape[1] != width or obj.shape != (len(points), 3):
        name = "pts_cam" if width == 3 else "uv"
        raise DataError(
            path, name, f"shapes {points.shape} and {obj.shape}, need (N, {width}) and (N, 3)"
        )
    return points.astype(np.float64), obj.astype(np.float64)
