"""The curriculum lever of ``experiments/curriculum.py``: two stages that together keep the
recipe's budget, the second starting from the first's weights, and one curve across both."""

import importlib.util
from pathlib import Path

from ncf.app.demo import POSE_TRAINING
from ncf.runs import append_csv, read_csv

SCRIPT = Path(__file__).resolve().parents[2] / "experiments" / "curriculum.py"


def curriculum():
    spec = importlib.util.spec_from_file_location("curriculum", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_stages_keep_the_recipes_budget_and_chain_their_weights(tmp_path):
    recipe = POSE_TRAINING
    easy, full = curriculum().stages(recipe, "train_clean_2", 5000, tmp_path)
    assert easy.steps + full.steps == recipe.steps
    assert (easy.split, full.split) == ("train_clean_2", recipe.split)
    assert full.init_from == easy.out and easy.init_from is None
    assert Path(easy.out).parent == Path(full.out).parent == tmp_path
    for stage in (easy, full):  # one change: the data of the first steps
        for field in ("lr", "schedule", "warmup_steps", "batch_size", "preset", "near_weight"):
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
