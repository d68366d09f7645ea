"""Zoom mode (object-centric): data, one network for two objects, estimation from boxes."""

import dataclasses
import math
import shutil

import numpy as np
import pytest
import torch

from ncf.bop import BopDataset
from ncf.bop.detections import Detection
from ncf.config import InferenceConfig, LossConfig, TrainConfig, ZoomSampleConfig, preset
from ncf.datasets.zoom import ZoomFieldExamples, ZoomJitter, ZoomPixelExamples
from ncf.errors import DataError
from ncf.inference.detections import GtDetections
from ncf.methods.base import Targets
from ncf.methods.registry import load_estimator, method_of
from ncf.runs import Run
from ncf.training.loop import train

SAMPLES = ZoomSampleConfig(near_surface=600, in_sphere=100, in_ball=200, along_rays=200,
                           inside=150, outside=150, per_view=128, mask_pixels=100,
                           other_pixels=100)  # fmt: skip


def zoom_config(root, out, **kwargs) -> TrainConfig:
    fields = dict(dataset=str(root), split="test", obj_ids=(1, 2), out=str(out),
                  preset="zoom-tiny", steps=6, batch_size=2, lr=1e-3, optimizer="adam",
                  checkpoint_every=3, log_every=1, zoom_samples=SAMPLES,
                  roll_deg=180.0)  # fmt: skip
    return TrainConfig(**{**fields, **kwargs})


@pytest.fixture(scope="module")
def zoom_run(toy_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("zoom") / "run"
    train(zoom_config(toy_root, out, steps=10))
    return out


def test_cached_targets_are_exact_in_every_jittered_zoom(toy_root):
    cfg = preset("zoom-tiny")
    data = ZoomFieldExamples(toy_root, "test", (1, 2), cfg.zoom, SAMPLES, ZoomJitter(), True, 0)
    assert {e.gt.obj_id for e in data.examples} == {1, 2}
    for index in range(len(data)):
        example = data.examples[index]
        item = data[(0, index)]
        zoom = data.zoom(index, data.rng(0, index))
        assert item["image"].shape == (3, 32, 32)
        # The zoom pixel and depth offset of each query point are those of its target's
        # camera point: x_zoom = R·(R_gt·y + t_gt).
        pts = zoom.to_zoom(item["coords_mm"] @ example.gt.cam_R_obj.T + example.gt.cam_t_obj)
        uv = pts[:, :2] / pts[:, 2:] * zoom.K[0, 0] + 16
        np.testing.assert_allclose(uv, item["uv"], atol=1e-2)
        np.testing.assert_allclose(zoom.depth_offset(pts[:, 2]), item["depth"], atol=1e-4)
        assert (item["uv"] >= 0).all() and (item["uv"] < 32).all()
        assert item["obj"] == data.obj_index[example.gt.obj_id]
        again = data[(0, index)]
        np.testing.assert_array_equal(again["uv"], item["uv"])
        assert not np.array_equal(data[(1, index)]["uv"], item["uv"])  # a new zoom each epoch


def test_zoomed_baseline_pixels_carry_the_surface_seen_there(toy_root):
    from ncf.geometry.camera import unproject

    cfg = preset("zoom-tiny")
    data = ZoomPixelExamples(toy_root, "test", (1,), cfg.zoom, SAMPLES, ZoomJitter(), False, 0,
                             mask="full")  # fmt: skip
    item = data[0]
    inside = item["mask"] > 0
    assert inside.sum() == 100
    zoom = data.zoom(0)
    gt = data.examples[0].gt
    R, t = zoom.pose_to_zoom(gt.cam_R_obj, gt.cam_t_obj)
    pts = item["coords_mm"][inside] @ R.T + t  # on the ray through the pixel
    rays = unproject(item["uv"][inside].astype(np.float64), np.ones(int(inside.sum())), zoom.K)
    cross = np.cross(pts / np.linalg.norm(pts, axis=1, keepdims=True),
                     rays / np.linalg.norm(rays, axis=1, keepdims=True))  # fmt: skip
    assert np.abs(cross).max() < 1e-3


@pytest.mark.parametrize("near_weight", [0.0, 0.1])
def test_zoom_network_overfits_one_batch(toy_root, near_weight):
    torch.manual_seed(0)
    cfg = preset("zoom-tiny")
    cfg = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, near_weight=near_weight))
    method = method_of("ncf", cfg)
    train_cfg = zoom_config(toy_root, "")
    data = method.dataset(train_cfg, "test", cfg, False, 0)
    batch = method.collate([data[(0, i)] for i in range(4)])
    model = method.network(cfg, 2)
    targets = Targets.of(data, torch.device("cpu"))
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = method.errors(model, batch, targets, cfg)["coord_error_mm"]
    for _ in range(300):
        optimizer.zero_grad()
        method.loss(model, batch, targets, cfg, "fp32").total.backward()
        optimizer.step()
    last = method.errors(model, batch, targets, cfg)["coord_error_mm"]
    assert np.mean(last) < 0.4 * np.mean(first)
    # The near-surface head learns which points are near the surface: its cross-entropy
    # (what the total has beyond the coordinate and SDF terms) falls well below chance, ln 2.
    if near_weight:
        terms = method.loss(model, batch, targets, cfg, "fp32")
        near = (terms.total - terms.coords - terms.sdf).item() / near_weight
        assert near < 0.3 * math.log(2)


