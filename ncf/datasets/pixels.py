"""Training examples of the full-image 2D-3D baselines: pixels of the reference image with the
object coordinates of the surface seen there and the GT mask (full for BL-full, visible for
BL-visib).

The image is remapped and augmented exactly as for NCF (:class:`ReferenceViews`). The
coordinates come from ray casting the object alone at its GT pose through the reference
camera's pixel centres (for an occluded pixel of the full mask: the object's own front surface);
the mask is the dataset's mask/ or mask_visib/ file, warped to the reference camera (nearest).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import torch

from ncf.bop import images
from ncf.datasets.examples import Example
from ncf.datasets.full_image import ReferenceViews, stack_items
from ncf.errors import DataError
from ncf.geometry.camera import pixel_centers, reference_homography, unproject
from ncf.geometry.reference import reference_K
from ncf.models.hourglass import image_tensor
from ncf.render.raycast import ObjectRaycaster

MaskKind = Literal["full", "visib"]


def read_instance_mask(example: Example, kind: MaskKind) -> np.ndarray:
    """(H, W) bool: the instance's full silhouette (mask/) or visible part (mask_visib/)."""
    path = example.mask_visib if kind == "visib" else example.mask
    if path is None:
        folder = "mask_visib" if kind == "visib" else "mask"
        why = f"image {example.im_id} (gt {example.gt_id}) not found"
        raise DataError(example.scene_path / folder, None, why)
    return images.read_mask(path)


def sample_pixels(mask: np.ndarray, n_mask: int, n_other: int, rng: np.random.Generator):
    """(uv (n, 2) pixel centres, in_mask (n,) bool): n_mask pixels of the mask (with repetition
    when it is small; none when it is empty) and the rest anywhere outside it."""
    centres = pixel_centers(*mask.shape).reshape(-1, 2)
    flat = mask.ravel()
    in_mask, others = np.flatnonzero(flat), np.flatnonzero(~flat)
    take_mask = rng.choice(in_mask, n_mask) if len(in_mask) else np.zeros(0, int)
    if len(others) == 0:
        others = np.flatnonzero(flat)
    take_other = rng.choice(others, n_other + n_mask - len(take_mask))
    chosen = np.concatenate([take_mask, take_other])
    return centres[chosen], flat[chosen]


@dataclass
class PixelBatch:
    """image (B, 3, H, W) in [-1, 1]; uv (B, N, 2) pixel centres of the network's image;
    coords_mm (B, N, 3) GT object coordinates (0 outside the mask); mask (B, N) 1 on the
    object; obj (B,) object index; index (B,)."""

    image: torch.Tensor
    uv: torch.Tensor
    coords_mm: torch.Tensor
    mask: torch.Tensor
    obj: torch.Tensor
    index: torch.Tensor

    def to(self, device: torch.device | str) -> PixelBatch:
        return PixelBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))


def collate_pixels(items: list[dict]) -> PixelBatch:
    return stack_items(items, PixelBatch)


class PixelExamples(ReferenceViews):
    """Full-image baseline examples: ``__getitem__`` gives the keys of :class:`PixelBatch`."""

    def __init__(self, *args, mask: MaskKind = "full", **kwargs) -> None:
        if mask not in ("full", "visib"):
            raise ValueError(f"mask must be full or visib, got {mask!r}")
        super().__init__(*args, **kwargs)
        self.mask = mask
        self.caster = ObjectRaycaster(self.obj.mesh)

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        view = self.view(key)
        example, rng, gt = view.example, view.rng, view.gt
        cam = self.model_cfg.camera
        K_ref = reference_K(cam)
        H = reference_homography(example.K, K_ref, view.roll)
        mask = read_instance_mask(example, self.mask).astype(np.uint8)
        mask_ref = cv2.warpPerspective(mask, H, (cam.width, cam.height),
                                       flags=cv2.INTER_NEAREST) > 0  # fmt: skip
        hits = self.caster.cast(gt.cam_R_obj, gt.cam_t_obj, K_ref, cam.width, cam.height)
        mask_ref &= hits.depth > 0  # no coordinates where the object's own surface is missed
        uv, inside = sample_pixels(mask_ref, self.sample_cfg.mask_pixels,
                                   self.sample_cfg.other_pixels, rng)  # fmt: skip
        cols, rows = uv[:, 0].astype(int), uv[:, 1].astype(int)
        depth = hits.depth[rows, cols].astype(np.float64)
        pts_cam = unproject(uv, np.where(depth > 0, depth, 1.0), K_ref)
        coords = (pts_cam - gt.cam_t_obj) @ gt.cam_R_obj  # Rᵀ(x − t) as rows
        coords[~inside] = 0.0
        return {
            "image": image_tensor(view.rgb),
            "uv": uv.astype(np.float32),
            "coords_mm": coords.astype(np.float32),
            "mask": inside.astype(np.float32),
            "obj": 0,
            "index": view.index,
        }
