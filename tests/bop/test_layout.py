import json

import numpy as np
import pytest

from ncf import bop
from ncf.bop.files import load_json, save_json
from ncf.errors import DataError


def test_lmo_scene_loads_with_absent_parts_reported_absent(lmo_root):
    ds = bop.BopDataset(lmo_root)
    assert ds.splits() == ["test"] and ds.scene_ids("test") == [2]
    assert ds.model_folders() == ["models", "models_eval"]
    scene = ds.scene("test", 2)
    assert len(scene.im_ids) == 40 and scene.im_ids[0] == 3
    np.testing.assert_allclose(scene.camera[3].K[0], [572.4114, 0.0, 325.2611])
    assert scene.camera[3].depth_scale == 1.0 and scene.camera[3].cam_R_world is None
    assert sum(len(g) for g in scene.gt.values()) == 299
    first = scene.gt[3][0]
    assert first.obj_id == 1
    np.testing.assert_allclose(first.cam_t_obj, [161.68945982, -113.74032768, 1112.83112737])
    assert scene.gt_info[3][0].bbox_obj == (388, 164, 34, 45)
    rgb = scene.load_rgb(3)
    assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
    depth = scene.load_depth(3)
    assert depth.dtype == np.float32 and depth.shape == (480, 640) and depth.max() > 500
    assert scene.load_depth(38) is None  # depth exists for image 3 only
    assert scene.load_mask(3, 0) is None and scene.load_mask(3, 0, visible=True) is None
    assert scene.load_gray(3) is None
    targets = ds.targets()
    assert len(targets) == 285 and targets[0] == bop.Target(2, 3, 1, 1)
    infos = ds.models_info("models_eval")
    assert sorted(infos) == [1, 5, 6, 8, 9, 10, 11, 12]
    assert infos[10].symmetries_discrete.shape == (1, 4, 4)
    assert infos[1].symmetries_discrete.shape == (0, 4, 4)
    cam = ds.sensor_camera("test")
    assert (cam.width, cam.height) == (640, 480)


def test_lmo_visibility_is_recomputed_from_real_depth(lmo_root):
    """Our ray-caster + calc_gt_info reproduce the dataset's own scene_gt_info on image 3."""
    from ncf.render.visibility import instance_visibility

    ds = bop.BopDataset(lmo_root)
    scene = ds.scene("test", 2)
    depth = scene.load_depth(3)
    for gt, expected in list(zip(scene.gt[3], scene.gt_info[3], strict=True))[:4]:
        vis = instance_visibility(
            ds.load_model(gt.obj_id),
            (gt.cam_R_obj, gt.cam_t_obj),
            scene.camera[3].K,
            640,
            480,
            depth,
        )
        assert vis.info.visib_fract == pytest.approx(expected.visib_fract, abs=0.005)
        assert vis.info.px_count_all == pytest.approx(expected.px_count_all, rel=0.003)
        assert vis.info.bbox_obj == expected.bbox_obj


def test_json_keys_become_ints_and_bop_style_is_written(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"3": {"-1": 1, "a": [1, {"7": 2}]}}')
    assert load_json(path) == {3: {-1: 1, "a": [1, {7: 2}]}}
    save_json(path, {10: [1], 2: {"b": 1, "a": np.float64(0.5)}})
    assert path.read_text() == '{\n  "2": {"a": 0.5, "b": 1},\n  "10": [1]\n}'
    save_json(path, [{"b": 1, "a": 2}, 3])
    assert path.read_text() == '[\n  {"a": 2, "b": 1},\n  3\n]'


def test_every_scene_file_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    from ncf.geometry import random_rotation

    gts = {0: [bop.GroundTruth(1, random_rotation(rng), rng.normal(size=3))], 5: []}
    cams = {
        0: bop.CameraInfo(
            np.array([[500.0, 0, 320], [0, 510, 240], [0, 0, 1]]),
            0.1,
            random_rotation(rng),
            rng.normal(size=3),
        ),
        5: bop.CameraInfo(np.eye(3) * [600, 600, 1] + [[0, 0, 10], [0, 0, 5], [0, 0, 0]], 1.0),
    }
    infos = {0: [bop.GroundTruthInfo((1, 2, 3, 4), (-1, -1, -1, -1), 10, 9, 0, 0.0)], 5: []}
    models = {
        7: bop.ModelInfo(
            100.0,
            np.array([-1.0, -2, -3]),
            np.array([2.0, 4, 6]),
            np.eye(4)[None] * [1, -1, -1, 1],
            (bop.ContinuousSymmetry(np.array([0, 0, 1.0]), np.zeros(3)),),
        )
    }
    targets = [bop.Target(1, 0, 1, 2), bop.Target(1, 5)]
    bop.save_scene_gt(tmp_path / "gt.json", gts)
    bop.save_scene_camera(tmp_path / "cam.json", cams)
    bop.save_scene_gt_info(tmp_path / "info.json", infos)
    bop.save_models_info(tmp_path / "models_info.json", models)
    bop.save_targets(tmp_path / "targets.json", targets)
    g = bop.load_scene_gt(tmp_path / "gt.json")
    np.testing.assert_array_equal(g[0][0].cam_R_obj, gts[0][0].cam_R_obj)
    assert g[5] == []
    c = bop.load_scene_camera(tmp_path / "cam.json")
    np.testing.assert_array_equal(c[0].cam_R_world, cams[0].cam_R_world)
    assert c[0].depth_scale == 0.1 and c[5].cam_t_world is None
    assert bop.load_scene_gt_info(tmp_path / "info.json") == infos
    m = bop.load_models_info(tmp_path / "models_info.json")[7]
    np.testing.assert_array_equal(m.symmetries_discrete, models[7].symmetries_discrete)
    np.testing.assert_array_equal(m.symmetries_continuous[0].axis, [0, 0, 1])
    assert bop.load_targets(tmp_path / "targets.json") == targets
    # The files are what bop_toolkit reads: scene_gt uses cam_R_m2c / cam_t_m2c, row-major.
    raw = json.loads((tmp_path / "gt.json").read_text())
    np.testing.assert_array_equal(np.reshape(raw["0"][0]["cam_R_m2c"], (3, 3)), gts[0][0].cam_R_obj)


