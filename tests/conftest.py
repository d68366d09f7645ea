"""Shared fixtures: devices, the toy dataset, real LM-O data in ../shared (skipped if absent)."""

from __future__ import annotations

import atexit
import importlib.util
import os
import shutil
import tempfile
import types
from pathlib import Path

import pytest
import torch
from hypothesis import settings

from ncf.cache import cache_folder
from ncf.synth.toy import write_toy_dataset

# ncf's cache (zoom mode's query points) of this session's tests, never the user's: subprocesses
# the tests start inherit it.
USER_CACHE = cache_folder()
"""The user's cache (optional data a test may use where it was fetched: ImageNet weights)."""
os.environ["NCF_CACHE"] = tempfile.mkdtemp(prefix="ncf-test-cache-")
atexit.register(shutil.rmtree, os.environ["NCF_CACHE"], True)

# Derandomised: a property test that fails, fails the same way on every run and machine.
settings.register_profile("ncf", derandomize=True, deadline=None, max_examples=25)
settings.load_profile("ncf")

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
LMO = SHARED / "lmo"
BOP_EVAL_CHECK = SHARED / "bop_eval_check"

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def experiment_script(name: str) -> types.ModuleType:
    """``experiments/NAME.py`` as a module (the scripts are not a package), its ``main`` not
    run."""
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(params=DEVICES)
def device(request) -> str:
    return request.param


@pytest.fixture(scope="session")
def toy_root(tmp_path_factory) -> Path:
    """A toy BOP dataset written once per session; tests must not modify it (copy it)."""
    return write_toy_dataset(tmp_path_factory.mktemp("toy") / "toy", num_images=3, seed=0)


@pytest.fixture
def toy_copy(toy_root, tmp_path) -> Path:
    """A private copy of the toy dataset that a test may break."""
    return Path(shutil.copytree(toy_root, tmp_path / "toy"))


@pytest.fixture(scope="session")
def lmo_root() -> Path:
    if not (LMO / "test" / "000002" / "scene_gt.json").is_file():
        pytest.skip(f"real LM-O data not found at {LMO}")
    return LMO


TINY_RUN_OPTIONS = (
    "--split", "test", "--obj-ids", "1", "--preset", "tiny", "--batch-size", "2", "--lr", "1e-3",
    "--optimizer", "adam", "--checkpoint-every", "20", "--no-augment",
    "--samples-near-surface", "600", "--samples-in-sphere", "100", "--samples-in-frustum", "100",
    "--samples-inside", "150", "--samples-outside", "150",
)  # fmt: skip
"""``ncf train`` options of :func:`tiny_run`'s settings (with --dataset, --out, --steps): what
resuming it takes."""


@pytest.fixture(scope="session")
def tiny_run(toy_root, tmp_path_factory) -> Path:
    """A tiny-preset run trained briefly on the toy dataset's object 1 (a box): enough to have
    a real run folder, not a good model."""
    from ncf.config import SampleConfig, TrainConfig
    from ncf.training.loop import train

    out = tmp_path_factory.mktemp("runs") / "tiny"
    samples = SampleConfig(near_surface=600, in_sphere=100, in_frustum=100, inside=150, outside=150)
    train(TrainConfig(dataset=str(toy_root), split="test", obj_ids=(1,), out=str(out),
                      preset="tiny",
                      steps=20, batch_size=2, lr=1e-3, optimizer="adam", checkpoint_every=20,
                      samples=samples, augment=False))  # fmt: skip
    return out


@pytest.fixture(scope="session")
def tiny_baseline_run(toy_root, tmp_path_factory) -> Path:
    """A briefly trained tiny BL-visib run on the toy dataset's object 1."""
    from ncf.config import SampleConfig, TrainConfig
    from ncf.training.loop import train

    out = tmp_path_factory.mktemp("runs") / "tiny_bl"
    train(TrainConfig(dataset=str(toy_root), split="test", obj_ids=(1,), out=str(out),
                      preset="tiny",
                      method="bl-visib", steps=20, batch_size=2, lr=1e-3, optimizer="adam",
                      checkpoint_every=20, augment=False,
                      samples=SampleConfig(mask_pixels=300, other_pixels=300)))  # fmt: skip
    return out
