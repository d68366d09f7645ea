"""Training examples for one object from any BOP split (our synth output or real train_pbr).

Each example is one visible GT instance: the image remapped to the fixed reference camera
(DESIGN.md §2), normalised to [-1, 1], optionally augmented (contrast, brightness, sharpness,
colour, blur), with the paper's query points and their targets. 3D points and poses do not change
with the remap (same camera centre and axes), only K does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ncf.bop import BopDataset, BopScene, GroundTruth, images
from ncf.config import ModelConfig, SampleConfig
from ncf.datasets.augment import augment
from ncf.datasets.queries import PosedModel, sample_queries
from ncf.errors import DataError
from ncf.geometry.camera import camera_roll
from ncf.geometry.reference import reference_K, remap_to_reference

MIN_VISIB_FRACT = 0.1  # instances less visible than this are skipped (as the BOP targets)


@dataclass(frozen=True)
class Example:
    """What one training example needs of its scene, read once when the dataset is built (a
    scene's JSON files hold every image's cameras and GT: parsing them per item cost more than
    the rest of the data preparation and the tiny model's training step together)."""

    scene_id: int
    im_id: int
    gt_id: int
    K: np.ndarray
    """(3, 3) the image's camera intrinsics."""
    gt: GroundTruth
    rgb: Path | None
    mask: Path | None
    mask_visib: Path | None
    scene_path: Path


@dataclass
class View:
    """One training example's image and where it came from (see ObjectInstances.view)."""

    index: int
    example: Example
    rng: np.random.Generator
    rgb: np.ndarray
    """(H_ref, W_ref, 3) uint8, remapped to the reference camera (and augmented)."""
    gt: GroundTruth
    """The pose in the reference camera (the example's GT, turned with the camera roll)."""
    roll: np.ndarray
    """(3, 3) the camera roll applied (identity without roll augmentation)."""


@dataclass
class Batch:
    """image (B, 3, H, W) in [-1, 1]; pts_cam (B, N, 3) mm; coords_mm (B, N, 3) GT object
    coordinates; sdf (B, N) mm; index (B,) of the examples."""

    image: torch.Tensor
    pts_cam: torch.Tensor
    coords_mm: torch.Tensor
    sdf: torch.Tensor
    index: torch.Tensor

    def to(self, device: torch.device | str) -> Batch:
        return Batch(
            *(
                t.to(device)
                for t in (self.image, self.pts_cam, self.coords_mm, self.sdf, self.index)
            )
        )


def collate(items: list[dict]) -> Batch:
    return Batch(
        image=torch.stack([torch.from_numpy(i["image"]) for i in items]),
        pts_cam=torch.stack([torch.from_numpy(i["pts_cam"]) for i in items]),
        coords_mm=torch.stack([torch.from_numpy(i["coords_mm"]) for i in items]),
        sdf=torch.stack([torch.from_numpy(i["sdf"]) for i in items]),
        index=torch.tensor([i["index"] for i in items]),
    )


class ObjectInstances(torch.utils.data.Dataset):
    """The visible instances of ``obj_id`` in ``split``; item i is reproducible from (seed, i,
    epoch) so that training resumes exactly and DataLoader workers agree."""

    def __init__(
        self,
        root: str | Path,
        split: str,
        obj_id: int,
        model_cfg: ModelConfig,
        sample_cfg: SampleConfig | None = None,
        augment_images: bool = True,
        seed: int = 0,
        roll_deg: float = 0.0,
    ) -> None:
        self.dataset = BopDataset(root)
        infos = self.dataset.models_info("models")
        if obj_id not in infos:
            raise DataError(
                self.dataset.root / "models" / "models_info.json", f'"{obj_id}"', "unknown obj_id"
            )
        self.obj_id, self.split = obj_id, split
        self.model_cfg, self.sample_cfg = model_cfg, sample_cfg or SampleConfig()
        self.augment_images, self.seed, self.epoch = augment_images, seed, 0
        self.roll_deg = roll_deg
        self.mesh = self.dataset.load_model(obj_id)
        self.radius = infos[obj_id].diameter / 2.0
        self.examples = [
            example
            for scene_id in self.dataset.scene_ids(split)
            for example in _visible_examples(self.dataset.scene(split, scene_id), obj_id)
        ]
        if not self.examples:
            why = f"no visible instance of obj_id {obj_id} in split {split!r}"
            raise DataError(self.dataset.split_path(split), None, why)

    @property
    def items(self) -> list[tuple[int, int, int]]:
        """(scene_id, im_id, gt_id) of every example."""
        return [(e.scene_id, e.im_id, e.gt_id) for e in self.examples]

    def __len__(self) -> int:
        return len(self.examples)

    def view(self, key: int | tuple[int, int]) -> View:
        """The image of example ``key`` (index, or (epoch, index)) remapped to the reference
        camera and augmented — with ``roll_deg`` > 0 also turned about the optical axis by a
        uniform angle in ±roll_deg, the GT pose turned with it (an exact re-rendering: the
        camera only turns about its centre) — with its GT and the example's random generator."""
        epoch, index = key if isinstance(key, tuple) else (self.epoch, key)
        example = self.examples[index]
        rng = np.random.default_rng([self.seed, epoch, index])
        roll = np.eye(3)
        if self.roll_deg > 0:
            roll = camera_roll(np.deg2rad(rng.uniform(-self.roll_deg, self.roll_deg)))
        rgb = remap_to_reference(self.source_rgb(index), example.K, self.model_cfg.camera, roll)
        if self.augment_images:
            rgb = augment(rgb, rng)
        gt = example.gt
        gt = GroundTruth(gt.obj_id, roll @ gt.cam_R_obj, roll @ gt.cam_t_obj)
        return View(index, example, rng, rgb, gt, roll)

    def source_rgb(self, index: int) -> np.ndarray:
        """(H, W, 3) uint8: example ``index``'s image as stored (its own camera, no remap)."""
        example = self.examples[index]
        if example.rgb is None:
            raise DataError(example.scene_path / "rgb", None, f"image {example.im_id} not found")
        return images.read_rgb(example.rgb)

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        """Example ``key`` = index (of the current ``epoch``) or (epoch, index): DataLoader
        workers hold copies of the dataset, so the epoch travels with the key."""
        view = self.view(key)
        rng, rgb, gt = view.rng, view.rgb, view.gt
        posed = PosedModel(self.mesh, gt.cam_R_obj, gt.cam_t_obj)
        cam = self.model_cfg.camera
        q = sample_queries(posed, self.radius, reference_K(self.model_cfg.camera), cam.width, cam.height,
                           self.sample_cfg, rng)  # fmt: skip
        image = rgb.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1.0
        return {
            "image": np.ascontiguousarray(image),
            "pts_cam": q.pts_cam.astype(np.float32),
            "coords_mm": q.coords_obj.astype(np.float32),
            "sdf": q.sdf.astype(np.float32),
            "index": view.index,
        }


def _visible_examples(scene: BopScene, obj_id: int) -> list[Example]:
    """The instances of ``obj_id`` in ``scene`` visible enough to train on (MIN_VISIB_FRACT;
    all of them when the scene has no GT info)."""
    out = []
    for im_id, gts in (scene.gt or {}).items():
        infos = (scene.gt_info or {}).get(im_id)
        for gt_id, gt in enumerate(gts):
            hidden = infos is not None and infos[gt_id].visib_fract < MIN_VISIB_FRACT
            if gt.obj_id != obj_id or hidden:
                continue
            out.append(Example(
                scene.scene_id, im_id, gt_id, scene.camera[im_id].K, gt,
                scene.image_path("rgb", im_id), scene.image_path("mask", im_id, gt_id),
                scene.image_path("mask_visib", im_id, gt_id), scene.path,
            ))  # fmt: skip
    return out
