"""The levers of ``experiments/near_head.py``: a smaller batch over more steps keeps the
recipe's schedule, validations and budget at the same views seen; the optimiser and warm-up
levers change that setting of the recipe's NCF run and no other."""

import argparse
import dataclasses

import pytest

from ncf.app.demo import POSE_TRAINING
from tests.conftest import experiment_script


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


def test_the_optimiser_and_warm_up_levers_change_only_their_settings():
    recipe, shipped, _ = near_head().lever_config(["box_ncf", "--weight", "0.1"])
    cfg, _, _ = near_head().lever_config(
        ["box_ncf", "--weight", "0.1", "--optimizer", "adamw", "--warmup", "2000"]
    )
    assert shipped == "box_ncf"
    assert (recipe.optimizer, recipe.warmup_steps) == ("adam", 500)
    assert (cfg.optimizer, cfg.warmup_steps) == ("adamw", 2000)
    assert dataclasses.replace(cfg, optimizer="adam", warmup_steps=500) == recipe


@pytest.mark.parametrize("warmup", ["-1", "20000"])
def test_a_warm_up_outside_the_run_is_refused(warmup):
    with pytest.raises(SystemExit) as exit_:
        near_head().lever_config(["box_ncf", "--weight", "0.1", "--warmup", warmup])
    assert exit_.value.code == 2