def test_zoom_training_resumes_exactly(toy_root, tmp_path):
    straight = [log.loss for log in train(zoom_config(toy_root, tmp_path / "a"))]
    first = train(zoom_config(toy_root, tmp_path / "b", steps=3))
    second = train(zoom_config(toy_root, tmp_path / "b"), resume=True)
    assert [log.loss for log in first + second] == pytest.approx(straight, rel=1e-5)


def test_a_zoom_run_estimates_each_box(zoom_run, toy_root):
    estimator = load_estimator(zoom_run)
    assert estimator.needs_boxes and estimator.obj_ids == (1, 2)
    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    boxes, _ = GtDetections(data, "test").detect(1, im_id, rgb, K)
    for obj_id in (1, 2):
        mine = [b for b in boxes if b.obj_id == obj_id]
        found = estimator.estimate(rgb, K, obj_id, boxes=mine, return_correspondences=True)
        assert len(found) == len(mine) >= 1
        for estimate in found:
            assert set(estimate.timings) == {"features", "field", "ransac", "total"}
            assert estimate.num_queries > 100
            if estimate.has_pose:
                R = estimate.cam_R_obj
                np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
    (none,) = estimator.estimate(rgb, K, 1, boxes=[])
    assert not none.has_pose and none.reason == "no detection of the object"


def test_the_head_alone_makes_correspondences_where_the_sdf_says_far(toy_root, tmp_path):
    """A field whose SDF says "far" (ŝ ≈ 38 mm > δ) and whose head says "near" at every point:
    head-and-sdf keeps no correspondence, the head alone every point its search reaches."""
    out = tmp_path / "headed"
    train(zoom_config(toy_root, out, steps=2, loss=LossConfig(near_weight=0.1)))
    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    boxes = [b for b in GtDetections(data, "test").detect(1, im_id, rgb, K)[0] if b.obj_id == 1]
    found = {}
    for test in ("head-and-sdf", "head"):
        estimator = load_estimator(out, config=InferenceConfig(near_test=test, zoom_refine=0))
        output = estimator.model.field.layers[-1]
        with torch.no_grad():  # each object's 5 channels: the SDF first, the head's logit last
            output.bias[0::5] = 1.0  # tanh(1) · 50 mm
            output.bias[4::5] = 20.0
        (found[test],) = estimator.estimate(rgb, K, 1, boxes=boxes[:1],
                                            return_correspondences=True)  # fmt: skip
    assert found["head-and-sdf"].num_correspondences == 0
    alone = found["head"]
    assert alone.num_correspondences > 100 and alone.has_pose
    assert (np.abs(alone.correspondences.sdf) < 5.0).all()  # inside δ, its sign kept
    assert (alone.correspondences.sdf > 0).all()


