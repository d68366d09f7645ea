"""Where zoom-mode inference gets its 2D detections from: a BOP detections file, the GT boxes
(an oracle), or a trained detector (:mod:`ncf.methods.detector`). Each source gives an image's
detections, best first, and the seconds spent finding them that the caller's clock did not see
(a file's recorded detection time; 0 for a source that runs in this process) — both are part of
the image's time."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from ncf.bop import BopDataset
from ncf.bop.detections import Detection, by_image, load_detections


class DetectionSource(Protocol):
    """Detections of the objects in one image."""

    def detect(self, scene_id: int, im_id: int, rgb: np.ndarray, K: np.ndarray
               ) -> tuple[list[Detection], float]:  # fmt: skip
        """(detections best first, seconds spent elsewhere)."""
        ...


class FileDetections:
    """A BOP detections JSON file (e.g. BOP's default detections); its ``time`` per image is
    reported as the seconds spent."""

    def __init__(self, path: str | Path, dataset: BopDataset | None = None,
                 obj_ids: set[int] | None = None) -> None:  # fmt: skip
        self.path = Path(path)
        self.images = by_image(load_detections(self.path, obj_ids=obj_ids))

    def detect(self, scene_id, im_id, rgb, K) -> tuple[list[Detection], float]:
        found = self.images.get((scene_id, im_id), [])
        seconds = max((d.time for d in found), default=0.0)
        return list(found), max(seconds, 0.0)


class GtDetections:
    """The GT boxes of every instance (bbox_obj of scene_gt_info), score 1, the most visible
    first: an oracle row."""

    def __init__(self, dataset: BopDataset, split: str) -> None:
        self.dataset, self.split = dataset, split
        self._scene = None

    def detect(self, scene_id, im_id, rgb, K) -> tuple[list[Detection], float]:
        if self._scene is None or self._scene.scene_id != scene_id:
            self._scene = self.dataset.scene(self.split, scene_id)
        gts = (self._scene.gt or {}).get(im_id, [])
        infos = (self._scene.gt_info or {}).get(im_id, [])
        found = []
        for gt, info in sorted(zip(gts, infos, strict=False), key=lambda p: -p[1].visib_fract):
            box = info.bbox_obj
            if box is not None and box[2] > 0 and box[3] > 0:
                found.append(Detection(scene_id, im_id, gt.obj_id, tuple(map(float, box))))
        return found, 0.0
