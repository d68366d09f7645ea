"""The training instances of a BOP split: which object instances to train on, and what each
needs of its scene, read once.

An instance is trained on when it is at least as visible as the BOP'19 targets (visib_fract ≥
0.1; all instances when a scene has no scene_gt_info). A scene's JSON files hold every image's
cameras and GT, so they are parsed once when the set is built: parsing them per item cost more
than the rest of the data preparation and a tiny model's training step together.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ncf.bop import BopDataset, BopScene, GroundTruth, ModelInfo, images
from ncf.bop.records import TARGET_MIN_VISIB_FRACT
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh


@dataclass(frozen=True)
class Example:
    """One training instance and where its files are."""

    scene_id: int
    im_id: int
    gt_id: int
    K: np.ndarray
    """(3, 3) the image's camera intrinsics."""
    gt: GroundTruth
    bbox_obj: tuple[int, int, int, int] | None
    """[x, y, w, h] of the whole silhouette (occluded parts too), px (None without
    scene_gt_info)."""
    bbox_visib: tuple[int, int, int, int] | None
    """[x, y, w, h] of the visible part, px."""
    rgb: Path | None
    mask: Path | None
    mask_visib: Path | None
    scene_path: Path


@dataclass(frozen=True)
class TrainingObject:
    """One object a network is trained for: its mesh (mm), models_info entry and model file."""

    obj_id: int
    mesh: Mesh
    info: ModelInfo
    model_path: Path

    @property
    def radius(self) -> float:
        """Half the diameter, mm."""
        return self.info.diameter / 2.0


def visible_examples(scene: BopScene, obj_ids: set[int]) -> list[Example]:
    """The instances of ``obj_ids`` in ``scene`` visible enough to train on."""
    out = []
    for im_id, gts in sorted((scene.gt or {}).items()):
        infos = (scene.gt_info or {}).get(im_id)
        for gt_id, gt in enumerate(gts):
            info = infos[gt_id] if infos is not None else None
            if gt.obj_id not in obj_ids or (info and info.visib_fract < TARGET_MIN_VISIB_FRACT):
                continue
            out.append(Example(
                scene.scene_id, im_id, gt_id, scene.camera[im_id].K, gt,
                info.bbox_obj if info else None, info.bbox_visib if info else None,
                scene.image_path("rgb", im_id),
                scene.image_path("mask", im_id, gt_id),
                scene.image_path("mask_visib", im_id, gt_id), scene.path,
            ))  # fmt: skip
    return out


class InstanceSet(torch.utils.data.Dataset):
    """The training instances of ``obj_ids`` in ``split``; the base of every method's dataset.

    Item (epoch, i) must be a function of (seed, epoch, i) alone, so that training resumes
    exactly and DataLoader workers agree: :meth:`rng` gives that generator.
    """

    def __init__(self, root: str | Path, split: str, obj_ids: tuple[int, ...],
                 augment_images: bool | str = True, seed: int = 0) -> None:  # fmt: skip
        self.dataset = BopDataset(root)
        self.split = split
        infos = self.dataset.models_info("models")
        info_path = self.dataset.root / "models" / "models_info.json"
        for obj_id in obj_ids:
            if obj_id not in infos:
                raise DataError(info_path, f'"{obj_id}"', "unknown obj_id")
        self.objects = [
            TrainingObject(i, self.dataset.load_model(i), infos[i], self.dataset.model_path(i))
            for i in obj_ids
        ]
        self.obj_index = {o.obj_id: k for k, o in enumerate(self.objects)}
        # augment_images: False, True (the mild recipe) or a recipe's name (datasets.augment).
        self.augmentation = ("mild" if augment_images is True else augment_images) or None
        self.augment_images = self.augmentation is not None
        self.seed, self.epoch = seed, 0
        wanted = set(obj_ids)
        self.examples = [
            example
            for scene_id in self.dataset.scene_ids(split)
            for example in visible_examples(self.dataset.scene(split, scene_id), wanted)
        ]
        if not self.examples:
            ids = ", ".join(str(i) for i in obj_ids)
            why = f"no visible instance of obj_id {ids} in split {split!r}"
            raise DataError(self.dataset.split_path(split), None, why)

    def __len__(self) -> int:
        return len(self.examples)

    def key(self, key: int | tuple[int, int]) -> tuple[int, int]:
        """(epoch, index) of an item key: an index (of the current ``epoch``) or (epoch, index)
        — DataLoader workers hold copies of the dataset, so the epoch travels with the key."""
        return key if isinstance(key, tuple) else (self.epoch, key)

    def rng(self, epoch: int, index: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, epoch, index])

    def object_of(self, index: int) -> TrainingObject:
        return self.objects[self.obj_index[self.examples[index].gt.obj_id]]

    def source_rgb(self, index: int) -> np.ndarray:
        """(H, W, 3) uint8: example ``index``'s image as stored (its own camera)."""
        example = self.examples[index]
        if example.rgb is None:
            raise DataError(example.scene_path / "rgb", None, f"image {example.im_id} not found")
        return images.read_rgb(example.rgb)

    def depth_range(self, obj_id: int) -> tuple[float, float]:
        """(near, far) mm: the camera-Z range of ``obj_id``'s centre over the instances, widened
        by its radius — the query range full-image inference uses by default."""
        radius = self.objects[self.obj_index[obj_id]].radius
        z = [e.gt.cam_t_obj[2] for e in self.examples if e.gt.obj_id == obj_id]
        if not z:
            return (1.0, 2.0 * radius + 1.0)
        return max(float(min(z)) - radius, 1.0), float(max(z)) + radius
