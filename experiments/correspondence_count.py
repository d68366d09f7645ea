"""How many correspondences an inference setting keeps against the defaults: one object's run
through GT boxes on the first images of an ``ncf demo`` draw that show it (one zoom each, no
refinement, so both settings look through the same zooms), the sum over those images.

    OMP_NUM_THREADS=1 .venv/bin/python experiments/correspondence_count.py outputs/tune3/data \\
        test3 2 ncf/weights/box_ncf near_test=head

SETTING: ``field=value`` of ``InferenceConfig`` (numbers are read as such).
"""

from __future__ import annotations

import argparse
import dataclasses

from ncf.bop import BopDataset
from ncf.config import InferenceConfig
from ncf.inference.detections import GtDetections
from ncf.methods.registry import load_estimator


def setting(text: str) -> tuple[str, object]:
    name, _, value = text.partition("=")
    names = {f.name for f in dataclasses.fields(InferenceConfig)}
    if name not in names or not value:
        raise argparse.ArgumentTypeError(f"not FIELD=VALUE of InferenceConfig: {text}")
    for kind in (int, float):
        try:
            return name, kind(value)
        except ValueError:
            pass
    return name, value


def images_showing(data: BopDataset, split: str, obj_id: int):
    """(rgb, K, the object's GT boxes) of each image of ``split`` that shows ``obj_id``."""
    boxes_of = GtDetections(data, split)
    for scene_id in data.scene_ids(split):
        scene = data.scene(split, scene_id)
        for im_id in scene.im_ids:
            K = scene.camera[im_id].K
            boxes = [b for b in boxes_of.detect(scene_id, im_id, None, K)[0] if b.obj_id == obj_id]
            if boxes:  # GT boxes need no pixels: read only the images that show the object
                yield scene.load_rgb(im_id), K, boxes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("split")
    parser.add_argument("obj_id", type=int)
    parser.add_argument("run")
    parser.add_argument("setting", type=setting)
    parser.add_argument("--images", type=int, default=15)
    args = parser.parse_args()
    base = InferenceConfig(zoom_refine=0)
    configs = {"defaults": base, "=".join(map(str, args.setting)):
               dataclasses.replace(base, **dict([args.setting]))}  # fmt: skip
    estimators = {name: load_estimator(args.run, config=c) for name, c in configs.items()}
    data = BopDataset(args.dataset)
    counts = dict.fromkeys(estimators, 0)
    images = 0
    for rgb, K, boxes in images_showing(data, args.split, args.obj_id):
        for name, estimator in estimators.items():
            found = estimator.estimate(rgb, K, args.obj_id, boxes=boxes)
            counts[name] += sum(e.num_correspondences for e in found)
        images += 1
        if images == args.images:
            break
    (default, changed) = counts.values()
    print(f"obj {args.obj_id}, {images} images: " + ", ".join(f"{n} {c}" for n, c in counts.items())
          + f" ({changed / max(default, 1):.3f}×)")  # fmt: skip


if __name__ == "__main__":
    main()
