"""Which of NCF's near-surface correspondences are right, and which a pose needs: one object's
shipped NCF run through GT boxes on an ``ncf demo`` draw, its correspondences (query points
with |ŝ| < δ) placed against the GT, and the AR of the pose Kabsch-RANSAC fits to selections
of them.

    OMP_NUM_THREADS=1 .venv/bin/python experiments/near_surface.py outputs/demo 2 \\
        ncf/weights/box_ncf [--share 0.14]
    OMP_NUM_THREADS=1 .venv/bin/python experiments/near_surface.py outputs/demo5 2 \\
        ncf/weights/box_ncf --split test5      # another draw (experiments/demo_draws.sh)

One thread, as the numbers in docs/training.md §4 were made: float sums in another order move
a few correspondences (two threads: the box's "all" 0.637 instead of 0.644).

Prints, pooled over the object's targets: the share of the correspondences within 5 / 10 /
20 / 40 mm of the GT surface and their median coordinate error (symmetry-aware: under the
model symmetry that fits each target best), the share at the visible surface (within one query
voxel of the GT depth inside the instance's visible mask), and AR (``ncf evaluate`` on the
object's targets) for these selections:

- ``all``: what ``ncf estimate --detections gt`` fits (it reproduces its AR);
- ``ŝ within ±1 mm``, ``ŝ within ±2.5 mm``: a tighter SDF band;
- ``smallest ŝ per ray``, ``first inside per ray``: per pixel cell (one voxel projected), the
  point with the smallest |ŝ|, or the first with ŝ ≤ 0 from the camera and the one before:
  the surface along the ray as the field has it;
- ``ŝ slope along the ray beyond ±0.5``, ``ŝ falling along the ray``: where ŝ changes along
  the ray as a distance along it does (±1), not where it is flat near 0 (an undecided field),
  and only where it falls (the surface entered: the side facing the camera);
- ``ŷ within a voxel of the model``: the points whose predicted coordinate lies on the model's
  surface (the CAD model is known at test time);
- ``PnP on projections``: PnP-RANSAC on the query points' pixels and their coordinates (the
  coordinates right where the depth is wrong);
- ``visible (oracle)``: only the points at the GT visible surface, an upper bound of what
  selecting the field's correspondences can give;
- with ``--share F``, ``a random F of all`` and ``a random F of the visible (oracle)``: what
  fewer correspondences cost by their number alone (the same points, thinned at random, seed 0),
  to read a run that keeps fewer against one that keeps more.

It also prints how the correspondences are shared out among the targets (the median count,
the 10th percentile, how many targets have ≥ 3 at the visible surface: the oracle fits no pose
to fewer; the median visible fraction of those that have fewer and of the others) and how
far the visible ones spread over the object (their GT object coordinates' RMS distance to
their centroid, median over the targets): a fit to points bunched on one part of the object
is poorly conditioned however right they are.

One field evaluation per target (~1 s on one core); the draw's data/ must hold depth/ and
mask_visib/ (``ncf demo`` writes them). Any BOP dataset with depth and visible masks serves
in place of a draw, e.g. the LM-O renders' held-out split:

    OMP_NUM_THREADS=1 .venv/bin/python experiments/near_surface.py \
        outputs/lmo_real/tabletop_v2 5 outputs/lmo_real/ship_ncf --split test_synth
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ncf.bop import BopDataset, load_targets
from ncf.bop.results import Estimate, write_results
from ncf.bop.targets import save_targets
from ncf.datasets.queries import surface_points
from ncf.errors import DataError
from ncf.eval.evaluate import evaluate
from ncf.geometry.camera import project
from ncf.geometry.pnp import pnp_ransac
from ncf.geometry.ransac import kabsch_ransac
from ncf.geometry.symmetry import symmetry_transforms
from ncf.inference.detections import GtDetections
from ncf.methods.registry import load_estimator

SPLIT = "test"
"""The split ``ncf demo`` writes its test images to (``--split``: ``test5`` for
``--test-seed 5``'s folder, as ``experiments/demo_draws.sh`` names them)."""
BANDS_MM = (5.0, 10.0, 20.0, 40.0)
NO_POSE = (np.eye(3), np.array([0.0, 0.0, 1e5]))  # an estimate that is wrong by every metric


def coordinate_errors(pts_cam, pts_obj, R, t, symmetries) -> np.ndarray:
    """(N,) mm: each predicted object coordinate's distance to the GT one, under the model
    symmetry whose errors have the smallest median."""
    y_gt = (pts_cam - t) @ R  # Rᵀ (x − t), as rows
    errors = [
        np.linalg.norm(pts_obj - (y_gt @ R_s.T + t_s), axis=1)
        for R_s, t_s in zip(*symmetries, strict=True)
    ]
    return min(errors, key=np.median)


def at_visible_surface(pts_cam, K, depth, mask_visib, reach) -> np.ndarray:
    """(N,) bool: projects into the visible mask, within ``reach`` mm of the GT depth there."""
    uv = project(pts_cam, K)
    u, v = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    h, w = depth.shape
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h) & (pts_cam[:, 2] > 0)
    ok = np.zeros(len(pts_cam), bool)
    ui, vi = u[inside], v[inside]
    ok[inside] = mask_visib[vi, ui] & (np.abs(pts_cam[inside, 2] - depth[vi, ui]) < reach)
    return ok


