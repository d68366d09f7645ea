"""The paper's occlusion analyses (Fig. 3, Table 2): errors and correspondence quality against
the visible fraction of the object, and per-object AR of several methods side by side.

Correspondence files (written by pose estimation, one per estimate):
``DIR/{scene_id:06d}_{im_id:06d}_{obj_id:06d}.safetensors`` with float32 tensors ``pts_cam``
(N, 3) — the query points x, mm — and ``pts_obj`` (N, 3) — the predicted object coordinates y.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d

from ncf.bop import BopDataset
from ncf.bop.files import atomic_path
from ncf.bop.records import TARGET_MIN_VISIB_FRACT, VISIBILITY_DELTA_MM
from ncf.config import INLIER_THRESHOLD_MM, INLIER_THRESHOLD_PX
from ncf.errors import DataError
from ncf.eval.evaluate import Evaluation
from ncf.eval.params import VISIBILITY_EDGES
from ncf.geometry.symmetry import symmetry_transforms
from ncf.inference.correspondence_files import load_correspondences

SURFACE_DISTANCE = 5.0  # mm: a query point "at the surface" (the SDF clamp δ of LossConfig)


def _bin_of(fract: float) -> int:
    """The visibility bin [lo, hi) of ``fract``; 1.0 falls in the last bin."""
    last = len(VISIBILITY_EDGES) - 2
    return int(min(np.searchsorted(VISIBILITY_EDGES, fract, side="right") - 1, last))


def bin_labels() -> list[str]:
    return [f"{lo:.1f}-{hi:.1f}" for lo, hi in itertools.pairwise(VISIBILITY_EDGES.tolist())]


@dataclass
class InlierStats:
    """Mean inlier fractions per visibility bin: all correspondences, those at the visible
    surface, those at the invisible surface (None where a bin has none)."""

    bins: list[str]
    all: list[float | None]
    visible: list[float | None]
    invisible: list[float | None]
    counts: list[int]


def inlier_fractions(dataset_root: str | Path, split: str, folder: str | Path) -> InlierStats:
    """Correspondence quality against the visible fraction of the GT instance (paper Fig. 3).

    A correspondence (x, y) is an inlier when min over the symmetries of ‖R̄·S·y + t̄ − x‖ < 20
    mm. It is at the surface when x lies within 5 mm of the GT-posed model, and visible when x is
    in front of the test depth at its pixel (+15 mm) — or, without depth, inside the GT visible
    mask. A 2D-3D correspondence (u, y) of a baseline is an inlier when the reprojection error of
    R̄·S·y + t̄ is < 4 px; it is at the surface / visible when u lies in the full / visible mask.
    The GT instance is the most visible one of the object in the image.
    """
    ds = BopDataset(dataset_root)
    files = sorted(Path(folder).glob("*.safetensors"))
    if not files:
        raise DataError(folder, None, "no correspondence files (*.safetensors)")
    infos = ds.models_info("models")
    per_bin = [[[], [], []] for _ in range(len(VISIBILITY_EDGES) - 1)]
    scenes: dict = {}
    meshes: dict = {}
    for path in files:
        try:
            scene_id, im_id, obj_id = (int(p) for p in path.stem.split("_"))
        except ValueError:
            raise DataError(path, None, "name must be SCENE_IM_OBJ.safetensors") from None
        x, y = load_correspondences(path)
        if scene_id not in scenes:
            scenes = {scene_id: ds.scene(split, scene_id)}
        scene = scenes[scene_id]
        pairs = enumerate(zip(scene.gt[im_id], scene.gt_info[im_id], strict=True))
        candidates = [
            (info.visib_fract, gt_id) for gt_id, (gt, info) in pairs if gt.obj_id == obj_id
        ]
        if not candidates or len(x) == 0:
            continue
        fract, gt_id = max(candidates)
        gt = scene.gt[im_id][gt_id]
        R_s, t_s = symmetry_transforms(infos[obj_id])
        R = gt.cam_R_obj @ R_s
        t = t_s @ gt.cam_R_obj.T + gt.cam_t_obj
        moved = np.einsum("sij,nj->sni", R, y) + t[:, None]
        if x.shape[1] == 2:  # 2D-3D (baselines): reprojection error, the masks say where
            K = scene.camera[im_id].K
            uv = moved @ K.T
            residual = np.linalg.norm(uv[..., :2] / uv[..., 2:] - x, axis=-1).min(axis=0)
            inlier = residual < INLIER_THRESHOLD_PX
            at_surface, visible = _pixels_on_masks(scene, im_id, gt_id, x)
        else:
            residual = np.linalg.norm(moved - x, axis=-1).min(axis=0)
            inlier = residual < INLIER_THRESHOLD_MM
            if obj_id not in meshes:
                meshes[obj_id] = ds.load_model(obj_id)
            at_surface, visible = _surface_and_visibility(
                meshes[obj_id], scene, im_id, gt_id, gt, x
            )
        b = _bin_of(fract)
        per_bin[b][0].append(inlier.mean())
        if visible is None:
            continue
        if (at_surface & visible).any():
            per_bin[b][1].append(inlier[at_surface & visible].mean())
        if (at_surface & ~visible).any():
            per_bin[b][2].append(inlier[at_surface & ~visible].mean())

    def mean(values):
        return float(np.mean(values)) if values else None

    return InlierStats(
        bins=bin_labels(),
        all=[mean(b[0]) for b in per_bin],
        visible=[mean(b[1]) for b in per_bin],
        invisible=[mean(b[2]) for b in per_bin],
        counts=[len(b[0]) for b in per_bin],
    )


def _pixels_on_masks(scene, im_id, gt_id, uv):
    """For 2D points: (in the full GT silhouette, in the visible mask); None without masks."""
    full = scene.load_mask(im_id, gt_id)
    visib = scene.load_mask(im_id, gt_id, visible=True)
    if full is None or visib is None:
        return np.ones(len(uv), bool), None
    px = np.floor(uv).astype(int)
    h, w = full.shape
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    at_surface, visible = np.zeros(len(uv), bool), np.zeros(len(uv), bool)
    at_surface[inside] = full[px[inside, 1], px[inside, 0]]
    visible[inside] = visib[px[inside, 1], px[inside, 0]]
    return at_surface, visible


def _surface_and_visibility(mesh, scene, im_id, gt_id, gt, x):
    raycaster = o3d.t.geometry.RaycastingScene()
    posed = mesh.vertices @ gt.cam_R_obj.T + gt.cam_t_obj
    raycaster.add_triangles(
        o3d.core.Tensor(posed.astype(np.float32)), o3d.core.Tensor(mesh.faces.astype(np.uint32))
    )
    distance = raycaster.compute_distance(o3d.core.Tensor(x.astype(np.float32))).numpy()
    at_surface = distance < SURFACE_DISTANCE
    K = scene.camera[im_id].K
    uv = x @ K.T
    px = np.floor(uv[:, :2] / uv[:, 2:3]).astype(int)
    depth = scene.load_depth(im_id)
    reference = depth if depth is not None else scene.load_mask(im_id, gt_id, visible=True)
    if reference is None:
        return at_surface, None  # neither depth nor a visible mask: no visible/invisible split
    h, w = reference.shape
    inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    visible = np.zeros(len(x), bool)
    values = reference[px[inside, 1], px[inside, 0]]
    if depth is not None:
        visible[inside] = (values == 0) | (x[inside, 2] <= values + VISIBILITY_DELTA_MM)
    else:
        visible[inside] = values
    return at_surface, visible


def mssd_by_visibility(evaluations: dict[str, Evaluation], diameters: dict[int, float]) -> dict:
    """{method: [mean of min(MSSD / diameter, 1) per visibility bin, None if empty]} over the
    targets' GT instances (≥ 10 % visible) with an estimate: the lowest error of the kept ones."""
    out = {}
    for method, ev in evaluations.items():
        per_bin = [[] for _ in range(len(VISIBILITY_EDGES) - 1)]
        best: dict[tuple[int, int, int], tuple[float, float]] = {}
        for r in ev.records:
            for gt_id, values in r.errors.get("mssd", {}).items():
                e = min(values[0] / diameters[r.obj_id], 1.0)
                key = (r.scene_id, r.im_id, gt_id)
                if key not in best or e < best[key][0]:
                    best[key] = (e, r.gt_visib_fracts[gt_id])
        for e, fract in best.values():
            if fract >= TARGET_MIN_VISIB_FRACT:
                per_bin[_bin_of(fract)].append(e)
        out[method] = [float(np.mean(b)) if b else None for b in per_bin]
    return out


