"""Generated broken inputs: every loader either returns or raises DataError (one line naming
the file), and `ncf check-dataset` exits 2 with one line per problem — never a traceback."""

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import ncf.bop as bop_files
from ncf.app.cli import app
from ncf.bop.images import read_depth, read_mask, read_rgb
from ncf.bop.ply import read_ply
from ncf.bop.results import read_results
from ncf.errors import DataError

runner = CliRunner()
CASES = settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])

numbers = st.one_of(
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 1e308, float("nan"), float("inf")]),
)
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=8)),
    lambda inner: st.one_of(
        st.lists(inner, max_size=12), st.dictionaries(st.text(max_size=6), inner, max_size=6)
    ),
    max_leaves=30,
)


def json_text(value) -> str:
    # NaN / inf are not JSON, but files from the wild contain them (Python's json writes them).
    return json.dumps(value, allow_nan=True)


def entries(keys: dict) -> st.SearchStrategy:
    """A BOP-like dict of im_id → entry with plausible keys and wrong values."""
    entry = st.fixed_dictionaries(
        {}, optional={k: st.one_of(v, json_values) for k, v in keys.items()}
    )
    keys_ = st.sampled_from(["0", "1", "x", "-3", "1e3"])
    return st.dictionaries(keys_, st.one_of(entry, json_values), max_size=3)


def nine():
    return st.lists(numbers, min_size=0, max_size=12)


LOADERS = {
    "scene_gt.json": (bop_files.load_scene_gt, st.dictionaries(
        st.sampled_from(["0", "1", "a"]),
        st.lists(st.fixed_dictionaries({}, optional={
            "obj_id": numbers, "cam_R_m2c": nine(), "cam_t_m2c": nine()}), max_size=3),
        max_size=2)),
    "scene_camera.json": (bop_files.load_scene_camera, entries(
        {"cam_K": nine(), "depth_scale": numbers, "cam_R_w2c": nine(), "cam_t_w2c": nine()})),
    "scene_gt_info.json": (bop_files.load_scene_gt_info, entries(
        {"visib_fract": numbers, "bbox_obj": nine(), "px_count_visib": numbers})),
    "models_info.json": (bop_files.load_models_info, entries(
        {"diameter": numbers, "min_x": numbers, "size_x": numbers,
         "symmetries_discrete": st.lists(nine(), max_size=2)})),
    "test_targets_bop19.json": (bop_files.load_targets, st.lists(st.fixed_dictionaries({},
        optional={"scene_id": numbers, "im_id": numbers, "obj_id": numbers,
                  "inst_count": numbers}), max_size=3)),
    "camera.json": (bop_files.load_sensor_camera, st.fixed_dictionaries({}, optional={
        "fx": numbers, "fy": numbers, "cx": numbers, "cy": numbers, "width": numbers,
        "height": numbers, "depth_scale": numbers})),
}  # fmt: skip


def accepts_or_reports(loader, path):
    try:
        loader(path)
    except DataError as error:
        message = str(error)
        assert "\n" not in message and str(path) in message


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_structured_garbage_is_reported(name, tmp_path):
    loader, strategy = LOADERS[name]

    @CASES
    @given(strategy)
    def run(value):
        path = tmp_path / name
        path.write_text(json_text(value))
        accepts_or_reports(loader, path)

    run()


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_truncated_and_arbitrary_text_is_reported(name, toy_root, tmp_path):
    loader, _ = LOADERS[name]
    source = {
        "scene_gt.json": toy_root / "test" / "000001" / "scene_gt.json",
        "scene_camera.json": toy_root / "test" / "000001" / "scene_camera.json",
        "scene_gt_info.json": toy_root / "test" / "000001" / "scene_gt_info.json",
        "models_info.json": toy_root / "models" / "models_info.json",
        "test_targets_bop19.json": toy_root / "test_targets_bop19.json",
        "camera.json": toy_root / "camera.json",
    }[name]
    good = source.read_text()

    @CASES
    @given(st.integers(0, len(good)), st.text(max_size=20))
    def run(cut, junk):
        path = tmp_path / name
        path.write_text(good[:cut] + junk)
        accepts_or_reports(loader, path)

    run()
    (tmp_path / name).write_text("")
    accepts_or_reports(loader, tmp_path / name)


