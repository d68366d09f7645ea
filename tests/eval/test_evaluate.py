import json
import math
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.errors import DataError
from ncf.eval.evaluate import evaluate, write_evaluation
from tests.conftest import BOP_EVAL_CHECK

RESULTS = BOP_EVAL_CHECK / "harnesscheck_lmo-test.csv"


@pytest.fixture(scope="module")
def check():
    if not RESULTS.is_file():
        pytest.skip(f"bop_eval_check data not found at {BOP_EVAL_CHECK}")
    return evaluate(BOP_EVAL_CHECK / "lmo", "test", RESULTS)


def test_scores_equal_the_official_toolkit_exactly(check):
    expected = json.loads((BOP_EVAL_CHECK / "expected" / "scores_bop19.json").read_text())
    assert check.scores == expected


def test_per_estimate_errors_match_the_toolkit(check, tmp_path):
    write_evaluation(tmp_path, check)
    for folder in sorted((BOP_EVAL_CHECK / "expected").glob("error=*")):
        expected = json.loads((folder / "errors_000002.json").read_text())
        ours = json.loads((tmp_path / folder.name / "errors_000002.json").read_text())
        assert len(ours) == len(expected), folder.name
        for a, b in zip(ours, expected, strict=True):
            assert (a["im_id"], a["obj_id"], a["est_id"]) == (b["im_id"], b["obj_id"], b["est_id"])
            assert a["gt_visib_fracts"] == pytest.approx(b["gt_visib_fracts"])
            for gt_id, values in b["errors"].items():
                mine, theirs = a["errors"][gt_id][0], values[0]
                if math.isinf(theirs):
                    assert math.isinf(mine)
                elif folder.name.startswith("error=vsd"):
                    assert abs(mine - theirs) <= 1e-3
                else:
                    assert mine == pytest.approx(theirs, rel=1e-6)


def test_without_depth_vsd_is_left_out_and_said(tmp_path):
    if not RESULTS.is_file():
        pytest.skip("bop_eval_check data not found")
    root = shutil.copytree(BOP_EVAL_CHECK / "lmo", tmp_path / "lmo")
    shutil.rmtree(root / "test" / "000002" / "depth")
    ev = evaluate(root, "test", RESULTS)
    assert "bop19_average_recall_vsd" not in ev.scores and "bop19_average_recall" not in ev.scores
    assert ev.scores["average_recall_mssd_mspd"] == pytest.approx((0.78 + 0.76) / 2)
    assert any("VSD not computed" in n for n in ev.notes)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda f: f.replace("2,1,5,0.8,-0.85", "2,1,5,0.8,-1.85"), "line 3.R"),
        (lambda f: f.replace("2,2,6,0.7", "2,2,7,0.7"), "line 4.obj_id"),
        (lambda f: f.replace("2,3,1,0.6,", "2,3,0.6,"), "line 5"),
    ],
)
def test_bad_results_name_the_line(tmp_path, change, field):
    if not RESULTS.is_file():
        pytest.skip("bop_eval_check data not found")
    bad = tmp_path / "bad_lmo-test.csv"
    bad.write_text(change(RESULTS.read_text()))
    with pytest.raises(DataError) as err:
        evaluate(BOP_EVAL_CHECK / "lmo", "test", bad)
    assert err.value.field == field
    result = CliRunner().invoke(
        app, ["evaluate", "--dataset", str(BOP_EVAL_CHECK / "lmo"), "--results", str(bad),
              "--out", str(tmp_path / "out")],
    )  # fmt: skip
    assert result.exit_code == 2 and field in result.stderr and "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_cli_writes_scores_and_tables(tmp_path):
    if not RESULTS.is_file():
        pytest.skip("bop_eval_check data not found")
    result = CliRunner().invoke(
        app, ["evaluate", "--dataset", str(BOP_EVAL_CHECK / "lmo"), "--results", str(RESULTS),
              "--out", str(tmp_path)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "bop19_average_recall               0.7180" in result.stdout
    folder = tmp_path / "harnesscheck_lmo-test"  # OUT/RESULT_NAME, as the toolkit
    scores = json.loads((folder / "scores_bop19.json").read_text())
    assert scores["bop19_average_recall"] == 0.718
    rows = json.loads((folder / "per_object.json").read_text())
    assert [r["obj_id"] for r in rows] == ["1", "5", "6", "8"]
    assert np.isclose(rows[3]["ar"], 0.0)
    # Object 1's AR_MSSD 0.95 over 2 instances × 10 thresholds: one miss, at 0.05 d only.
    assert np.isclose(rows[0]["ar_mssd"], 0.95)
    assert [r["recall_mssd_0.1d"] for r in rows] == [1.0, 1.0, 1.0, 0.0]
    assert (folder / "per_visibility.md").read_text().startswith("| visibility |")


def test_the_file_name_says_dataset_and_split_and_a_mismatch_is_refused(toy_root, tmp_path):
    """As the toolkit: the name gives dataset, split and split type; a BOP dataset name of
    another image size than the folder's (LM-O's 640×480 for the 320×240 toy) is refused."""
    from ncf.bop.results import Estimate, write_results

    rows = [Estimate(1, 0, 1, 1.0, np.eye(3), np.array([0.0, 0.0, 500.0]), 0.1)]
    for name in ("x_lmo-test.csv", "results.csv", "y_toy-test.csv"):
        write_results(tmp_path / name, rows)
    runner = CliRunner()

    def run(*args):
        return runner.invoke(app, ["evaluate", "--dataset", str(toy_root), "--out",
                                   str(tmp_path / "eval"), *args])  # fmt: skip

    wrong = run("--results", str(tmp_path / "x_lmo-test.csv"))
    assert wrong.exit_code == 2 and "dataset lmo (640×480)" in wrong.stderr
    assert "320×240" in wrong.stderr and not (tmp_path / "eval").exists()
    plain = run("--results", str(tmp_path / "results.csv"))
    assert plain.exit_code == 2 and "METHOD_DATASET-SPLIT" in plain.stderr
    forced = run("--results", str(tmp_path / "results.csv"), "--dataset-name", "toy",
                 "--split", "test")  # fmt: skip
    assert forced.exit_code == 0, forced.output
    ok = run("--results", str(tmp_path / "y_toy-test.csv"))
    assert ok.exit_code == 0, ok.output
    assert sorted(p.name for p in (tmp_path / "eval").iterdir()) == ["results", "y_toy-test"]


def test_a_split_type_in_the_name_is_the_split_folder():
    from ncf.eval.params import parse_result_filename

    name = parse_result_filename("my-method_tless-test-primesense_v2.csv")
    assert (name.method, name.dataset, name.split_folder) == ("my-method", "tless",
                                                              "test_primesense")  # fmt: skip
    with pytest.raises(ValueError):
        parse_result_filename("nounderscore.csv")
