"""The BOP dataset format and nothing else: the folder layout, the JSON records, images, PLY
models, the BOP19 results CSV, detections, validation and atomic writes.

``from ncf.bop import BopDataset, GroundTruth, ...`` — the layout and the records are
re-exported here; the other modules are imported by name (``ncf.bop.images``, ``ncf.bop.ply``,
``ncf.bop.results``, ``ncf.bop.check``, ``ncf.bop.files``).
"""

from ncf.bop.layout import BopDataset, BopScene
from ncf.bop.records import (
    CameraInfo,
    ContinuousSymmetry,
    GroundTruth,
    GroundTruthInfo,
    ModelInfo,
    SensorCamera,
    Target,
    load_models_info,
    load_scene_camera,
    load_scene_gt,
    load_scene_gt_info,
    load_sensor_camera,
    load_targets,
    mask_filename,
    model_filename,
    save_models_info,
    save_scene_camera,
    save_scene_gt,
    save_scene_gt_info,
    save_sensor_camera,
    save_targets,
)

__all__ = [
    "BopDataset",
    "BopScene",
    "CameraInfo",
    "ContinuousSymmetry",
    "GroundTruth",
    "GroundTruthInfo",
    "ModelInfo",
    "SensorCamera",
    "Target",
    "load_models_info",
    "load_scene_camera",
    "load_scene_gt",
    "load_scene_gt_info",
    "load_sensor_camera",
    "load_targets",
    "mask_filename",
    "model_filename",
    "save_models_info",
    "save_scene_camera",
    "save_scene_gt",
    "save_scene_gt_info",
    "save_sensor_camera",
    "save_targets",
]
