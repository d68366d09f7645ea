"""The methods by name and mode, and loading any run folder as a pose estimator.

A run's method is the paper's name (``ncf``, ``bl-full``, ``bl-visib``); its mode — full image
(the paper's) or zoom (object-centric) — is its model config's: a zoom preset trains the zoom
variant. ``METHODS[(name, zoom)]`` is the :class:`ncf.methods.base.Method`.
"""

from __future__ import annotations

from pathlib import Path

import torch

from ncf.config import InferenceConfig, ModelConfig
from ncf.errors import DataError
from ncf.inference.estimate import PoseEstimator
from ncf.methods.base import Method
from ncf.methods.baseline import BaselineMethod
from ncf.methods.detector import DetectorMethod
from ncf.methods.ncf import NcfMethod
from ncf.methods.zoom_ncf import ZoomNcfMethod
from ncf.runs import WEIGHTS, Run, load_weights

METHODS: dict[tuple[str, bool], Method] = {
    ("ncf", False): NcfMethod(),
    ("ncf", True): ZoomNcfMethod(),
    ("bl-full", False): BaselineMethod("full", zoom=False),
    ("bl-full", True): BaselineMethod("full", zoom=True),
    ("bl-visib", False): BaselineMethod("visib", zoom=False),
    ("bl-visib", True): BaselineMethod("visib", zoom=True),
    ("detector", False): DetectorMethod(),
}
METHOD_NAMES = ("ncf", "bl-full", "bl-visib", "detector")
LOSS_TERMS: dict[str, tuple[str, str]] = {
    "ncf": ("coords", "sdf"), "bl-full": ("coords", "mask"), "bl-visib": ("coords", "mask"),
    "detector": ("heatmap", "box"),
}  # fmt: skip
"""The names of each method's two loss terms (LossTerms' ``coords`` and ``sdf`` fields, and
log.csv's columns of those names): what the progress line calls them."""


def method_of(name: str, model_cfg: ModelConfig) -> Method:
    """The method ``name`` in the mode of ``model_cfg`` (zoom when it has a zoom)."""
    if (name == "detector") != (model_cfg.detector is not None):
        why = "--method detector goes with a detector preset (and only it)"
        raise DataError("--method", None, f"{why}; got {name!r}")
    key = (name, model_cfg.zoom is not None)
    if key not in METHODS:
        raise DataError("method", None, f"unknown {name!r}; choose from {', '.join(METHOD_NAMES)}")
    return METHODS[key]


def resolve_device(name: str) -> torch.device:
    """auto (CUDA when present), cpu or cuda; DataError when CUDA is asked for but absent."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise DataError("--device cuda", None, "CUDA is not available on this machine")
    return torch.device(name)


def load_estimator(
    path: str | Path, device: str = "auto", config: InferenceConfig | None = None,
    zoom: dict[str, float] | None = None, models: str | Path | None = None,
) -> PoseEstimator:
    """The pose estimator of any run folder (any method, either mode); nothing is unpickled.

    Args:
        zoom: test-time zoom settings (ZoomConfig's ``test_time`` fields: depth_extent, cells,
            ray_band) in place of the run's, for this estimator only; a full-image run ignores
            them, and a run that is not NCF's the ray band. ValueError for one out of bounds.
        models: a BOP models folder for a run shipped without its meshes (e.g. the dataset's
            ``models``; :meth:`Run.with_models_from`); unused by a run that has its own.
    """
    run = Run.read(path).with_models_from(models)
    if zoom and run.model.zoom is not None:
        run = run.with_test_time(**{name: value for name, value in zoom.items()
                                    if name != "ray_band" or run.method == "ncf"})  # fmt: skip
    method = method_of(run.method, run.model)
    model = method.network(run.model, len(run.objects))
    load_weights(model, run.weights(), run.path / WEIGHTS)
    return method.estimator(model, run, resolve_device(device), config or InferenceConfig())
