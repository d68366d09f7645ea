"""The BOP dataset format and nothing else: the folder layout, the JSON records, images, PLY
models, the BOP19 results CSV, detections, validation and atomic writes.

``from ncf.bop import BopDataset, GroundTruth, load_scene_gt, ...`` — the layout, the records
and their readers and writers (one module per file kind: ``ncf.bop.models_info``,
``ncf.bop.cameras``, ``ncf.bop.scene_gt``, ``ncf.bop.targets``) are re-exported here; the other
modules are imported by name (``ncf.bop.images``, ``ncf.bop.ply``, ``ncf.bop.results``,
``ncf.bop.check``, ``ncf.bop.files``).
"""

from ncf.bop.cameras import (
    load_scene_camera,
    load_sensor_camera,
    save_scene_camera,
    save_sensor_camera,
)
from ncf.bop.layout import BopDataset, BopScene
from ncf.bop.models_info import load_models_info, save_models_info
from ncf.bop.records import (
    CameraInfo,
    ContinuousSymmetry,
    GroundTruth,
    GroundTruthInfo,
    ModelInfo,
    SensorCamera,
    Target,
    mask_filename,
    model_filename,
)
from ncf.bop.scene_gt import load_scene_gt, load_scene_gt_info, save_scene_gt, save_scene_gt_info
from ncf.bop.targets import load_targets, save_targets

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
