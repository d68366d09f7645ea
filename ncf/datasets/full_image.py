"""Training examples of full-image NCF (the paper's): the image remapped to the fixed reference
camera, normalised, optionally turned about the optical axis and augmented, with the paper's
query points and their targets. 3D points and poses do not change with the remap (same camera
centre and axes); a camera roll turns them with the image."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ncf.bop import GroundTruth
from ncf.config import ModelConfig, SampleConfig
from ncf.datasets.augment import augment
from ncf.datasets.examples import Example, InstanceSet
from ncf.datasets.queries import PosedModel, sample_queries
from ncf.geometry.camera import camera_roll
from ncf.geometry.reference import reference_K, remap_to_reference
from ncf.models.hourglass import image_tensor


@dataclass
class ReferenceView:
    """One example's image in the reference camera (see :meth:`ReferenceViews.view`)."""

    index: int
    example: Example
    rng: np.random.Generator
    rgb: np.ndarray
    """(H_ref, W_ref, 3) uint8, remapped to the reference camera (and augmented)."""
    gt: GroundTruth
    """The pose in the reference camera (the example's GT, turned with the camera roll)."""
    roll: np.ndarray
    """(3, 3) the camera roll applied (identity without roll augmentation)."""


class ReferenceViews(InstanceSet):
    """Instances of one object seen through the reference camera of ``model_cfg``."""

    def __init__(self, root: str | Path, split: str, obj_id: int, model_cfg: ModelConfig,
                 sample_cfg: SampleConfig | None = None, augment_images: bool | str = True,
                 seed: int = 0, roll_deg: float = 0.0) -> None:  # fmt: skip
        super().__init__(root, split, (obj_id,), augment_images, seed)
        self.model_cfg, self.sample_cfg = model_cfg, sample_cfg or SampleConfig()
        self.roll_deg = roll_deg

    @property
    def obj(self):
        """The one object (a :class:`ncf.datasets.examples.TrainingObject`)."""
        return self.objects[0]

    def view(self, key: int | tuple[int, int]) -> ReferenceView:
        """The image of example ``key`` remapped to the reference camera and augmented — with
        ``roll_deg`` > 0 also turned about the optical axis by a uniform angle in ±roll_deg, the
        GT pose turned with it (an exact re-rendering: the camera only turns about its
        centre)."""
        epoch, index = self.key(key)
        example = self.examples[index]
        rng = self.rng(epoch, index)
        roll = np.eye(3)
        if self.roll_deg > 0:
            roll = camera_roll(np.deg2rad(rng.uniform(-self.roll_deg, self.roll_deg)))
        rgb = remap_to_reference(self.source_rgb(index), example.K, self.model_cfg.camera, roll)
        if self.augment_images:
            rgb = augment(rgb, rng, self.augmentation)
        gt = example.gt
        gt = GroundTruth(gt.obj_id, roll @ gt.cam_R_obj, roll @ gt.cam_t_obj)
        return ReferenceView(index, example, rng, rgb, gt, roll)


@dataclass
class FieldBatch:
    """image (B, 3, H, W) in [-1, 1]; pts_cam (B, N, 3) mm; coords_mm (B, N, 3) GT object
    coordinates; sdf (B, N) mm; obj (B,) object index; index (B,) example index."""

    image: torch.Tensor
    pts_cam: torch.Tensor
    coords_mm: torch.Tensor
    sdf: torch.Tensor
    obj: torch.Tensor
    index: torch.Tensor

    def to(self, device: torch.device | str) -> FieldBatch:
        return FieldBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))


def stack_items(items: list[dict], cls):
    """A batch of ``cls`` from per-example dicts with one key per field."""
    return cls(*(torch.stack([torch.as_tensor(i[f]) for i in items])
                 for f in cls.__dataclass_fields__))  # fmt: skip


def collate_fields(items: list[dict]) -> FieldBatch:
    return stack_items(items, FieldBatch)


class NcfExamples(ReferenceViews):
    """Full-image NCF training examples: ``__getitem__`` gives the keys of :class:`FieldBatch`."""

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        view = self.view(key)
        posed = PosedModel(self.obj.mesh, view.gt.cam_R_obj, view.gt.cam_t_obj)
        cam = self.model_cfg.camera
        q = sample_queries(posed, self.obj.radius, reference_K(cam), cam.width, cam.height,
                           self.sample_cfg, view.rng)  # fmt: skip
        return {
            "image": image_tensor(view.rgb),
            "pts_cam": q.pts_cam.astype(np.float32),
            "coords_mm": q.coords_obj.astype(np.float32),
            "sdf": q.sdf.astype(np.float32),
            "obj": 0,
            "index": view.index,
        }