@CASES
@given(st.lists(st.text(alphabet="0123456789,. -eEnaif\t", max_size=80), max_size=6))
def test_results_csv_garbage_is_reported(tmp_path_factory, lines):
    path = tmp_path_factory.mktemp("csv") / "m_lmo-test.csv"
    path.write_text("\n".join(["scene_id,im_id,obj_id,score,R,t,time", *lines]))
    accepts_or_reports(read_results, path)


@CASES
@given(st.binary(max_size=300))
def test_bytes_named_as_images_and_models_are_reported(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("img")
    for name, reader in (("a.png", read_rgb), ("b.png", read_mask), ("c.ply", read_ply),
                         ("d.png", lambda p: read_depth(p, 0.1))):  # fmt: skip
        (folder / name).write_bytes(data)
        accepts_or_reports(reader, folder / name)


def test_a_text_file_named_png_is_reported(tmp_path):
    (tmp_path / "x.png").write_text("this is not an image")
    with pytest.raises(DataError, match=r"x\.png"):
        read_rgb(tmp_path / "x.png")


def test_non_orthonormal_rotation_and_huge_numbers_are_reported(tmp_path):
    path = tmp_path / "scene_gt.json"
    path.write_text(json.dumps({"0": [{"obj_id": 1, "cam_R_m2c": [2, 0, 0, 0, 1, 0, 0, 0, 1],
                                       "cam_t_m2c": [0, 0, 500]}]}))  # fmt: skip
    with pytest.raises(DataError, match="cam_R_m2c"):
        bop_files.load_scene_gt(path)
    eye = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    huge = json.dumps({"0": [{"obj_id": 1, "cam_R_m2c": eye, "cam_t_m2c": [0, 0, 1e400]}]})
    path.write_text(huge.replace("Infinity", "1e400"))  # a number beyond float range
    with pytest.raises(DataError, match="cam_t_m2c"):
        bop_files.load_scene_gt(path)


def test_a_texture_outside_the_model_folder_is_refused(tmp_path):
    ply = tmp_path / "models" / "obj_000001.ply"
    ply.parent.mkdir()
    ply.write_text("ply\nformat ascii 1.0\ncomment TextureFile ../../../etc/passwd\n"
                   "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                   "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                   "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")  # fmt: skip
    with pytest.raises(DataError, match="outside the model folder"):
        read_ply(ply)


CHECK_TARGETS = ["test/000001/scene_gt.json", "test/000001/scene_camera.json",
                 "test/000001/scene_gt_info.json", "models/models_info.json", "camera.json",
                 "test_targets_bop19.json"]  # fmt: skip


@pytest.mark.parametrize("relative", CHECK_TARGETS)
def test_check_dataset_never_shows_a_traceback(relative, toy_root, tmp_path):
    @settings(max_examples=8, suppress_health_check=list(HealthCheck))
    @given(json_values)
    def run(value):
        root = tmp_path / "ds"
        if root.exists():
            shutil.rmtree(root)
        shutil.copytree(toy_root, root)
        (root / relative).write_text(json_text(value))
        result = runner.invoke(app, ["check-dataset", str(root)])
        assert result.exception is None or isinstance(result.exception, SystemExit), result.output
        assert "Traceback" not in result.output
        assert result.exit_code in (0, 2)

    run()


def test_wrong_image_size_is_reported_by_check_dataset(toy_copy):
    import cv2

    rgb = next((toy_copy / "test" / "000001" / "rgb").iterdir())
    cv2.imwrite(str(rgb), np.zeros((10, 10, 3), np.uint8))
    result = runner.invoke(app, ["check-dataset", str(toy_copy)])
    assert result.exit_code == 2
    assert rgb.name in result.output