def planted_field(toy_root, surface_within_mm: float = 0.0):
    """The toy test image's first GT instance (scene, im_id, gt, its PosedModel), its GT box, and
    the exact field of its pose in :meth:`ZoomNcfEstimator.field`'s form (the ray SDF, which
    says 0, "surface", wherever it is within ``surface_within_mm``; the GT coordinates)."""
    from ncf.datasets.queries import PosedModel

    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    gt = scene.gt[im_id][0]
    posed = PosedModel(data.load_model(gt.obj_id), gt.cam_R_obj, gt.cam_t_obj)

    def field(maps, zoom, pts_zoom, obj_id):
        pts_cam = np.asarray(pts_zoom, np.float64) @ zoom.R
        sdf = posed.sdf_ray(pts_cam)
        sdf = np.where(np.abs(sdf) < surface_within_mm, 0.0, sdf).astype(np.float32)
        return sdf, (pts_cam - gt.cam_t_obj) @ gt.cam_R_obj, np.ones(len(pts_cam), bool)

    box = next(b for b in GtDetections(data, "test").detect(1, im_id, None, None)[0]
               if b.obj_id == gt.obj_id)  # fmt: skip
    return scene, im_id, gt, posed, field, box


def test_a_planted_zoom_field_gives_the_exact_pose(zoom_run, toy_root):
    """The zoom field replaced by the exact one of the GT pose: boxes → zoom → grid → |s| < δ
    → RANSAC in the real camera recovers the GT (the geometry of zoom inference is exact)."""
    estimator = load_estimator(zoom_run)
    scene, im_id, gt, _, estimator.field, box = planted_field(toy_root)
    (result,) = estimator.estimate(scene.load_rgb(im_id), scene.camera[im_id].K, gt.obj_id,
                                   boxes=[box])  # fmt: skip
    assert result.has_pose and result.num_correspondences > 30
    np.testing.assert_allclose(result.cam_R_obj, gt.cam_R_obj, atol=1e-5)
    np.testing.assert_allclose(result.cam_t_obj, gt.cam_t_obj, atol=1e-3)
    # A box a little off still finds the object: its distance error is within the query box.
    x, y, w, h = box.bbox
    off = Detection(box.scene_id, box.im_id, box.obj_id, (x + 0.1 * w, y, 1.1 * w, 1.1 * h))
    (near,) = estimator.estimate(scene.load_rgb(im_id), scene.camera[im_id].K, gt.obj_id,
                                 boxes=[off])  # fmt: skip
    np.testing.assert_allclose(near.cam_t_obj, gt.cam_t_obj, atol=1e-3)


def test_box_candidates_pick_the_box_whose_pose_has_the_most_inliers(zoom_run, toy_root):
    """A decoy box off the object, scored above the true one: the best box alone finds no pose
    there; two candidates per instance find the exact pose through the second box."""
    estimator = load_estimator(zoom_run)
    scene, im_id, gt, _, field, box = planted_field(toy_root)
    x, y, w, h = box.bbox
    decoy = Detection(box.scene_id, box.im_id, box.obj_id, (x + 3 * w, y, w, h), score=0.9)
    truth = dataclasses.replace(box, score=0.5)
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    results = {}
    for candidates in (1, 2):
        estimator = load_estimator(zoom_run, config=InferenceConfig(box_candidates=candidates))
        estimator.field = field
        results[candidates] = estimator.estimate(rgb, K, gt.obj_id, boxes=[decoy, truth])
    (first,), (best,) = results[1], results[2]
    assert not np.allclose(first.cam_t_obj, gt.cam_t_obj, atol=1.0)
    np.testing.assert_allclose(best.cam_R_obj, gt.cam_R_obj, atol=1e-5)
    np.testing.assert_allclose(best.cam_t_obj, gt.cam_t_obj, atol=1e-3)


