"""The BOP dataset layout: models, models_info, splits, scenes, targets (read and write).

:class:`BopDataset` and :class:`BopScene` navigate the folders; the records are in
:mod:`ncf.bop.records`, the JSON readers and writers in one module per file kind. Everything
returned uses ``cam_R_obj`` / ``cam_t_obj`` (x_cam = cam_R_obj · x_obj + cam_t_obj, mm).
Optional parts (depth, masks, scene_gt_info, GT of a hidden test split) come back as None,
never as an error. The file formats: docs/evaluation.md §2.

    DATASET/
      camera[_TYPE].json              K, width, height, depth_scale of the sensor
      models[_eval|_cad|...]/         obj_XXXXXX.ply + models_info.json
      SPLIT[_TYPE]/SCENE/             e.g. train_pbr/000000, test/000002, test_primesense/000001
        scene_camera.json scene_gt.json scene_gt_info.json
        rgb/ gray/ depth/ mask/ mask_visib/
      test_targets_bop19.json test_targets_bop24.json
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np

from ncf.bop import images
from ncf.bop.cameras import load_scene_camera, load_sensor_camera
from ncf.bop.models_info import load_models_info
from ncf.bop.ply import read_ply
from ncf.bop.records import ModelInfo, SensorCamera, Target, model_filename
from ncf.bop.scene_gt import load_scene_gt, load_scene_gt_info
from ncf.bop.targets import load_targets
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh

_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


class BopScene:
    """One scene folder: cameras, GT, GT info, and the image files of each view.

    ``gt`` and ``gt_info`` are None when their JSON file is absent; the ``load_*`` methods return
    None when an image is absent.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.scene_id = int(self.path.name)
        self.camera = load_scene_camera(self.path / "scene_camera.json")
        gt_path, info_path = self.path / "scene_gt.json", self.path / "scene_gt_info.json"
        self.gt = load_scene_gt(gt_path) if gt_path.is_file() else None
        self.gt_info = load_scene_gt_info(info_path) if info_path.is_file() else None

    @property
    def im_ids(self) -> list[int]:
        return sorted(self.camera)

    @cached_property
    def _files(self) -> dict[str, dict[str, Path]]:
        """{folder: {file stem: path}}, one directory listing per folder."""
        out = {}
        for sub in ("rgb", "gray", "depth", "mask", "mask_visib"):
            d = self.path / sub
            if d.is_dir():
                out[sub] = {p.stem: p for p in d.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES}
        return out

    def image_path(self, folder: str, im_id: int, gt_id: int | None = None) -> Path | None:
        """Path of ``folder``/{im_id:06d}[_{gt_id:06d}].{png,jpg,tif} or None when absent."""
        stem = f"{im_id:06d}" if gt_id is None else f"{im_id:06d}_{gt_id:06d}"
        return self._files.get(folder, {}).get(stem)

    def load_rgb(self, im_id: int) -> np.ndarray | None:
        """(H, W, 3) uint8 RGB, or None."""
        p = self.image_path("rgb", im_id)
        return None if p is None else images.read_rgb(p)

    def load_gray(self, im_id: int) -> np.ndarray | None:
        """(H, W) gray image, or None."""
        p = self.image_path("gray", im_id)
        return None if p is None else images.read_gray(p)

    def load_depth(self, im_id: int) -> np.ndarray | None:
        """(H, W) float32 depth in mm (0 = no measurement), or None."""
        p = self.image_path("depth", im_id)
        return None if p is None else images.read_depth(p, self.camera[im_id].depth_scale)

    def load_mask(self, im_id: int, gt_id: int, visible: bool = False) -> np.ndarray | None:
        """(H, W) bool full silhouette (or visible part with ``visible``), or None."""
        p = self.image_path("mask_visib" if visible else "mask", im_id, gt_id)
        return None if p is None else images.read_mask(p)


class BopDataset:
    """A BOP dataset folder (see the module docstring for the layout)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DataError(self.root, None, "dataset folder not found")
        self._models_info: dict[str, dict[int, ModelInfo]] = {}

    def models_info(self, models: str = "models") -> dict[int, ModelInfo]:
        """{obj_id: ModelInfo} from ``models``/models_info.json (e.g. models_eval), read once."""
        if models not in self._models_info:
            self._models_info[models] = load_models_info(self.root / models / "models_info.json")
        return self._models_info[models]

    def model_path(self, obj_id: int, models: str = "models") -> Path:
        return self.root / models / model_filename(obj_id)

    def load_model(self, obj_id: int, models: str = "models") -> Mesh:
        """The PLY mesh of ``obj_id``; DataError if the id is not in models_info or absent."""
        info_path = self.root / models / "models_info.json"
        if obj_id not in self.models_info(models):
            raise DataError(info_path, f'"{obj_id}"', "unknown obj_id")
        return read_ply(self.model_path(obj_id, models))

    def model_folders(self) -> list[str]:
        return sorted(
            p.name for p in self.root.iterdir() if p.is_dir() and p.name.startswith("models")
        )

    def splits(self) -> list[str]:
        """Split folders (e.g. ``train_pbr``, ``test``, ``test_primesense``), sorted."""
        return sorted(
            p.name
            for p in self.root.iterdir()
            if p.is_dir() and not p.name.startswith("models") and self._scene_dirs(p)
        )

    def scene_ids(self, split: str) -> list[int]:
        d = self.split_path(split)
        return sorted(int(p.name) for p in self._scene_dirs(d))

    def split_path(self, split: str) -> Path:
        d = self.root / split
        if not d.is_dir():
            raise DataError(
                d, None, f"split not found (have: {', '.join(self.splits()) or 'none'})"
            )
        return d

    def scene(self, split: str, scene_id: int) -> BopScene:
        return BopScene(self.split_path(split) / f"{scene_id:06d}")

    def sensor_camera(self, split: str | None = None) -> SensorCamera | None:
        """The ``camera.json`` (``camera_TYPE.json`` for a split ``NAME_TYPE``), or None."""
        candidates = []
        if split and "_" in split:
            candidates.append(self.root / f"camera_{split.split('_', 1)[1]}.json")
        candidates.append(self.root / "camera.json")
        for path in candidates:
            if path.is_file():
                return load_sensor_camera(path)
        return None

    def targets_path(self, split: str = "test") -> Path:
        """The BOP'19 targets of ``split``: ``test_targets_bop19.json`` for BOP's ``test``;
        another test split of ours (``test5``: ``ncf demo --test-seed 5``) has its own
        ``test5_targets_bop19.json`` when it exists, so that writing one split's targets does
        not change another's."""
        own = self.root / f"{split}_targets_bop19.json"
        return own if split != "test" and own.is_file() else self.root / "test_targets_bop19.json"

    def targets(self, name: str = "test_targets_bop19.json") -> list[Target] | None:
        path = self.root / name
        return load_targets(path) if path.is_file() else None

    @staticmethod
    def _scene_dirs(split_dir: Path) -> list[Path]:
        return [
            p
            for p in split_dir.iterdir()
            if p.is_dir() and p.name.isdigit() and (p / "scene_camera.json").is_file()
        ]
