import json

import numpy as np
import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.bop import BopDataset
from ncf.errors import DataError
from ncf.eval.analysis import _bin_of, inlier_fractions
from ncf.inference.correspondence_files import (
    correspondence_path,
    load_correspondences,
    save_correspondences,
)
from tests.conftest import BOP_EVAL_CHECK


def test_inlier_fractions_split_the_visible_and_the_hidden_surface(toy_root, tmp_path):
    scene = BopDataset(toy_root).scene("test", 1)
    gt, info = scene.gt[0][0], scene.gt_info[0][0]
    y = BopDataset(toy_root).load_model(gt.obj_id).vertices
    x = y @ gt.cam_R_obj.T + gt.cam_t_obj
    path = correspondence_path(tmp_path, 1, 0, gt.obj_id)
    save_correspondences(path, x, y)
    b = _bin_of(info.visib_fract)
    exact = inlier_fractions(toy_root, "test", tmp_path)
    assert exact.all[b] == 1.0 and exact.visible[b] == 1.0 and exact.invisible[b] == 1.0
    assert exact.counts[b] == 1 and sum(exact.counts) == 1
    # Wrong predictions for the far half of the object, which the camera mostly cannot see.
    far = x[:, 2] > gt.cam_t_obj[2]
    wrong = y.copy()
    wrong[far] += 100.0
    save_correspondences(path, x, wrong)
    stats = inlier_fractions(toy_root, "test", tmp_path)
    assert stats.all[b] == pytest.approx(1.0 - far.mean(), abs=1e-6)
    assert stats.visible[b] > 0.8 and stats.invisible[b] < stats.visible[b] - 0.3


def test_correspondence_files_are_checked(tmp_path):
    save_correspondences(tmp_path / "a.safetensors", np.zeros((4, 3)), np.zeros((4, 3)))
    cam, obj = load_correspondences(tmp_path / "a.safetensors")
    assert cam.shape == obj.shape == (4, 3)
    (tmp_path / "b.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(DataError, match="not a correspondence file"):
        load_correspondences(tmp_path / "b.safetensors")


def test_analyze_compares_methods(tmp_path):
    results = BOP_EVAL_CHECK / "harnesscheck_lmo-test.csv"
    if not results.is_file():
        pytest.skip("bop_eval_check data not found")
    other = tmp_path / "other_lmo-test.csv"
    lines = results.read_text().split("\n")
    other.write_text("\n".join(lines[:-1]))  # no estimate for the last target
    result = CliRunner().invoke(
        app, ["analyze", "--dataset", str(BOP_EVAL_CHECK / "lmo"), "--results", str(results),
              "--results", str(other), "--out", str(tmp_path / "an")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    table = json.loads((tmp_path / "an" / "ar_table.json").read_text())
    assert table[-1] == {"obj_id": "AR", "harnesscheck": 0.718, "other": pytest.approx(0.718)}
    mssd = json.loads((tmp_path / "an" / "mssd_by_visibility.json").read_text())
    d1, d6 = 123.28828005937953, 100.00004276899085
    # Fully visible: images 0, 1, 2 (errors 4.98, 1.77, 2.16 mm) and image 4 (∞ → capped at 1).
    expected = (4.982441566078531 / d1 + 1.7680133020018955 / d1 + 2.164485953910782 / d6 + 1) / 4
    assert mssd["harnesscheck"][4] == pytest.approx(expected, rel=1e-6)
    assert mssd["other"][4] == pytest.approx((expected * 4 - 1) / 3, rel=1e-6)
    assert mssd["harnesscheck"][2] == pytest.approx(12.0 / d1) and mssd["harnesscheck"][0] is None
    assert (tmp_path / "an" / "analysis.png").stat().st_size > 10_000
