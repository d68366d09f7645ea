"""Training examples of the 2D-3D baseline: pixels of the reference image with the object
coordinates of the surface seen there and the GT mask (full for BL-full, visible for BL-visib).

The image is remapped and augmented exactly as for NCF (:class:`ObjectInstances`). The
coordinates come from ray casting the object alone at its GT pose through the reference
camera's pixel centres (for an occluded pixel of the full mask: the object's own front surface);
the mask is the dataset's mask/ or mask_visib/ file, warped to the reference camera (nearest).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from ncf.bop import images
from ncf.datasets.instances import ObjectInstances
from ncf.errors import DataError
from ncf.geometry.camera import pixel_centers, reference_homography, unproject
from ncf.geometry.reference import reference_K
from ncf.render.raycast import raycast

MASKS = ("full", "visib")


class PixelInstances(ObjectInstances):
    """Items: image (3, H, W), uv (N, 2) reference pixel centres, coords_mm (N, 3), mask (N,)."""

    def __init__(self, *args, mask: str = "full", **kwargs) -> None:
        if mask not in MASKS:
            raise ValueError(f"mask must be one of {MASKS}, got {mask!r}")
        super().__init__(*args, **kwargs)
        self.mask = mask

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        view = self.view(key)
        example, rng, rgb, gt = view.example, view.rng, view.rgb, view.gt
        mask_path = example.mask_visib if self.mask == "visib" else example.mask
        if mask_path is None:
            folder = "mask_visib" if self.mask == "visib" else "mask"
            why = f"image {example.im_id} (gt {example.gt_id}) not found"
            raise DataError(example.scene_path / folder, None, why)
        mask = images.read_mask(mask_path)
        K = example.K
        cam = self.model_cfg.camera
        H = reference_homography(K, reference_K(self.model_cfg.camera), view.roll)
        mask_ref = cv2.warpPerspective(mask.astype(np.uint8), H, (cam.width, cam.height),
                                       flags=cv2.INTER_NEAREST) > 0  # fmt: skip
        hits = raycast([self.mesh], [(gt.cam_R_obj, gt.cam_t_obj)], reference_K(self.model_cfg.camera),
                       cam.width, cam.height)  # fmt: skip
        mask_ref &= hits.depth > 0  # no coordinates where the object's own surface is missed
        uv, inside = _sample_pixels(mask_ref, self.sample_cfg.mask_pixels,
                                    self.sample_cfg.other_pixels, rng)  # fmt: skip
        cols, rows = uv[:, 0].astype(int), uv[:, 1].astype(int)
        depth = hits.depth[rows, cols].astype(np.float64)
        pts_cam = unproject(uv, np.where(depth > 0, depth, 1.0), reference_K(self.model_cfg.camera))
        coords = (pts_cam - gt.cam_t_obj) @ gt.cam_R_obj  # Rᵀ(x − t) as rows
        coords[~inside] = 0.0
        image = rgb.astype(np.float32).transpose(2, 0, 1) / 127.5 - 1.0
        return {
            "image": np.ascontiguousarray(image),
            "uv": uv.astype(np.float32),
            "coords_mm": coords.astype(np.float32),
            "mask": inside.astype(np.float32),
            "index": view.index,
        }


def _sample_pixels(mask: np.ndarray, n_mask: int, n_other: int, rng: np.random.Generator):
    """(uv (n, 2) pixel centres, in_mask (n,) bool): n_mask pixels of the mask (with repetition
    when it is small; none when it is empty) and the rest anywhere outside it."""
    centres = pixel_centers(*mask.shape).reshape(-1, 2)
    flat = mask.ravel()
    in_mask, others = np.flatnonzero(flat), np.flatnonzero(~flat)
    take_mask = rng.choice(in_mask, n_mask) if len(in_mask) else np.zeros(0, int)
    take_other = rng.choice(others, n_other + n_mask - len(take_mask))
    chosen = np.concatenate([take_mask, take_other])
    return centres[chosen], flat[chosen]


@dataclass
class PixelBatch:
    """image (B, 3, H, W) in [-1, 1]; uv (B, N, 2) reference pixel centres; coords_mm (B, N, 3)
    GT object coordinates (0 outside the mask); mask (B, N) 1 on the object; index (B,)."""

    image: torch.Tensor
    uv: torch.Tensor
    coords_mm: torch.Tensor
    mask: torch.Tensor
    index: torch.Tensor

    def to(self, device: torch.device | str) -> PixelBatch:
        return PixelBatch(
            *(t.to(device) for t in (self.image, self.uv, self.coords_mm, self.mask, self.index))
        )


def collate_pixels(items: list[dict]) -> PixelBatch:
    def stack(key: str) -> torch.Tensor:
        return torch.stack([torch.from_numpy(i[key]) for i in items])

    return PixelBatch(stack("image"), stack("uv"), stack("coords_mm"), stack("mask"),
                      torch.tensor([i["index"] for i in items]))  # fmt: skip
