"""The batch lever of ``experiments/near_head.py``: a smaller batch over more steps keeps the
recipe's schedule, validations and budget at the same views seen."""

import argparse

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
