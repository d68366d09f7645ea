"""The ground truth: ``scene_gt.json`` (:class:`GroundTruth` per instance) and
``scene_gt_info.json`` (:class:`GroundTruthInfo`), readers and writers. The only module that
speaks BOP's ``cam_R_m2c`` / ``cam_t_m2c``; what it returns is ``cam_R_obj`` / ``cam_t_obj``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ncf.bop.fields import _box, _entry, _floats, _int_keyed, _number, _rotation
from ncf.bop.files import load_json, save_json
from ncf.bop.records import GroundTruth, GroundTruthInfo
from ncf.errors import DataError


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


def save_scene_gt_info(path: str | Path, infos: dict[int, list[GroundTruthInfo]]) -> None:
    save_json(path, {im_id: [i.to_json() for i in items] for im_id, items in infos.items()})
