"""The shipped LM-O runs (ncf/weights/lmo): they carry no meshes and take the dataset's; on a
real LM-O image (when the data is here) the command of their model card estimates every
target."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.bop import BopDataset
from ncf.bop.results import read_results
from ncf.errors import DataError
from ncf.methods.registry import load_estimator
from ncf.runs import Run
from ncf.runs.folder import SHIPPED_MODELS

SHIPPED = Path(__file__).resolve().parents[2] / "ncf" / "weights" / "lmo"
LMO_IDS = (1, 5, 6, 8, 9, 10, 11, 12)


@pytest.mark.parametrize("method", ["ncf", "detector"])
def test_a_shipped_lmo_run_is_complete_and_meshless(method):
    folder = SHIPPED / method
    run = Run.read(folder)
    assert run.obj_ids == LMO_IDS
    assert not (folder / "objects").exists() and not (folder / "state.safetensors").exists()
    assert (folder / "MODEL_CARD.md").read_text().startswith(f"# LM-O {method}")
    if method == "detector":
        load_estimator(folder, device="cpu")  # boxes need no meshes
    else:
        with pytest.raises(DataError, match="shipped without the meshes"):
            load_estimator(folder, device="cpu")
    # another dataset's models are refused, for the detector too (other objects)
    with pytest.raises(DataError, match="does not hold this run's models"):
        load_estimator(folder, device="cpu", models=SHIPPED_MODELS)


def test_the_shipped_detector_keeps_the_threshold_chosen_on_renders():
    config = json.loads((SHIPPED / "detector" / "config.json").read_text())
    assert config["model"]["detector"]["score_threshold"] == pytest.approx(0.39)


def test_the_shipped_lmo_runs_estimate_a_real_image(lmo_root, tmp_path):
    """Scene 2, image 3 of the real LM-O test images, from the image alone: every target gets
    a pose, and the detector's boxes put at least one within a tenth of its distance."""
    targets = [t for t in json.loads((lmo_root / "test_targets_bop19.json").read_text())
               if (t["scene_id"], t["im_id"]) == (2, 3)]  # fmt: skip
    (tmp_path / "targets.json").write_text(json.dumps(targets))
    csv = tmp_path / "ncf_lmo-test.csv"
    result = CliRunner().invoke(app, [
        "estimate", "--run", str(SHIPPED / "ncf"), "--run", str(SHIPPED / "detector"),
        "--dataset", str(lmo_root), "--split", "test", "--targets", str(tmp_path / "targets.json"),
        "--levels", "1", "--device", "cpu", "--out", str(csv)])  # fmt: skip
    assert result.exit_code == 0, result.output
    estimates = read_results(csv)
    assert sorted(e.obj_id for e in estimates) == sorted(t["obj_id"] for t in targets)
    gts = {gt.obj_id: gt for gt in BopDataset(lmo_root).scene("test", 2).gt[3]}
    errors = [np.linalg.norm(e.cam_t_obj - gts[e.obj_id].cam_t_obj)
              / np.linalg.norm(gts[e.obj_id].cam_t_obj) for e in estimates]  # fmt: skip
    assert min(errors) < 0.1