def along_rays(pts_cam, K, sdf, voxel) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel cell (a voxel's size at the median depth): (the point of smallest |ŝ|, the
    first point with ŝ ≤ 0 from the camera and the one in front of it), (N,) bool each."""
    cell = voxel * K[0, 0] / np.median(pts_cam[:, 2])
    key = np.floor(project(pts_cam, K) / cell).astype(np.int64)
    _, ray = np.unique(key, axis=0, return_inverse=True)
    order = np.lexsort((pts_cam[:, 2], ray.reshape(-1)))
    rays = ray.reshape(-1)[order]
    starts = np.flatnonzero(np.r_[True, rays[1:] != rays[:-1]])
    smallest, first = np.zeros(len(sdf), bool), np.zeros(len(sdf), bool)
    for members in np.split(order, starts[1:]):
        smallest[members[np.argmin(np.abs(sdf[members]))]] = True
        inside = np.flatnonzero(sdf[members] <= 0)
        if len(inside):
            first[members[max(inside[0] - 1, 0) : inside[0] + 1]] = True
    return smallest, first


def sdf_slope(field, pts_cam, h) -> np.ndarray:
    """(N,) dŝ/dr along each point's camera ray by central differences over ± ``h`` mm: about
    −1 entering the surface and +1 leaving it (the ray SDF), near 0 where the field is flat."""
    ray = pts_cam / np.linalg.norm(pts_cam, axis=1, keepdims=True)
    ahead, behind = field(pts_cam + h * ray)[0], field(pts_cam - h * ray)[0]
    return (np.asarray(ahead, np.float64) - np.asarray(behind, np.float64)) / (2.0 * h)


SELECTIONS = (
    "all", "ŝ within ±1 mm", "ŝ within ±2.5 mm", "smallest ŝ per ray", "first inside per ray",
    "ŝ slope along the ray beyond ±0.5", "ŝ falling along the ray (slope < −0.5)",
    "ŷ within a voxel of the model", "visible (oracle)",
)  # fmt: skip


def spread(points: np.ndarray) -> float:
    """mm: the RMS distance of (N, 3) points to their centroid — how much of the object a set
    of correspondences covers."""
    return float(np.sqrt(np.mean(np.sum((points - points.mean(axis=0)) ** 2, axis=1))))


def random_share(candidates: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """(N,) bool: a random ``share`` of the ``candidates`` (an (N,) bool mask), at least one
    where there is any."""
    index = np.flatnonzero(candidates)
    keep = np.zeros(len(candidates), bool)
    if len(index):
        keep[rng.choice(index, max(1, round(share * len(index))), replace=False)] = True
    return keep


def share_selections(share: float | None) -> tuple[str, ...]:
    """The names of ``--share``'s two selections (none without it)."""
    return () if share is None else (f"a random {share:g} of all",
                                     f"a random {share:g} of the visible (oracle)")  # fmt: skip


