"""ncf: Neural Correspondence Field 6DoF object pose estimation (Huang, Hodan et al., ECCV 2022).

The public API: the few names a user needs, re-exported from the modules that define them (each
is imported on first use, so ``import ncf`` stays fast). Units are mm, poses ``cam_R_obj``
(3, 3) and ``cam_t_obj`` (3,) with ``x_cam = cam_R_obj @ x_obj + cam_t_obj``, images RGB
(H, W, 3) uint8, intrinsics ``K`` (3, 3) in pixels.

- Data: :class:`BopDataset` reads a BOP dataset; :func:`synthesize` (``ncf synth``) renders
  one from the built-in objects or your own models (:class:`SynthJob`, :class:`SynthConfig`;
  :class:`DemoRecipe` holds the demo's settings).
- Models: :data:`WEIGHTS` is the folder of the shipped runs (``<object>_<method>`` and
  ``detector``); :func:`load_estimator` loads any run folder as a :class:`PoseEstimator`
  (its ``estimate(rgb, K, obj_id, boxes=...)`` gives :class:`PoseEstimate` s; a detector run's
  ``boxes(rgb)`` gives 2D detections), :func:`load_runs` several at once by object, and
  :class:`Run` is the run folder itself.
- A BOP split: :func:`estimate_split` writes a BOP19 results CSV (through a detector run,
  :class:`GtDetections` or :class:`FileDetections`); :func:`evaluate` scores it as bop_toolkit
  does, :func:`evaluate_to_folder` as ``ncf evaluate`` (files and all).
- Training: :func:`train` runs (or resumes) one :class:`TrainConfig`, as ``ncf train``;
  :func:`recipe` gives a named recipe's (``ncf train --recipe NAME``);
  :class:`InferenceConfig` holds the test-time knobs.
- Bad input raises :class:`DataError` (one line naming the file and field).

Two renders of the demo's test distribution, the shipped zoom-mode NCF runs through the shipped
detector, one image and then the whole split, scored (a few seconds on one CPU core):

>>> import shutil, tempfile
>>> from pathlib import Path
>>> import numpy as np
>>> import ncf
>>> data = Path(tempfile.mkdtemp()) / "data"
>>> ncf.synthesize(ncf.SynthJob(data, "test", 2, ncf.DemoRecipe().synth_config(), seed=12),
...                None)["images"]
2
>>> runs = [ncf.WEIGHTS / f"{name}_ncf" for name in ("pebble", "box", "can", "ruler")]
>>> estimators, detector = ncf.load_runs([*runs, ncf.WEIGHTS / "detector"])
>>> sorted(estimators), detector.run.obj_ids
([1, 2, 3, 4], (1, 2, 3, 4))
>>> scene = ncf.BopDataset(data).scene("test", 0)
>>> rgb, K, gt = scene.load_rgb(0), scene.camera[0].K, scene.gt[0][0]
>>> boxes = [b for b in detector.boxes(rgb) if b.obj_id == gt.obj_id]
>>> [est] = estimators[gt.obj_id].estimate(rgb, K, gt.obj_id, boxes=boxes[:1])
>>> est.has_pose, bool(np.linalg.norm(est.cam_t_obj - gt.cam_t_obj) < 20.0)  # within 20 mm
(True, True)
>>> csv = data / "ncf_demo-test.csv"
>>> ncf.estimate_split(estimators, data, "test", csv, detections=detector).estimates > 0
True
>>> scores = ncf.evaluate(data, "test", csv).scores
>>> 0.0 <= scores["bop19_average_recall"] <= 1.0
True

Training from a config (two steps of the smallest zoom network here; the shipped runs' recipes
are named in :data:`ncf.training.recipes.RECIPES`, e.g. ``ncf.recipe("demo-ncf").config(dataset=...,
split=..., obj_ids=..., out=...)``, as ``ncf train --recipe demo-ncf``), and the run loads as any
other:

>>> cfg = ncf.TrainConfig(str(data), "test", (1, 2, 3, 4), str(data.parent / "run"),
...                       preset="zoom-tiny", steps=2, batch_size=2, val_poses=0)
>>> [log.step for log in ncf.train(cfg)][-1]
2
>>> ncf.load_estimator(data.parent / "run").obj_ids
(1, 2, 3, 4)
>>> shutil.rmtree(data.parent)
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "BopDataset": "ncf.bop",
    "DataError": "ncf.errors",
    "DemoRecipe": "ncf.app.demo_training",
    "FileDetections": "ncf.inference.detections",
    "GtDetections": "ncf.inference.detections",
    "InferenceConfig": "ncf.config",
    "PoseEstimate": "ncf.inference.estimate",
    "PoseEstimator": "ncf.inference.estimate",
    "Run": "ncf.runs",
    "SynthConfig": "ncf.synth.config",
    "SynthJob": "ncf.synth.job",
    "TrainConfig": "ncf.config",
    "WEIGHTS": "ncf.app.demo_training",
    "estimate_split": "ncf.inference.split",
    "evaluate": "ncf.eval.evaluate",
    "evaluate_to_folder": "ncf.eval.evaluate",
    "load_estimator": "ncf.methods.registry",
    "load_runs": "ncf.app.commands",
    "recipe": "ncf.training.recipes",
    "synthesize": "ncf.synth.writer",
    "train": "ncf.training.loop",
}
"""Public name → the module that defines it (imported on first access)."""

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """``ncf.NAME`` for a public name: imported from its module on first use, then cached."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'ncf' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
