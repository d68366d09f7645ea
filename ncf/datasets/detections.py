"""Training examples of the 2D detector: whole images with a heatmap of box centres per object.

Each example is one image of the split, scaled (aspect kept, padded) to the detector's input,
randomly rescaled and shifted (a camera nearer or farther, an object anywhere) and
photometrically augmented. Boxes are the GT's whole silhouettes (bbox_obj, occluded parts too):
their centre and size are what a zoom needs. Instances at least as visible as the BOP'19 targets
are positives; less visible ones only soften the negatives around them (no penalty for finding
them, none for missing them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from ncf.bop import images
from ncf.bop.records import TARGET_MIN_VISIB_FRACT
from ncf.config import DetectorConfig
from ncf.datasets.augment import augment
from ncf.datasets.examples import InstanceSet
from ncf.datasets.full_image import stack_items
from ncf.errors import DataError
from ncf.models.detector import STRIDE
from ncf.models.hourglass import image_tensor

MAX_BOXES = 32
"""GT boxes per image kept in a batch (for validation)."""
SCALE_JITTER = (0.8, 1.25)
SHIFT_JITTER = 0.15
"""Training images are rescaled by a factor in SCALE_JITTER and shifted by up to this share of
the input size."""


@dataclass(frozen=True)
class ImageBoxes:
    """One image and its GT boxes [x, y, w, h] (px), object indices and visible fractions."""

    scene_id: int
    im_id: int
    rgb: Path
    boxes: np.ndarray
    obj: np.ndarray
    visib: np.ndarray


def letterbox(width: int, height: int, cfg: DetectorConfig) -> tuple[float, float, float]:
    """(scale, x offset, y offset): image pixel u → scale · u + offset in the network's input."""
    scale = min(cfg.width / width, cfg.height / height)
    return scale, (cfg.width - scale * width) / 2.0, (cfg.height - scale * height) / 2.0


def warp_to_input(rgb: np.ndarray, scale: float, dx: float, dy: float, cfg: DetectorConfig):
    """(H_in, W_in, 3) uint8: the image under u → scale · u + (dx, dy) (pixel corners on
    integers, so OpenCV's centre convention needs the half-pixel terms)."""
    shift = 0.5 * (scale - 1.0)  # (u + 0.5)·s + d − 0.5 in OpenCV's integer-centre pixels
    M = np.array([[scale, 0.0, dx + shift], [0.0, scale, dy + shift]])
    return cv2.warpAffine(rgb, M, (cfg.width, cfg.height), flags=cv2.INTER_AREA
                          if scale < 1 else cv2.INTER_LINEAR)  # fmt: skip


@dataclass
class DetectorBatch:
    """image (B, 3, H, W) in [-1, 1]; heat (B, K, h, w); size, offset (B, 2, h, w); mask
    (B, h, w) centre cells; boxes (B, MAX_BOXES, 4) network-input px; box_obj (B, MAX_BOXES)
    object index (−1: none); index (B,)."""

    image: torch.Tensor
    heat: torch.Tensor
    size: torch.Tensor
    offset: torch.Tensor
    mask: torch.Tensor
    boxes: torch.Tensor
    box_obj: torch.Tensor
    index: torch.Tensor

    def to(self, device) -> DetectorBatch:
        return DetectorBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))


def collate_detections(items: list[dict]) -> DetectorBatch:
    return stack_items(items, DetectorBatch)


