"""The named recipes: the demo's runs come out of them exactly as before they were named (every
field), ``ncf train --recipe`` lists them, and options given change a recipe, defaults do not."""

import dataclasses
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ncf.app.training
from ncf.app.cli import app
from ncf.app.demo_training import training_configs
from ncf.config import LossConfig, ZoomSampleConfig
from ncf.training.recipes import RECIPES
from ncf.training.resume import train_config_from_dict

BEFORE = Path(__file__).with_name("demo_configs_before.json")
"""The demo's 13 training configs as its code gave them before the recipes were named (the
shipped runs' settings), in the training config's layout of then (λ_n as ``near_weight``)."""


def test_the_demo_runs_are_the_configs_they_were_field_by_field(tmp_path):
    before = json.loads(BEFORE.read_text())
    now = training_configs(Path("DATA"), Path("RUNS"))
    assert set(now) == set(before)
    for name, old in before.items():
        assert "near_weight" in old  # the layout before TrainConfig.loss: it still reads
        was = train_config_from_dict(old)
        for field in dataclasses.fields(was):
            assert getattr(now[name], field.name) == getattr(was, field.name), (name, field.name)


def test_an_old_style_config_dict_maps_the_head_into_the_loss():
    old = {"dataset": "d", "split": "s", "obj_ids": [1], "out": "o", "near_weight": 0.1,
           "near_delta": 2.5}  # fmt: skip
    assert train_config_from_dict(old).loss == LossConfig(near_weight=0.1, near_delta=2.5)


def invoke(*args: str, monkeypatch):
    seen = []
    monkeypatch.setattr(ncf.app.training, "run_training",
                        lambda cfg, resume, stop: seen.append(cfg))
    result = CliRunner().invoke(app, ["train", *args])
    return result, seen


def test_recipe_list_prints_every_recipe(monkeypatch):
    result, seen = invoke("--recipe", "list", monkeypatch=monkeypatch)
    assert result.exit_code == 0 and not seen
    assert [line.split()[0] for line in result.output.splitlines()] == list(RECIPES)


def test_a_recipe_with_options_given_changes_only_those(monkeypatch, tmp_path):
    data = ["--dataset", "d", "--split", "s", "--obj-ids", "4", "--out", str(tmp_path / "r")]
    result, (cfg,) = invoke("--recipe", "demo-ncf-thin", *data, "--lr", "2e-3",
                            "--zoom-samples-per-view", "2048", monkeypatch=monkeypatch)
    assert result.exit_code == 0, result.output
    plain = RECIPES["demo-ncf-thin"].config(dataset="d", split="s", obj_ids=(4,),
                                            out=str(tmp_path / "r"))  # fmt: skip
    assert plain.loss.near_weight == 0.1 and plain.seed == 1
    samples = ZoomSampleConfig(along_rays=4_000, per_view=2048)  # the recipe's rays kept
    assert cfg == dataclasses.replace(plain, lr=2e-3, zoom_samples=samples)
    result, _ = invoke("--recipe", "nope", *data, monkeypatch=monkeypatch)
    assert result.exit_code == 2 and "demo-ncf" in result.output


@pytest.mark.parametrize("name", list(RECIPES))
def test_every_recipe_is_a_valid_config(name):
    RECIPES[name].config(dataset="d", split="s", obj_ids=(1,), out="o")
