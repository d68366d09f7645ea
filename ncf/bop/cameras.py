"""The cameras: ``scene_camera.json`` (:class:`CameraInfo` per image, BOP's ``cam_R_w2c`` /
``cam_t_w2c`` read as ``cam_R_world`` / ``cam_t_world``) and the dataset's ``camera.json``
(:class:`SensorCamera`): readers and writers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ncf.bop.fields import _entry, _floats, _int_keyed, _number, _rotation
from ncf.bop.files import load_json, save_json
from ncf.bop.records import CameraInfo, SensorCamera
from ncf.errors import DataError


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
