"""The levers of ``experiments/near_head.py``: a smaller batch over more steps keeps the
recipe's schedule, validations and budget at the same views seen; the optimiser and warm-up
levers change that setting of the recipe's NCF run and no other."""

import argparse

import pytest

from ncf.training.recipes import recipe
from tests.conftest import experiment_script

POSE_TRAINING = recipe("demo-pose").config(dataset="", split="", obj_ids=(1,), out="")



def near_head():
    return experiment_script("near_head")


@pytest.mark.parametrize("batch", [8, 32])
def test_a_batch_keeps_the_schedule_in_views(batch):
    recipe = POSE_TRAINING
    cfg = near_head().same_views(recipe, batch, argparse.ArgumentParser())
    assert cfg.batch_size == batch
    for field in ("steps", "warmup_steps", "val_every"):
        assert batch * getattr(cfg, field) == recipe.batch_size * getattr(recipe, field), field
    assert cfg.lr == recipe.lr and cfg.schedule == recipe.schedule


@pytest.mark.parametrize("batch", [7, 0])
def test_a_batch_that_does_not_divide_the_views_is_refused(batch):
    with pytest.raises(SystemExit) as exit_:
        near_head().same_views(POSE_TRAINING, batch, argparse.ArgumentParser(prog="near_head.py"))
    assert exit_.value.code == 2


def test_a_lever_is_the_runs_recipe_with_the_options_given_last():
    line = near_head().lever_arguments(["box_ncf", "--optimizer", "adamw", "--warmup-steps",
                                        "2000"])  # fmt: skip
    assert line[:2] == ["--recipe", "demo-ncf"]
    assert line[-4:] == ["--optimizer", "adamw", "--warmup-steps", "2000"]
    assert near_head().lever_arguments(["ruler_ncf"])[:2] == ["--recipe", "demo-ncf-thin"]
    batch = near_head().lever_arguments(["box_ncf", "--batch", "32"])
    assert batch[batch.index("--steps") + 1] == "10000"