def ar_table(evaluations: dict[str, Evaluation]) -> list[dict]:
    """Table 2 layout: one row per object with each method's AR, and a last row of the ARs."""
    objects = sorted({int(r["obj_id"]) for ev in evaluations.values() for r in ev.per_object})
    rows = []
    for obj_id in objects:
        row: dict = {"obj_id": str(obj_id)}
        for method, ev in evaluations.items():
            match = [r for r in ev.per_object if int(r["obj_id"]) == obj_id]
            row[method] = match[0]["ar"] if match else None
        rows.append(row)
    total: dict = {"obj_id": "AR"}
    for method, ev in evaluations.items():
        scores = ev.scores
        total[method] = scores.get("bop19_average_recall", scores.get("average_recall_mssd_mspd"))
    rows.append(total)
    return rows


def plot(path: str | Path, inliers: InlierStats | None, mssd: dict[str, Sequence[float]]) -> None:
    """One PNG: inlier fractions (left) and MSSD (right) against the visible fraction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (1 if inliers is None else 2) if mssd else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.5 * panels, 4.2), squeeze=False)
    centres = (VISIBILITY_EDGES[:-1] + VISIBILITY_EDGES[1:]) / 2

    def values_of(v):
        return [np.nan if x is None else x for x in v]

    k = 0
    if inliers is not None:
        ax = axes[0, k]
        for label, values, style in (
            ("all", inliers.all, "o-"), ("at visible surface", inliers.visible, "s--"),
            ("at invisible surface", inliers.invisible, "^:"),
        ):  # fmt: skip
            ax.plot(centres, values_of(values), style, label=label, lw=2)
        ax.set(xlabel="visible fraction of the object", ylabel="inlier fraction (< 20 mm)",
               ylim=(0, 1), xlim=(0, 1), title="Correspondence inliers")  # fmt: skip
        ax.grid(alpha=0.3)
        ax.legend()
        k += 1
    if mssd:
        ax = axes[0, k]
        for method, values in mssd.items():
            ax.plot(centres, values_of(values), "o-", label=method, lw=2)
        ax.set(xlabel="visible fraction of the object", ylabel="MSSD / diameter (capped at 1)",
               ylim=(0, 1), xlim=(0, 1), title="Pose error")  # fmt: skip
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)
