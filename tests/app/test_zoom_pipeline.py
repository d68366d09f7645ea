"""Zoom mode end to end on tiny data, through the command line: train (NCF and the detector) →
detect → estimate (own detector, GT boxes, a detections file, no detections) → evaluate."""

import json

import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.bop.results import read_results

runner = CliRunner()


def invoke(*args):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def runs(toy_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("zoom_cli")
    common = ["--dataset", toy_root, "--split", "test", "--obj-ids", "1,2", "--steps", "4",
              "--batch-size", "2", "--optimizer", "adam", "--lr", "1e-3"]  # fmt: skip
    invoke("train", *common, "--preset", "zoom-tiny", "--out", out / "ncf",
           "--zoom-samples-near-surface", "400", "--zoom-samples-in-ball", "100",
           "--zoom-samples-inside", "100", "--zoom-samples-outside", "100",
           "--zoom-samples-per-view", "64", "--val-split", "test", "--val-every", "4",
           "--val-poses", "2")  # fmt: skip
    invoke("train", *common, "--preset", "detector-tiny", "--method", "detector", "--out",
           out / "detector")  # fmt: skip
    invoke("train", *common, "--preset", "zoom-tiny", "--method", "bl-full", "--out",
           out / "bl", "--zoom-samples-mask-pixels", "64",
           "--zoom-samples-other-pixels", "64")  # fmt: skip
    return out


def test_train_detect_estimate_evaluate(runs, toy_root, tmp_path):
    dets = tmp_path / "dets.json"
    invoke("detect", "--run", runs / "detector", "--dataset", toy_root, "--out", dets)
    invoke("evaluate", "--dataset", toy_root, "--detections", dets, "--out", tmp_path / "eval")
    rows = json.loads((tmp_path / "eval" / "detection_scores.json").read_text())
    assert rows[-1]["obj_id"] == "all" and 0.0 <= rows[-1]["recall_bbox_obj"] <= 1.0
    precision = json.loads((tmp_path / "eval" / "detection_precision.json").read_text())
    assert precision["instances"] == rows[-1]["instances"]
    # the sweep counts every detection: at its lowest score it finds what the best boxes did
    assert precision["sweep"][0]["recall"] >= rows[-1]["recall_bbox_obj"] - 1e-9
    for name, source in (("own", ["--run", runs / "detector"]), ("gt", ["--detections", "gt"]),
                         ("file", ["--detections", dets])):  # fmt: skip
        csv = tmp_path / f"ncf{name}_toy-test.csv"
        invoke("estimate", "--run", runs / "ncf", *source, "--dataset", toy_root, "--out", csv,
               "--levels", "1")  # fmt: skip
        estimates = read_results(csv)
        assert all(e.obj_id in (1, 2) for e in estimates)
        invoke("evaluate", "--dataset", toy_root, "--results", csv, "--out", tmp_path / "eval")
        scores = json.loads((tmp_path / "eval" / csv.stem / "scores_bop19.json").read_text())
        assert 0.0 <= scores["bop19_average_recall"] <= 1.0
    gt_rows = read_results(tmp_path / "ncfgt_toy-test.csv")
    assert len(gt_rows) >= 1  # one estimate per GT box (those with a pose)


def test_no_detection_means_no_estimate_not_an_error(runs, toy_root, tmp_path):
    empty = tmp_path / "none.json"
    empty.write_text("[]")
    csv = tmp_path / "x_toy-test.csv"
    invoke("estimate", "--run", runs / "ncf", "--detections", empty, "--dataset", toy_root,
           "--out", csv)  # fmt: skip
    assert read_results(csv) == []


def test_a_zoom_run_without_detections_is_one_line(runs, toy_root, tmp_path):
    args = ["estimate", "--run", runs / "ncf", "--dataset", toy_root, "--out",
            tmp_path / "x_toy-test.csv"]  # fmt: skip
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == 2 and "need detections" in result.stderr


@pytest.mark.parametrize("run", ["ncf", "bl"])
def test_visualize_any_run(runs, toy_root, tmp_path, run):
    """viz never asks which method it holds: a baseline run gives the overlay and its
    correspondences (no surface), a zoom NCF run also the reconstructed surface."""
    result = invoke("visualize", "--run", runs / run, "--dataset", toy_root, "--scene-id", "1",
                    "--im-id", "0", "--out", tmp_path / run)  # fmt: skip
    assert "overlay" in result.output and (tmp_path / run / "overlay.png").is_file()
    assert (tmp_path / run / "correspondences.png").is_file()


def test_visualize_a_full_image_baseline_run(tiny_baseline_run, toy_root, tmp_path):
    invoke("visualize", "--run", tiny_baseline_run, "--dataset", toy_root, "--scene-id", "1",
           "--im-id", "0", "--out", tmp_path)  # fmt: skip
    assert (tmp_path / "overlay.png").is_file() and not (tmp_path / "mesh.ply").exists()


def test_defaults_stores_a_runs_test_time_settings_and_refuses_bad_ones(runs, tmp_path):
    import shutil

    run = shutil.copytree(runs / "ncf", tmp_path / "ncf")
    assert "ray band none; query voxel diameter / 16" in invoke("defaults", run).output
    stored = invoke("defaults", run, "--ray-band", "2", "--zoom-cells", "12").output
    assert "ray band 2 voxels; query voxel diameter / 12" in stored
    assert json.loads((run / "config.json").read_text())["model"]["zoom"]["ray_band"] == 2.0
    before = (run / "config.json").read_text()
    for args, message in (([run, "--ray-band", "-1"], "--ray-band"),
                          ([run, "--zoom-cells", "0"], "--zoom-cells"),
                          ([runs / "bl", "--ray-band", "2"], "the ray band is NCF's"),
                          ([tmp_path, "--ray-band", "2"], "config.json")):  # fmt: skip
        result = runner.invoke(app, ["defaults", *map(str, args)])
        assert result.exit_code == 2 and message in result.output, result.output
    assert (run / "config.json").read_text() == before
