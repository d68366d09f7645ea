"""What a BOP split's scenes look like, from its annotations alone (never its pixels).

Per annotated instance: its distance to the camera (mm), box size (√(w·h) of bbox_obj, px) and
visible fraction; per image: the number of annotated instances, and the camera's place relative
to the table the objects stand on — elevation above it, roll about the optical axis, distance to
the objects' centroid, and the spread of the objects over it. The table's normal is taken as the
mean z axis of the objects, which stands for "up" because BOP model frames are z-up and most
objects of the real test scenes stand upright on it (the share of instances within 15° of
upright is reported, so that the assumption can be checked).

These are the measures that :class:`ncf.synth.tabletop.TabletopConfig` is set from, and that
docs/usage.md ("The tabletop composition") compares between renders and photographs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncf.bop import BopDataset

#: Instances within this angle of the table normal count as upright.
UPRIGHT_DEG = 15.0
#: Below this share of upright instances the mean z axis is no table's normal: the per-image
#: camera measures are left empty.
MIN_UPRIGHT_SHARE = 0.5


@dataclass(frozen=True)
class SceneStatistics:
    """Measures of a split; each array holds one value per instance or per image.

    Attributes:
        distance_mm: (N,) camera-to-object-origin distance of each instance.
        box_px: (N',) √(w·h) of each instance's bbox_obj (instances with a box).
        visible_fraction: (N',) visib_fract of each instance with GT info.
        instances: (I,) annotated instances per image.
        elevation_deg: (I,) camera elevation above the table plane, per image.
        roll_deg: (I,) angle in the image between "up" (−y) and the table normal's projection.
        centroid_distance_mm: (I,) camera to the centroid of the image's objects.
        spread_mm: (I,) largest distance of an object from that centroid along the table.
        upright_share: share of instances whose z axis is within UPRIGHT_DEG of the normal.
    """

    distance_mm: np.ndarray
    box_px: np.ndarray
    visible_fraction: np.ndarray
    instances: np.ndarray
    elevation_deg: np.ndarray
    roll_deg: np.ndarray
    centroid_distance_mm: np.ndarray
    spread_mm: np.ndarray
    upright_share: float


def scene_statistics(root: str, split: str, obj_ids: set[int] | None = None) -> SceneStatistics:
    """The measures of every annotated instance (of ``obj_ids``) and image of a split.

    The per-image camera measures need two instances or more in the image; images with fewer
    are left out of them, and all images are when fewer than :data:`MIN_UPRIGHT_SHARE` of the
    instances stand upright (objects scattered in space stand on no table).
    """
    dataset = BopDataset(root)
    per_instance: dict[str, list[float]] = {"distance": [], "box": [], "visible": [], "tilt": []}
    per_image: dict[str, list[float]] = {
        "instances": [], "elevation": [], "roll": [], "centroid": [], "spread": []
    }  # fmt: skip
    for scene_id in dataset.scene_ids(split):
        scene = dataset.scene(split, scene_id)
        for im_id in scene.im_ids:
            gts = (scene.gt or {}).get(im_id, [])
            infos = (scene.gt_info or {}).get(im_id, [None] * len(gts))
            chosen = [
                (gt, info) for gt, info in zip(gts, infos, strict=True)
                if obj_ids is None or gt.obj_id in obj_ids
            ]  # fmt: skip
            per_image["instances"].append(len(chosen))
            for gt, info in chosen:
                per_instance["distance"].append(float(np.linalg.norm(gt.cam_t_obj)))
                if info is not None:
                    per_instance["visible"].append(info.visib_fract)
                    if info.bbox_obj is not None and info.bbox_obj[2] > 0:
                        per_instance["box"].append(
                            float(np.sqrt(info.bbox_obj[2] * info.bbox_obj[3]))
                        )
            if len(chosen) < 2:
                continue
            ups = np.array([np.asarray(gt.cam_R_obj)[:, 2] for gt, _ in chosen])
            normal = ups.mean(0)
            normal /= np.linalg.norm(normal)
            per_instance["tilt"] += list(np.degrees(np.arccos(np.clip(ups @ normal, -1, 1))))
            centres = np.array([np.asarray(gt.cam_t_obj, np.float64) for gt, _ in chosen])
            centroid = centres.mean(0)
            distance = float(np.linalg.norm(centroid))
            per_image["elevation"].append(
                float(np.degrees(np.arcsin(-centroid @ normal / distance)))
            )
            per_image["roll"].append(float(np.degrees(np.arctan2(normal[0], -normal[1]))))
            per_image["centroid"].append(distance)
            along = centres - centroid
            along -= (along @ normal)[:, None] * normal
            per_image["spread"].append(float(np.linalg.norm(along, axis=1).max()))
    tilt = np.asarray(per_instance["tilt"])
    upright = float((tilt <= UPRIGHT_DEG).mean()) if len(tilt) else float("nan")
    if not upright >= MIN_UPRIGHT_SHARE:  # no table to measure the camera against
        for key in ("elevation", "roll", "centroid", "spread"):
            per_image[key] = []
    return SceneStatistics(
        distance_mm=np.asarray(per_instance["distance"]),
        box_px=np.asarray(per_instance["box"]),
        visible_fraction=np.asarray(per_instance["visible"]),
        instances=np.asarray(per_image["instances"]),
        elevation_deg=np.asarray(per_image["elevation"]),
        roll_deg=np.asarray(per_image["roll"]),
        centroid_distance_mm=np.asarray(per_image["centroid"]),
        spread_mm=np.asarray(per_image["spread"]),
        upright_share=upright,
    )


def tabletop_options(stats: SceneStatistics, low: float = 0.05, high: float = 0.95) -> list[str]:
    """``ncf synth --composition tabletop`` options that cover the split's camera geometry: the
    ``low``–``high`` quantiles of its distance, elevation and roll, the spread as the cluster
    radius, and its instances per image as the targets (at least one)."""

    def pair(values: np.ndarray, digits: int = 0) -> str:
        a, b = np.quantile(values, [low, high])
        return f"{round(float(a), digits):g},{round(float(b), digits):g}"

    roll = float(np.quantile(np.abs(stats.roll_deg), high))
    count = np.quantile(stats.instances, [low, high])
    return [
        "--composition", "tabletop",
        "--tabletop-distance-mm", pair(stats.centroid_distance_mm, -1),
        "--tabletop-elevation-deg", pair(stats.elevation_deg),
        "--tabletop-roll-deg", f"{round(roll):g}",
        "--tabletop-cluster-radius-mm", pair(stats.spread_mm, -1),
        "--tabletop-targets", f"{max(1, int(count[0]))},{max(1, int(np.ceil(count[1])))}",
        "--tabletop-upright-share", f"{round(stats.upright_share, 2):g}",
    ]  # fmt: skip