def test_a_run_shipped_without_its_meshes_takes_its_datasets(zoom_run, toy_root, tmp_path):
    """The shipped LM-O runs carry no meshes: the dataset's models stand in, checked by their
    vertices; none, or other meshes, give a clear error."""
    from typer.testing import CliRunner

    from ncf.app.cli import app
    from ncf.bop.results import read_results
    from ncf.runs.folder import SHIPPED_MODELS

    shipped = tmp_path / "shipped"
    shutil.copytree(zoom_run, shipped, ignore=shutil.ignore_patterns("objects", "state.*"))
    with pytest.raises(DataError, match="shipped without the meshes"):
        load_estimator(shipped)
    with pytest.raises(DataError, match="does not hold this run's models"):
        load_estimator(shipped, models=SHIPPED_MODELS)  # the built-in objects: other meshes
    scene = BopDataset(toy_root).scene("test", 1)
    im_id = scene.im_ids[0]
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    boxes, _ = GtDetections(BopDataset(toy_root), "test").detect(1, im_id, rgb, K)
    mine = [b for b in boxes if b.obj_id == 1]
    (own,) = load_estimator(zoom_run).estimate(rgb, K, 1, boxes=mine[:1])
    (theirs,) = load_estimator(shipped, models=toy_root / "models").estimate(rgb, K, 1,
                                                                            boxes=mine[:1])
    np.testing.assert_array_equal(own.cam_t_obj, theirs.cam_t_obj)
    csv = tmp_path / "ncf_toy-test.csv"
    result = CliRunner().invoke(app, ["estimate", "--run", str(shipped), "--dataset",
                                      str(toy_root), "--detections", "gt", "--out", str(csv),
                                      "--levels", "1"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert {e.obj_id for e in read_results(csv)} <= {1, 2}


def test_distinct_best_keeps_one_pose_per_instance():
    from ncf.inference.estimate import PoseEstimate
    from ncf.methods.zoom import distinct_best

    def pose(x: float, inliers: int) -> PoseEstimate:
        return PoseEstimate(np.eye(3), np.array([x, 0.0, 900.0]), float(inliers), inliers,
                            inliers, 0)  # fmt: skip

    found = [pose(0, 40), pose(10, 90), pose(300, 60), pose(600, 20)]
    kept = distinct_best(found, 2, radius_mm=50.0)
    # the 90-inlier pose first; the 40-inlier one 10 mm from it is the same instance
    assert [e.num_inliers for e in kept] == [90, 60]
    assert [e.num_inliers for e in distinct_best(found, 3, 50.0)] == [90, 60, 20]


def test_the_ray_band_keeps_the_middle_of_a_thick_run(zoom_run, toy_root):
    """A planted field that calls every point within 12 mm of the surface "surface" (ŝ = 0): a
    run of points along each ray around the visible surface. With ``ray_band`` 1 only those
    within a voxel of their ray's median are fitted: fewer of them, nearer the surface."""
    scene, im_id, gt, posed, field, box = planted_field(toy_root, surface_within_mm=12.0)
    found = {}
    for band in (None, 1.0):
        estimator = load_estimator(zoom_run, config=InferenceConfig(zoom_refine=0),
                                   zoom=None if band is None else {"ray_band": band})
        estimator.field = field
        (found[band],) = estimator.estimate(scene.load_rgb(im_id), scene.camera[im_id].K,
                                            gt.obj_id, boxes=[box], return_correspondences=True)
    distance = {band: np.abs(posed.sdf_ray(f.correspondences.pts_cam)) for band, f in found.items()}
    assert 30 < found[1.0].num_correspondences < 0.6 * found[None].num_correspondences
    assert np.median(distance[1.0]) < 0.6 * np.median(distance[None])
    np.testing.assert_allclose(found[1.0].cam_t_obj, gt.cam_t_obj, atol=1e-3)  # exact coordinates


def test_a_run_carries_its_ray_band_and_an_option_overrides_it(zoom_run, toy_root, tmp_path):
    """A run given B = 1 after training (``Run.with_test_defaults``, as ``ncf defaults RUN
    --ray-band 1`` does) fits what an explicit ``ray_band`` 1 fits on the plain run; an
    explicit 0 on it fits what the plain run fits by default (no band, the paper's)."""
    scene, im_id, gt, _posed, field, box = planted_field(toy_root, surface_within_mm=12.0)
    banded = shutil.copytree(zoom_run, tmp_path / "banded")
    Run.read(banded).with_test_defaults(ray_band=1.0)

    def correspondences(run, band) -> int:
        zoom = None if band is None else {"ray_band": band}
        estimator = load_estimator(run, config=InferenceConfig(zoom_refine=0), zoom=zoom)
        estimator.field = field
        (found,) = estimator.estimate(scene.load_rgb(im_id), scene.camera[im_id].K, gt.obj_id,
                                      boxes=[box], return_correspondences=True)  # fmt: skip
        return found.num_correspondences

    plain, narrow = correspondences(zoom_run, None), correspondences(zoom_run, 1.0)
    assert narrow < 0.6 * plain
    assert correspondences(banded, None) == narrow
    assert correspondences(banded, 0.0) == plain


def test_resumed_training_keeps_the_runs_test_defaults(toy_root, tmp_path):
    out = tmp_path / "run"
    train(zoom_config(toy_root, out, steps=3))
    Run.read(out).with_test_defaults(ray_band=2.0, cells=12)
    train(zoom_config(toy_root, out, steps=6), resume=True)
    zoom = Run.read(out).model.zoom
    assert (zoom.ray_band, zoom.cells, zoom.depth_extent) == (2.0, 12, 2.0)
    train(zoom_config(toy_root, tmp_path / "fresh", steps=3))  # a new run starts from the preset
    assert Run.read(tmp_path / "fresh").model.zoom.ray_band == 0.0


def test_test_defaults_refuse_what_is_not_a_test_time_default(zoom_run, tmp_path):
    run = Run.read(shutil.copytree(zoom_run, tmp_path / "run"))
    before = (run.path / "config.json").read_text()
    with pytest.raises(ValueError, match="size is not a test-time default"):
        run.with_test_defaults(size=48)
    for name, bad in (("ray_band", -1.0), ("cells", 0), ("depth_extent", float("nan"))):
        with pytest.raises(ValueError, match=f"{name} must be (a finite number|≥|>)"):
            run.with_test_defaults(**{name: bad})
    bl = dataclasses.replace(run, method="bl-full")
    with pytest.raises(ValueError, match="the ray band is NCF's"):
        bl.with_test_defaults(ray_band=2.0)
    assert (run.path / "config.json").read_text() == before  # nothing half-written


def test_a_zoomed_baseline_trains_and_estimates_from_boxes(toy_root, tmp_path):
    out = tmp_path / "bl"
    train(zoom_config(toy_root, out, method="bl-full", steps=4))
    estimator = load_estimator(out)
    assert estimator.needs_boxes
    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    boxes = [b for b in GtDetections(data, "test").detect(1, im_id, rgb, K)[0] if b.obj_id == 1]
    (result,) = estimator.estimate(rgb, K, 1, boxes=boxes[:1], return_correspondences=True)
    assert result.num_queries == 32 * 32
    corr = result.correspondences
    assert corr.pts_cam is None and corr.uv.shape == (result.num_correspondences, 2)


def test_a_near_surface_head_trains_and_decides_the_correspondences(toy_root, tmp_path):
    out = tmp_path / "near"
    train(zoom_config(toy_root, out, steps=4, loss=LossConfig(near_weight=0.5)))
    estimator = load_estimator(out)
    assert estimator.cfg.loss.near_weight == 0.5
    assert estimator.model.field.layers[-1].out_channels == 2 * 5  # two objects
    data = BopDataset(toy_root)
    scene = data.scene("test", 1)
    im_id = scene.im_ids[0]
    rgb, K = scene.load_rgb(im_id), scene.camera[im_id].K
    boxes = [b for b in GtDetections(data, "test").detect(1, im_id, rgb, K)[0] if b.obj_id == 1]
    head = estimator.model.field.layers[-1].bias.view(2, 5)[:, 4]

    def correspondences(logit: float) -> int:
        with torch.no_grad():
            head.fill_(logit)  # every point near the surface, or none
        (result,) = estimator.estimate(rgb, K, 1, boxes=boxes[:1])
        return result.num_correspondences

    assert correspondences(30.0) > 0
    assert correspondences(-30.0) == 0


def test_a_near_surface_head_is_refused_for_a_baseline(toy_root, tmp_path):
    with pytest.raises(DataError, match="near-surface head"):
        train(zoom_config(toy_root, tmp_path / "bl", method="bl-full",
                          loss=LossConfig(near_weight=0.5)))
