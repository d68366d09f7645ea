import json

import numpy as np
import pytest
import torch

from ncf.bop import BopDataset
from ncf.config import InferenceConfig
from ncf.errors import DataError
from ncf.methods.registry import load_estimator


@pytest.fixture(scope="module")
def view(toy_root):
    scene = BopDataset(toy_root).scene("test", 1)
    im_id = scene.im_ids[0]
    return scene.load_rgb(im_id), scene.camera[im_id].K


def test_run_config_says_what_inference_needs(tiny_run):
    content = json.loads((tiny_run / "config.json").read_text())
    assert list(content["objects"]) == ["1"] and content["method"] == "ncf"
    # The toy box is 60 × 40 × 30 mm centred at the origin: half sizes 30, 20, 15.
    assert content["objects"]["1"]["coord_half"] == pytest.approx([30, 20, 15], abs=1e-3)
    near, far = content["objects"]["1"]["depth_range"]
    assert 0 < near < far


def test_estimate_returns_a_pose_or_a_reason(tiny_run, view):
    rgb, K = view
    est = load_estimator(tiny_run, config=InferenceConfig(step_mm=10.0))
    result = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0), return_correspondences=True)[0]
    assert result.num_queries > 1000
    assert set(result.timings) == {"features", "field", "ransac", "total"}
    if result.has_pose:
        R = result.cam_R_obj
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-5)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-5)
        assert result.num_inliers <= result.num_correspondences
        assert result.correspondences.inliers.sum() == result.num_inliers
    else:
        assert result.score == 0 and result.reason


def test_chunking_does_not_change_the_result(tiny_run, view):
    rgb, K = view
    results = [
        load_estimator(tiny_run, config=InferenceConfig(chunk=chunk)).estimate(
            rgb, K, 1, depth_range=(300.0, 800.0), return_correspondences=True
        )[0]
        for chunk in (997, 1 << 20)
    ]
    a, b = (r.correspondences for r in results)
    np.testing.assert_allclose(a.pts_obj, b.pts_obj, atol=1e-4)
    np.testing.assert_allclose(a.sdf, b.sdf, atol=1e-4)
    np.testing.assert_allclose(results[0].cam_t_obj, results[1].cam_t_obj, atol=1e-3)


def test_the_attached_field_is_the_one_the_correspondences_came_from(tiny_run, view):
    rgb, K = view
    est = load_estimator(tiny_run)
    own = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0), return_correspondences=True)[0]
    corr = own.correspondences
    assert corr.field is not None and len(corr.pts_cam)
    sdf, coords, inside = corr.field(corr.pts_cam)
    np.testing.assert_allclose(sdf, corr.sdf, atol=1e-5)
    np.testing.assert_allclose(coords, corr.pts_obj, atol=1e-4)
    assert inside.all()
    plain = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0))[0]
    assert plain.correspondences is None


def test_an_unknown_object_is_a_result_not_an_exception(tiny_run, view):
    rgb, K = view
    result = load_estimator(tiny_run).estimate(rgb, K, 7)
    assert len(result) == 1 and not result[0].has_pose and "obj_id 7" in result[0].reason


def test_no_correspondences_is_a_result_not_an_exception(tiny_run, view):
    rgb, K = view
    est = load_estimator(tiny_run)
    with torch.no_grad():  # the SDF output saturates at "far outside" everywhere
        est.model.field.layers[-1].bias[0] = 100.0
    (result,) = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0))
    assert not result.has_pose and result.score == 0
    assert result.reason == "no correspondences" and result.num_correspondences == 0
    many = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0), max_instances=3)
    assert len(many) == 1 and not many[0].has_pose


def test_a_planted_field_gives_the_exact_pose(tiny_run, view):
    """With the field replaced by exact correspondences of a known pose, estimate returns it:
    the whole chain (grid, |s| < δ selection, mm conversion, RANSAC, refit) is consistent."""
    rgb, K = view
    est = load_estimator(tiny_run)
    R = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    t = np.array([20.0, -10.0, 600.0])

    def field(maps, pts, obj_id):  # a sphere of radius 40 at t, coordinates exact
        d = np.linalg.norm(pts - t, axis=1) - 40.0
        return d.astype(np.float32), (pts - t) @ R, np.ones(len(pts), bool)

    est.field = field
    (result,) = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0))
    assert result.has_pose and result.num_inliers == result.num_correspondences > 100
    np.testing.assert_allclose(result.cam_R_obj, R, atol=1e-6)
    np.testing.assert_allclose(result.cam_t_obj, t, atol=1e-4)
    coarse = load_estimator(tiny_run, config=InferenceConfig(levels=1))
    coarse.field = field
    # the planted object's size, for safe_levels
    coarse.normalization = lambda obj_id: (np.zeros(3), np.full(3, 40.0))
    (fast,) = coarse.estimate(rgb, K, 1, depth_range=(300.0, 800.0))
    assert fast.num_correspondences == result.num_correspondences
    assert fast.num_queries * 5 <= result.num_queries


def test_two_instances_by_sequential_ransac(tiny_run, view):
    rgb, K = view
    est = load_estimator(tiny_run)
    poses = [(np.eye(3), np.array([-60.0, 0.0, 600.0])), (np.eye(3), np.array([70.0, 10.0, 650.0]))]

    def field(maps, pts, obj_id):
        d = np.stack([np.linalg.norm(pts - t, axis=1) - 25.0 for _, t in poses])
        nearest = d.argmin(0)
        t_near = np.stack([poses[i][1] for i in nearest])
        return d.min(0).astype(np.float32), pts - t_near, np.ones(len(pts), bool)

    est.field = field
    found = est.estimate(rgb, K, 1, depth_range=(300.0, 800.0), max_instances=3)
    assert len(found) == 2
    centres = sorted(tuple(np.round(f.cam_t_obj)) for f in found)
    assert centres == [(-60.0, 0.0, 600.0), (70.0, 10.0, 650.0)]


def test_load_refuses_a_folder_without_a_run(tmp_path):
    with pytest.raises(DataError, match=r"config\.json"):
        load_estimator(tmp_path)


def test_load_refuses_a_pickle_named_as_weights(tiny_run, tmp_path):
    import pickle
    import shutil

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "weights.safetensors").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(DataError, match="not a safetensors file"):
        load_estimator(run)
