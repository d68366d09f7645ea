"""A grid of a split's images with their GT masks drawn on: ``ncf preview``."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ncf.bop import BopDataset
from ncf.bop.images import write_rgb

_PALETTE = np.array(
    [[230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48],
     [145, 30, 180], [70, 240, 240], [240, 50, 230], [210, 245, 60], [250, 190, 212]],
    np.uint8,
)  # fmt: skip


def overlay_masks(
    rgb: np.ndarray, masks: list[np.ndarray], visible: list[np.ndarray]
) -> np.ndarray:
    """(H, W, 3) uint8: visible parts tinted per instance, full silhouettes outlined."""
    out = rgb.astype(np.float32)
    for i, (full, vis) in enumerate(zip(masks, visible, strict=True)):
        color = _PALETTE[i % len(_PALETTE)].astype(np.float32)
        out[vis] = 0.55 * out[vis] + 0.45 * color
        contours, _ = cv2.findContours(
            full.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
        )
        canvas = np.ascontiguousarray(out)
        cv2.drawContours(canvas, contours, -1, tuple(float(c) for c in color), 1)
        out = canvas
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def preview_grid(
    dataset_root: str | Path, split: str, count: int = 8, columns: int = 4, cell_width: int = 320
) -> np.ndarray:
    """(rows·h, columns·w·2, 3) uint8: for each of the first ``count`` views, the image and the
    image with its masks (visible part tinted, full silhouette outlined)."""
    ds = BopDataset(dataset_root)
    cells = []
    for scene_id in ds.scene_ids(split):
        scene = ds.scene(split, scene_id)
        for im_id in scene.im_ids:
            if len(cells) >= count:
                break
            rgb = scene.load_rgb(im_id)
            if rgb is None:
                continue
            gts = (scene.gt or {}).get(im_id, [])
            full = [scene.load_mask(im_id, g) for g in range(len(gts))]
            vis = [scene.load_mask(im_id, g, visible=True) for g in range(len(gts))]
            pairs = [
                (f, v) for f, v in zip(full, vis, strict=True) if f is not None and v is not None
            ]
            marked = overlay_masks(rgb, [p[0] for p in pairs], [p[1] for p in pairs])
            h = round(rgb.shape[0] * cell_width / rgb.shape[1])
            cells.append(
                np.concatenate(
                    [
                        cv2.resize(im, (cell_width, h), interpolation=cv2.INTER_AREA)
                        for im in (rgb, marked)
                    ],
                    axis=1,
                )
            )
    if not cells:
        raise ValueError(f"no images in split {split!r} of {dataset_root}")
    h, w = cells[0].shape[:2]
    rows = (len(cells) + columns - 1) // columns
    grid = np.full((rows * h, min(columns, len(cells)) * w, 3), 255, np.uint8)
    for i, cell in enumerate(cells):
        r, c = divmod(i, columns)
        grid[r * h : (r + 1) * h, c * w : (c + 1) * w] = cell[:h, :w]
    return grid


def write_preview(path: str | Path, grid: np.ndarray) -> None:
    write_rgb(path, grid)