def field_selections(pts_cam, pts_obj, sdf, field, K, voxel, surface, visible) -> dict:
    """{selection name (:data:`SELECTIONS`): (N,) bool} of one target's N ≥ 3 correspondences."""
    smallest, first = along_rays(pts_cam, K, sdf, voxel)
    slope = sdf_slope(field, pts_cam, voxel / 2.0)
    masks = (
        np.ones(len(sdf), bool), np.abs(sdf) < 1.0, np.abs(sdf) < 2.5, smallest, first,
        np.abs(slope) > 0.5, slope < -0.5, surface.query(pts_obj)[0] < voxel, visible,
    )  # fmt: skip
    return dict(zip(SELECTIONS, masks, strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demo", type=Path,
                        help="an ncf demo --out folder (its data/), or a BOP dataset folder")
    parser.add_argument("obj_id", type=int)
    parser.add_argument("run", type=Path, help="the object's zoom-mode NCF run folder")
    parser.add_argument("--share", type=float, default=None,
                        help="also fit a random share of all and of the visible")  # fmt: skip
    parser.add_argument("--split", default=SPLIT,
                        help=f"the draw's test split (default {SPLIT}; demo5's: test5)")
    args = parser.parse_args()
    if args.share is not None and not 0.0 < args.share <= 1.0:
        parser.error(f"--share must lie in (0, 1], not {args.share}")
    try:
        root = args.demo / "data" if (args.demo / "data").is_dir() else args.demo
        report(root, args.obj_id, args.run, args.share, args.split)
    except DataError as error:
        parser.exit(2, f"error: {error}\n")


def report(root: Path, obj_id: int, run: Path, share: float | None = None,
           split: str = SPLIT) -> None:  # fmt: skip
    data = BopDataset(root)
    thinned = share_selections(share)
    rng = np.random.default_rng(0)
    estimator = load_estimator(run, "cpu")
    info = data.models_info("models_eval")[obj_id]
    symmetries = symmetry_transforms(info)
    voxel = estimator.planner.step_mm(obj_id)
    mesh = data.load_model(obj_id, "models_eval")
    surface = cKDTree(surface_points(mesh.vertices, mesh.faces, 200_000, np.random.default_rng(0)))
    targets = [t for t in load_targets(data.targets_path(split)) if t.obj_id == obj_id]
    if not targets:
        raise DataError(data.targets_path(split), None, f"no target of obj {obj_id}")
    boxes = GtDetections(data, split)
    estimates: dict[str, list[Estimate]] = {}
    distance, errors, visible_all, spreads = [], [], [], []
    per_target = []  # (correspondences, < 3 of them at the visible surface, visib_fract)
    for target in targets:
        scene = data.scene(split, target.scene_id)
        rgb, K = scene.load_rgb(target.im_id), scene.camera[target.im_id].K
        found_boxes, _ = boxes.detect(target.scene_id, target.im_id, rgb, K)
        mine = [b for b in found_boxes if b.obj_id == obj_id]
        corr = estimator.estimate(rgb, K, obj_id, boxes=mine, max_instances=1,
                                  return_correspondences=True)[0].correspondences  # fmt: skip
        gt_id, gt = next((i, g) for i, g in enumerate(scene.gt[target.im_id]) if g.obj_id == obj_id)
        pts_cam, pts_obj, sdf = (
            np.asarray(a, np.float64) for a in (corr.pts_cam, corr.pts_obj, corr.sdf)
        )
        few = True
        if len(sdf) >= 3:
            visible = at_visible_surface(
                pts_cam, K, scene.load_depth(target.im_id),
                scene.load_mask(target.im_id, gt_id, visible=True), voxel)  # fmt: skip
            y_gt = (pts_cam - gt.cam_t_obj) @ gt.cam_R_obj
            distance.append(surface.query(y_gt)[0])
            errors.append(
                coordinate_errors(pts_cam, pts_obj, gt.cam_R_obj, gt.cam_t_obj, symmetries)
            )
            visible_all.append(visible)
            few = visible.sum() < 3
            if not few:
                spreads.append(spread(y_gt[visible]))
            selections = field_selections(
                pts_cam, pts_obj, sdf, corr.field, K, voxel, surface, visible
            )
            if thinned:
                selections[thinned[0]] = random_share(selections["all"], share, rng)
                selections[thinned[1]] = random_share(visible, share, rng)
        else:  # too few to fit: every selection's pose is NO_POSE
            selections = dict.fromkeys(SELECTIONS + thinned, np.zeros(len(sdf), bool))
        seen = scene.gt_info[target.im_id][gt_id].visib_fract if scene.gt_info else np.nan
        per_target.append((len(sdf), few, seen))
        for name, keep in selections.items():
            fit = (
                kabsch_ransac(pts_obj[keep], pts_cam[keep], 200, 20.0, seed=0)
                if keep.sum() >= 3
                else None
            )
            pose = (fit.R, fit.t) if fit is not None and fit.has_pose else NO_POSE
            add(estimates, name, target, pose)
        pnp = pnp_ransac(pts_obj, project(pts_cam, K), K, 200, seed=0)
        add(estimates, "PnP on projections", target, (pnp.R, pnp.t) if pnp.has_pose else NO_POSE)
    distance, errors = np.concatenate(distance), np.concatenate(errors)
    print(f"obj {obj_id}, {len(targets)} targets, {len(distance)} correspondences, "
          f"query voxel {voxel:.1f} mm; {np.concatenate(visible_all).mean():.3f} at the visible "
          f"surface")  # fmt: skip
    counts, few, seen = (np.array(c) for c in zip(*per_target, strict=True))
    print(f"per target: median {np.median(counts):.0f} correspondences (10th percentile "
          f"{np.percentile(counts, 10):.0f}); {(~few).sum()} of {len(targets)} targets with ≥ 3 "
          f"at the visible surface")  # fmt: skip
    if few.any() and not few.all():
        print(f"visible fraction (gt_info), median: {np.median(seen[few]):.2f} for the "
              f"targets with < 3 at the visible surface, {np.median(seen[~few]):.2f} for the "
              f"others")  # fmt: skip
    if spreads:
        print(f"their spread over the object (RMS distance to their centroid, GT frame), median "
              f"of those targets: {np.median(spreads):.1f} mm")  # fmt: skip
    print("| distance to the GT surface | share | median coordinate error |\n|---|---|---|")
    for lo, hi in zip((0.0, *BANDS_MM), (*BANDS_MM, np.inf), strict=True):
        band = (distance >= lo) & (distance < hi)
        median = f"{np.median(errors[band]):.1f} mm" if band.any() else "—"
        print(f"| {lo:.0f}–{hi:.0f} mm | {band.mean():.3f} | {median} |")
    print("| selection | AR |\n|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        targets_path = Path(tmp) / "targets.json"
        save_targets(targets_path, targets)
        for name, rows in estimates.items():
            results = Path(tmp) / f"selection_demo-{split}.csv"
            write_results(results, rows)
            scores = evaluate(data.root, split, results, targets_path).scores
            print(f"| {name} | {scores['bop19_average_recall']:.3f} |")


def add(estimates: dict[str, list[Estimate]], name: str, target, pose) -> None:
    R, t = (np.asarray(a, np.float64) for a in pose)
    estimates.setdefault(name, []).append(
        Estimate(target.scene_id, target.im_id, target.obj_id, 1.0, R, t)
    )


if __name__ == "__main__":
    main()
