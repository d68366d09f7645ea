"""The curriculum lever of ``experiments/curriculum.py``: two stages that together keep the
recipe's budget, the second starting from the first's weights, and one curve across both."""

from pathlib import Path

import pytest

from ncf.runs import append_csv, read_csv
from ncf.training.recipes import recipe
from tests.conftest import experiment_script

POSE_TRAINING = recipe("demo-pose").config(dataset="", split="", obj_ids=(1,), out="")



def curriculum():
    return experiment_script("curriculum")


def test_the_stages_keep_the_recipes_budget_and_chain_their_weights(tmp_path):
    recipe = POSE_TRAINING
    easy, full = curriculum().stages(recipe, "train_clean_2", 5000, tmp_path)
    assert easy.steps + full.steps == recipe.steps
    assert (easy.split, full.split) == ("train_clean_2", recipe.split)
    assert full.init_from == easy.out and easy.init_from is None
    assert Path(easy.out).parent == Path(full.out).parent == tmp_path
    for stage in (easy, full):  # one change: the data of the first steps
        for field in ("lr", "schedule", "warmup_steps", "batch_size", "preset", "loss"):
            assert getattr(stage, field) == getattr(recipe, field), field


def test_the_curve_counts_the_second_stage_on_from_the_first(tmp_path):
    for stage, rows in (("easy", [(1250, 20000, 300.0, 20.0), (2500, 40000, 610.0, 18.0)]),
                        ("full", [(1250, 20000, 330.0, 15.0)])):  # fmt: skip
        for step, views, seconds, error in rows:
            append_csv(tmp_path / stage / "val.csv", {"step": step, "views": views,
                                                      "seconds": seconds, "coord": error})
    out = tmp_path / "curve.csv"
    curriculum().joined_curve(tmp_path / "easy", tmp_path / "full", out)
    curriculum().joined_curve(tmp_path / "easy", tmp_path / "full", out)  # rewritten, not appended
    rows = read_csv(out)
    assert [(r["stage"], r["step"], r["views"], r["seconds"], r["coord"]) for r in rows] == [
        (1, 1250, 20000, 300.0, 20.0), (1, 2500, 40000, 610.0, 18.0),
        (2, 3750, 60000, 940.0, 15.0)]  # fmt: skip


def test_a_lever_starts_from_the_recipes_ncf_runs_only(tmp_path):
    from ncf.app.demo_training import recipe_ncf_run

    assert recipe_ncf_run(tmp_path, tmp_path, "box_ncf").obj_ids == (2,)
    for name in ("box_bl-full", "detector", "plate_ncf"):
        with pytest.raises(ValueError, match=rf"{name} \(one of pebble_ncf, box_ncf"):
            recipe_ncf_run(tmp_path, tmp_path, name)