class DetectorExamples(InstanceSet):
    """The images of ``split`` holding a visible instance of ``obj_ids`` (its ``examples`` stay
    the instances, its items are the images); item (epoch, i) is a function of
    (seed, epoch, i)."""

    def __init__(self, root: str | Path, split: str, obj_ids: tuple[int, ...],
                 cfg: DetectorConfig, augment_images: bool | str = True, seed: int = 0,
                 ) -> None:  # fmt: skip
        super().__init__(root, split, obj_ids, augment_images, seed)
        self.cfg = cfg
        self.images = self._read(split)
        if not self.images:
            why = f"no visible instance of obj_id {', '.join(map(str, obj_ids))} in {split!r}"
            raise DataError(self.dataset.split_path(split), None, why)
        self._decoded: dict[Path, np.ndarray] = {}

    def _read(self, split: str) -> list[ImageBoxes]:
        out = []
        for scene_id in self.dataset.scene_ids(split):
            scene = self.dataset.scene(split, scene_id)
            for im_id, gts in sorted((scene.gt or {}).items()):
                infos = (scene.gt_info or {}).get(im_id)
                rgb = scene.image_path("rgb", im_id)
                if infos is None or rgb is None:
                    continue
                rows = [
                    (self.obj_index[g.obj_id], i.bbox_obj, i.visib_fract)
                    for g, i in zip(gts, infos, strict=True)
                    if g.obj_id in self.obj_index and i.bbox_obj and i.bbox_obj[2] > 0
                ]
                if not any(v >= TARGET_MIN_VISIB_FRACT for _, _, v in rows):
                    continue
                out.append(ImageBoxes(
                    scene_id, im_id, rgb,
                    np.array([r[1] for r in rows], np.float64).reshape(-1, 4),
                    np.array([r[0] for r in rows], np.int64),
                    np.array([r[2] for r in rows], np.float64),
                ))  # fmt: skip
        return out

    def __len__(self) -> int:
        return len(self.images)

    def image_rgb(self, index: int) -> np.ndarray:
        """Image ``index`` (of the images, not the instances), decoded once and kept."""
        path = self.images[index].rgb
        if path not in self._decoded:
            self._decoded[path] = images.read_rgb(path)
        return self._decoded[path]

    def __getitem__(self, key: int | tuple[int, int]) -> dict:
        epoch, index = key if isinstance(key, tuple) else (self.epoch, key)
        record = self.images[index]
        rng = np.random.default_rng([self.seed, epoch, index])
        rgb = self.image_rgb(index)
        cfg = self.cfg
        scale, dx, dy = letterbox(rgb.shape[1], rgb.shape[0], cfg)
        if self.augment_images:
            factor = rng.uniform(*SCALE_JITTER)
            dx = dx * factor + rng.uniform(-SHIFT_JITTER, SHIFT_JITTER) * cfg.width
            dy = dy * factor + rng.uniform(-SHIFT_JITTER, SHIFT_JITTER) * cfg.height
            scale *= factor
        image = warp_to_input(rgb, scale, dx, dy, cfg)
        if self.augment_images:
            image = augment(image, rng, self.augmentation)
        boxes = record.boxes * scale + np.array([dx, dy, 0.0, 0.0])
        targets = centre_targets(boxes, record.obj, record.visib, len(self.objects), cfg)
        padded = np.zeros((MAX_BOXES, 4), np.float32)
        box_obj = np.full(MAX_BOXES, -1, np.int64)
        keep = np.flatnonzero(record.visib >= TARGET_MIN_VISIB_FRACT)[:MAX_BOXES]
        padded[: len(keep)], box_obj[: len(keep)] = boxes[keep], record.obj[keep]
        return {"image": image_tensor(image), **targets, "boxes": padded, "box_obj": box_obj,
                "index": index}  # fmt: skip


def centre_targets(boxes: np.ndarray, obj: np.ndarray, visib: np.ndarray, num_objects: int,
                   cfg: DetectorConfig) -> dict[str, np.ndarray]:  # fmt: skip
    """Heatmap, size, offset and centre-mask targets at stride 4 for boxes (M, 4) in the
    network's input pixels (see the module docstring)."""
    h, w = cfg.height // STRIDE, cfg.width // STRIDE
    heat = np.zeros((num_objects, h, w), np.float32)
    size = np.zeros((2, h, w), np.float32)
    offset = np.zeros((2, h, w), np.float32)
    mask = np.zeros((h, w), np.float32)
    ys, xs = np.mgrid[0:h, 0:w]
    for (x, y, bw, bh), k, fract in zip(boxes, obj, visib, strict=True):
        cx, cy = (x + bw / 2.0) / STRIDE, (y + bh / 2.0) / STRIDE
        col, row = int(np.floor(cx)), int(np.floor(cy))
        if not (0 <= col < w and 0 <= row < h) or bw < 1 or bh < 1:
            continue
        sigma = max(cfg.sigma * np.hypot(bw, bh) / STRIDE, 0.7)
        blob = np.exp(-((xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2) / (2 * sigma**2))
        if fract < TARGET_MIN_VISIB_FRACT:  # soften the negatives only
            heat[k] = np.maximum(heat[k], 0.99 * blob)
            continue
        heat[k] = np.maximum(heat[k], blob)
        heat[k, row, col] = 1.0
        size[:, row, col] = np.log([bw, bh])
        offset[:, row, col] = (cx - col, cy - row)
        mask[row, col] = 1.0
    return {"heat": heat, "size": size, "offset": offset, "mask": mask}