def test_toy_dataset_is_complete(toy_root):
    ds = bop.BopDataset(toy_root)
    scene = ds.scene("test", 1)
    assert scene.im_ids == [0, 1, 2]
    for im_id in scene.im_ids:
        rgb, depth = scene.load_rgb(im_id), scene.load_depth(im_id)
        assert rgb.shape == (240, 320, 3) and depth.shape == (240, 320)
        for gt_id, info in enumerate(scene.gt_info[im_id]):
            mask, visib = scene.load_mask(im_id, gt_id), scene.load_mask(im_id, gt_id, visible=True)
            assert (visib <= mask).all() and visib.sum() == info.px_count_visib
    assert len(ds.models_info()[2].symmetries_continuous) == 1
    # the toolkit's targets: each object of each image once (both visible above 0.1 here)
    targets = [(t.scene_id, t.im_id, t.obj_id, t.inst_count) for t in ds.targets()]
    assert targets == [(1, im_id, obj_id, 1) for im_id in scene.im_ids for obj_id in (1, 2)]


# --------------------------------------------------------------------------- bad input


def write(path, content):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


GOOD_CAM = {"cam_K": [500, 0, 320, 0, 500, 240, 0, 0, 1], "depth_scale": 1.0}
GOOD_GT = {"obj_id": 1, "cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [0, 0, 500]}


@pytest.mark.parametrize(
    ("loader", "content", "field", "reason"),
    [
        (bop.load_scene_camera, '{"0": {"cam_K": [1, 2}', None, "malformed JSON at line 1"),
        (
            bop.load_scene_camera,
            {"0": {"cam_K": [500, 0, 320, 0, 500, 240]}},
            '"0".cam_K',
            "9 numbers",
        ),
        (bop.load_scene_camera, {"0": {"depth_scale": 1}}, '"0".cam_K', "missing"),
        (
            bop.load_scene_camera,
            {"0": {**GOOD_CAM, "depth_scale": -1}},
            '"0".depth_scale',
            "positive",
        ),
        (
            bop.load_scene_gt,
            {"0": [GOOD_GT, {**GOOD_GT, "cam_R_m2c": [1, 0, 0, 0, 2, 0, 0, 0, 1]}]},
            '"0"[1].cam_R_m2c',
            "not a rotation",
        ),
        (
            bop.load_scene_gt,
            {"0": [{**GOOD_GT, "cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, -1]}]},
            '"0"[0].cam_R_m2c',
            "determinant",
        ),
        (bop.load_scene_gt, {"0": [{**GOOD_GT, "obj_id": "one"}]}, '"0"[0].obj_id', "integer"),
        (
            bop.load_scene_gt,
            {"0": [{**GOOD_GT, "cam_t_m2c": [0, 0]}]},
            '"0"[0].cam_t_m2c',
            "3 numbers",
        ),
        (bop.load_models_info, {"1": {"diameter": 0, "min_x": 0}}, '"1".diameter', "positive"),
        (bop.load_targets, [{"scene_id": 1, "obj_id": 2, "inst_count": 1}], "[0].im_id", "missing"),
    ],
)
def test_bad_json_names_file_and_field(tmp_path, loader, content, field, reason):
    path = write(tmp_path / "f.json", content)
    with pytest.raises(DataError) as err:
        loader(path)
    assert err.value.path == path and err.value.field == field
    assert reason in str(err.value) and "\n" not in str(err.value)


def test_missing_model_and_unknown_object(toy_copy):
    ds = bop.BopDataset(toy_copy)
    (toy_copy / "models" / "obj_000002.ply").unlink()
    with pytest.raises(DataError, match=r"obj_000002\.ply: model file not found"):
        ds.load_model(2)
    with pytest.raises(DataError, match='"9": unknown obj_id'):
        ds.load_model(9)


def test_missing_dataset_and_split(tmp_path, toy_root):
    with pytest.raises(DataError, match="dataset folder not found"):
        bop.BopDataset(tmp_path / "nothing")
    with pytest.raises(DataError, match=r"split not found \(have: test"):
        bop.BopDataset(toy_root).scene_ids("train_pbr")


def test_each_test_split_reads_its_own_targets(tmp_path):
    """BOP's ``test`` reads test_targets_bop19.json; another split ours wrote (``test5``) reads
    its own file, and falls back to BOP's name when it has none."""
    dataset = bop.BopDataset(tmp_path)
    assert dataset.targets_path("test5") == tmp_path / "test_targets_bop19.json"
    save_json(tmp_path / "test5_targets_bop19.json", [])
    save_json(tmp_path / "test_targets_bop19.json", [])
    assert dataset.targets_path("test5") == tmp_path / "test5_targets_bop19.json"
    assert dataset.targets_path("test") == tmp_path / "test_targets_bop19.json"
