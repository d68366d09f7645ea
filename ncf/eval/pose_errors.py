"""Per-estimate errors as bop_toolkit's eval_calc_errors.py computes them (docs/evaluation.md §5).

Only (scene, image, object) triples of the targets are evaluated; of their estimates the
``inst_count`` best by score are kept (stable sort, so ties keep file order); each is compared
with every GT instance of its object in the image. Shortcuts: VSD is 1 when the bounding-sphere
projections do not overlap; MSSD/ADD/ADI are +inf when the translations are at least a diameter
apart; MSPD has none.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from ncf.bop import BopDataset, BopScene, ModelInfo, Target
from ncf.bop.results import Estimate
from ncf.eval import metrics
from ncf.eval.params import MAX_SYM_DISC_STEP, VSD_TAUS
from ncf.geometry.camera import depth_to_distance
from ncf.geometry.symmetry import symmetry_transforms

ERROR_TYPES = ("vsd", "mssd", "mspd", "add", "adi", "re", "te")


@dataclass
class EstimateErrors:
    """Errors of one kept estimate against every GT instance of its object in the image.

    Attributes:
        errors: {error type: {gt_id: [values]}} — VSD has one value per τ, the others one.
        gt_visib_fracts: {gt_id: visib_fract} from scene_gt_info.
    """

    scene_id: int
    im_id: int
    obj_id: int
    est_id: int
    score: float
    errors: dict[str, dict[int, list[float]]] = field(default_factory=dict)
    gt_visib_fracts: dict[int, float] = field(default_factory=dict)


def kept_estimates(
    estimates: Iterable[Estimate], targets: list[Target]
) -> dict[tuple[int, int, int], list[Estimate]]:
    """{(scene, im, obj): the inst_count best estimates} for every target (n_top = −1)."""
    grouped: dict[tuple[int, int, int], list[Estimate]] = defaultdict(list)
    for est in estimates:
        grouped[(est.scene_id, est.im_id, est.obj_id)].append(est)
    out = {}
    for t in targets:
        key = (t.scene_id, t.im_id, t.obj_id)
        ranked = sorted(grouped.get(key, []), key=lambda e: -e.score)  # stable: ties keep order
        out[key] = ranked[: t.inst_count]
    return out


def compute_errors(
    dataset: BopDataset,
    split: str,
    estimates: list[Estimate],
    targets: list[Target],
    error_types: Iterable[str],
    width: int,
    height: int,
    vsd_delta: float,
    progress: Callable[[int, int], None] = lambda done, total: None,
    scenes: dict[int, BopScene] | None = None,
) -> list[EstimateErrors]:
    """Errors of every kept estimate (see the module docstring).

    Args:
        dataset: the BOP dataset; models come from ``models_eval``.
        width, height: the dataset's nominal image size (the VSD render canvas).
        vsd_delta: VSD's δ in mm.
        progress: called with (images done, images total).
        scenes: the scenes of the targets when the caller has loaded them already.
    """
    error_types = list(error_types)
    infos = dataset.models_info("models_eval")
    models: dict[int, tuple] = {}
    kept = kept_estimates(estimates, targets)
    by_image: dict[tuple[int, int], list[int]] = defaultdict(list)
    for t in targets:
        by_image[(t.scene_id, t.im_id)].append(t.obj_id)
    out: list[EstimateErrors] = []
    loaded = scenes or {}
    images = sorted(by_image)
    for done, (scene_id, im_id) in enumerate(images):
        if scene_id not in loaded:
            loaded[scene_id] = dataset.scene(split, scene_id)
        scene = loaded[scene_id]
        camera = scene.camera[im_id]
        gts = scene.gt[im_id]
        visib = {i: info.visib_fract for i, info in enumerate((scene.gt_info or {}).get(im_id, []))}
        dist_test = None
        renderer = metrics.DepthRenderer(width, height)
        for obj_id in sorted(set(by_image[(scene_id, im_id)])):
            if obj_id not in models:
                models[obj_id] = _model(dataset, obj_id, infos[obj_id])
            mesh, pts, syms, diameter = models[obj_id]
            for est_id, est in enumerate(kept[(scene_id, im_id, obj_id)]):
                record = EstimateErrors(scene_id, im_id, obj_id, est_id, est.score)
                for gt_id, gt in enumerate(gts):
                    if gt.obj_id != obj_id:
                        continue
                    record.gt_visib_fracts[gt_id] = visib.get(gt_id, 1.0)
                    for err in error_types:
                        if err == "vsd" and dist_test is None:
                            dist_test = depth_to_distance(scene.load_depth(im_id), camera.K)
                        value = _error(
                            err, est, gt, camera.K, mesh, pts, syms, diameter, dist_test,
                            vsd_delta, renderer, (gt_id,),
                        )  # fmt: skip
                        record.errors.setdefault(err, {})[gt_id] = value
                out.append(record)
        progress(done + 1, len(images))
    return out


def _model(dataset: BopDataset, obj_id: int, info: ModelInfo):
    mesh = dataset.load_model(obj_id, "models_eval")
    syms = symmetry_transforms(info, MAX_SYM_DISC_STEP)
    return mesh, mesh.vertices, syms, info.diameter


def _error(err, est, gt, K, mesh, pts, syms, diameter, dist_test, delta, renderer, gt_key):
    R_e, t_e, R_g, t_g = est.cam_R_obj, est.cam_t_obj, gt.cam_R_obj, gt.cam_t_obj
    if err == "vsd":
        if not _spheres_overlap(diameter / 2.0, t_e, t_g):
            return [1.0] * len(VSD_TAUS)
        return metrics.vsd(
            R_e, t_e, R_g, t_g, dist_test, K, delta, VSD_TAUS, diameter, mesh, renderer, gt_key
        )
    if err in ("mssd", "add", "adi") and np.linalg.norm(t_e - t_g) >= diameter:
        return [math.inf]
    if err == "mssd":
        return [metrics.mssd(R_e, t_e, R_g, t_g, pts, syms)]
    if err == "mspd":
        return [metrics.mspd(R_e, t_e, R_g, t_g, K, pts, syms)]
    if err == "add":
        return [metrics.add(R_e, t_e, R_g, t_g, pts)]
    if err == "adi":
        return [metrics.adi(R_e, t_e, R_g, t_g, pts)]
    if err == "re":
        return [metrics.re(R_e, R_g)]
    if err == "te":
        return [metrics.te(t_e, t_g)]
    raise ValueError(f"unknown error type {err!r}; choose from {ERROR_TYPES}")


def _spheres_overlap(radius: float, t_e: np.ndarray, t_g: np.ndarray) -> bool:
    """misc.overlapping_sphere_projections: do the projections of the bounding spheres meet?"""
    if t_e[2] == 0 or t_g[2] == 0:
        return False
    distance = np.linalg.norm(t_e[:2] / t_e[2] - t_g[:2] / t_g[2])
    return bool(distance < radius * (1.0 / t_e[2] + 1.0 / t_g[2]))
