"""Does a zoom-mode NCF run find an object's depth, or follow the zoom's?

For each GT instance of one object in a split (visible ≥ 10 %), the run looks through zooms
centred on the true centre at the true distance × each of ``--scales`` and estimates the pose;
prints, per scale, the median (and quartiles of the) error of the estimated centre's distance,
mm. A field that reads depth from the image gives the same small error at every scale; one that
marks the empty space along the rays as surface drifts with the zoom (the ruler: +77 mm at the
true distance, docs/training.md). Per scale it also prints the surface precision: the share
of the query points kept as correspondences (|predicted SDF| < δ) whose true ray SDF is within
δ as well. ``--profile N`` also prints, for N instances, the
predicted and true ray SDF along the camera ray through a surface point.

    .venv/bin/python experiments/zoom_depth.py --run ncf/weights/ruler_ncf \\
        --dataset outputs/demo/data --obj-id 4 --scales 0.85,1,1.15
"""

from __future__ import annotations

import argparse

import numpy as np

from ncf.datasets.examples import InstanceSet
from ncf.datasets.queries import PosedModel, surface_points
from ncf.geometry.zoom import zoom_on_point
from ncf.methods.registry import load_estimator


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", required=True, help="zoom-mode NCF run folder")
    parser.add_argument("--dataset", required=True, help="BOP dataset with GT")
    parser.add_argument("--split", default="test")
    parser.add_argument("--obj-id", type=int, required=True)
    parser.add_argument("--scales", default="0.85,1,1.15", help="zoom distance / true distance")
    parser.add_argument("--profile", type=int, default=0, help="instances to print SDF rays of")
    args = parser.parse_args()
    scales = [float(s) for s in args.scales.split(",")]
    estimator = load_estimator(args.run, "cpu")
    planner = estimator.planner
    centre_obj, radius = planner.spheres[args.obj_id]
    instances = InstanceSet(args.dataset, args.split, (args.obj_id,), augment_images=False)
    errors: dict[float, list[float]] = {s: [] for s in scales}
    precision: dict[float, list[float]] = {s: [] for s in scales}
    delta = estimator.cfg.loss.sdf_clamp
    for index, example in enumerate(instances.examples):
        R, t = example.gt.cam_R_obj, example.gt.cam_t_obj
        rgb = instances.source_rgb(index)
        centre = R @ centre_obj + t
        posed = PosedModel(instances.object_of(index).mesh, R, t)
        for scale in scales:
            zoom = zoom_on_point(example.K, centre * scale, radius, planner.cfg.size,
                                 planner.cfg.fill)  # fmt: skip
            timings = {"features": 0.0, "field": 0.0, "ransac": 0.0}
            found = estimator.look(rgb, example.K, zoom, args.obj_id, timings, True)
            if found.has_pose:
                centre_found = found.cam_R_obj @ centre_obj + found.cam_t_obj
                errors[scale].append(np.linalg.norm(centre_found) - np.linalg.norm(centre))
            kept = found.correspondences.pts_cam if found.correspondences else None
            if kept is not None and len(kept):
                true = posed.sdf_ray(kept, posed.inside(kept))
                precision[scale].append(float(np.mean(np.abs(true) < delta)))
        if index < args.profile:
            print_profile(estimator, instances, index, radius)
    print(f"{args.run}: object {args.obj_id}, {len(instances.examples)} instances, "
          f"radius {radius:.1f} mm")  # fmt: skip
    for scale in scales:
        e = np.array(errors[scale])
        if len(e) == 0:
            print(f"  zoom at {scale:.2f} × the distance: no pose")
            continue
        q1, q2, q3 = np.percentile(e, [25, 50, 75])
        print(f"  zoom at {scale:.2f} × the distance: depth error median {q2:+.1f} mm "
              f"(quartiles {q1:+.1f}, {q3:+.1f}; {len(e)} poses), surface precision median "
              f"{np.median(precision[scale]):.2f} (|SDF| < {delta:g} mm)")  # fmt: skip


def print_profile(estimator, instances: InstanceSet, index: int, radius: float) -> None:
    """Predicted and true ray SDF (mm) along the ray through one surface point, every 1/5 r."""
    example = instances.examples[index]
    R, t = example.gt.cam_R_obj, example.gt.cam_t_obj
    planner = estimator.planner
    centre = R @ planner.spheres[example.gt.obj_id][0] + t
    zoom = zoom_on_point(example.K, centre, radius, planner.cfg.size, planner.cfg.fill)
    maps = estimator.features(planner.warp(instances.source_rgb(index), example.K, zoom))
    posed = PosedModel(instances.object_of(index).mesh, R, t)
    on_faces = surface_points(posed.vertices, posed.mesh.faces, 256, np.random.default_rng(index))
    surface = on_faces[np.argmin(on_faces[:, 2])]  # a face point, not a vertex: rays graze those
    ray = surface / np.linalg.norm(surface)
    offsets = np.arange(-10, 11) * radius / 5.0
    pts = ray * (np.linalg.norm(surface) + offsets)[:, None]
    true = posed.sdf_ray(pts, posed.inside(pts))
    pred, _, _ = estimator.field(maps, zoom, zoom.to_zoom(pts), example.gt.obj_id)
    print(f"instance {index}: ray through the nearest surface point "
          "(offset mm: true / predicted SDF)")
    for offset, a, b in zip(offsets, true, pred, strict=True):
        print(f"  {offset:+7.1f}: {min(a, 1e4):8.1f} / {b:6.1f}")


if __name__ == "__main__":
    main()
