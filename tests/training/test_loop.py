import csv
import dataclasses
import itertools
import os
import subprocess
import sys

import pytest
from safetensors.torch import load_file

from ncf.config import LossConfig, SampleConfig, TrainConfig
from ncf.errors import DataError
from ncf.training.loop import train

SAMPLES = SampleConfig(near_surface=600, in_sphere=100, in_frustum=100, inside=150, outside=150)


def config(toy_root, out, **kwargs):
    fields = dict(
        dataset=str(toy_root), split="test", obj_ids=(1,), out=str(out), preset="tiny", steps=6,
        batch_size=2, lr=1e-3, checkpoint_every=3, log_every=1, samples=SAMPLES,
    )  # fmt: skip
    return TrainConfig(**{**fields, **kwargs})


def test_resume_gives_the_same_losses_as_an_uninterrupted_run(toy_root, tmp_path):
    straight = [log.loss for log in train(config(toy_root, tmp_path / "a"))]
    first = train(config(toy_root, tmp_path / "b", steps=3))
    second = train(config(toy_root, tmp_path / "b"), resume=True)
    assert [log.step for log in second] == [4, 5, 6]
    assert [log.loss for log in first + second] == pytest.approx(straight, rel=1e-5)
    weights = load_file(str(tmp_path / "b" / "weights.safetensors"))
    assert any(k.startswith("field.layers") for k in weights)
    rows = list(csv.DictReader(open(tmp_path / "b" / "log.csv")))
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    assert (tmp_path / "b" / "config.json").is_file()


def test_resuming_a_finished_run_prepares_no_data_and_changes_nothing(
    toy_root, tmp_path, monkeypatch
):  # fmt: skip
    """A resumed stage of a pipeline that already trained its steps must not rebuild its data
    (the zoom cache of LM-O takes 14 min) or rewrite the run; more --steps still train."""
    import ncf.training.loop as loop
    from ncf.runs import checkpoint_step

    assert checkpoint_step(tmp_path) is None
    train(config(toy_root, tmp_path, steps=3))
    assert checkpoint_step(tmp_path) == 3
    files = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    with monkeypatch.context() as patch:
        patch.setattr(loop, "method_of", lambda *a: pytest.fail("prepared a finished run's data"))
        assert train(config(toy_root, tmp_path, steps=3), resume=True) == []
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == files
    assert [log.step for log in train(config(toy_root, tmp_path, steps=4), resume=True)] == [4]


def append_lost_rows(path, steps):
    """Rows a run logged after its last checkpoint before it was killed (every value 999)."""
    header = open(path).readline().strip().split(",")
    with open(path, "a") as f:
        f.writelines(",".join([str(s)] + ["999"] * (len(header) - 1)) + "\n" for s in steps)


def test_resume_after_a_kill_logs_each_step_once(toy_root, tmp_path):
    validated = dict(val_split="test", val_every=1, val_examples=1)
    train(config(toy_root, tmp_path, steps=3, **validated))
    for name in ("log.csv", "val.csv"):  # killed at step 5, after the checkpoint of step 3
        append_lost_rows(tmp_path / name, (4, 5))
    train(config(toy_root, tmp_path, **validated), resume=True)
    for name in ("log.csv", "val.csv"):
        rows = list(csv.DictReader(open(tmp_path / name)))
        assert [int(r["step"]) for r in rows] == [1, 2, 3, 4, 5, 6], name
        assert all(float(r["seconds"]) < 999 for r in rows), name


def test_training_reduces_the_loss_and_validates(toy_root, tmp_path):
    run = config(toy_root, tmp_path / "c", steps=40, checkpoint_every=40, augment=False,
                 val_split="test", val_every=20, val_examples=3)  # fmt: skip
    logs = train(run)
    first = sum(log.loss for log in logs[:5]) / 5
    last = sum(log.loss for log in logs[-5:]) / 5
    assert last < 0.8 * first
    rows = list(csv.DictReader(open(tmp_path / "c" / "val.csv")))
    assert [int(r["step"]) for r in rows] == [20, 40]
    assert float(rows[1]["coord_error_mm"]) < float(rows[0]["coord_error_mm"])
    assert 0 < float(rows[1]["sdf_error_mm"]) <= 5.0


def test_dataloader_workers_give_the_same_batches(toy_root, tmp_path):
    a = [log.loss for log in train(config(toy_root, tmp_path / "w0", steps=3))]
    b = [log.loss for log in train(config(toy_root, tmp_path / "w2", steps=3, workers=2))]
    assert a == pytest.approx(b, rel=1e-6)


def test_bad_object_is_a_data_error(toy_root, tmp_path):
    with pytest.raises(DataError, match="unknown obj_id"):
        train(config(toy_root, tmp_path / "d", obj_ids=(9,)))


def test_ddp_on_two_cpu_processes_matches_one_process(toy_root, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE")}
    env["OMP_NUM_THREADS"] = "1"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", "2",
           "--master-port", "29517", "-m", "ncf", "train", "--dataset", str(toy_root),
           "--split", "test", "--obj-ids", "1", "--out", str(tmp_path / "two"), "--preset", "tiny",
           "--steps", "3", "--batch-size", "1", "--lr", "1e-3", "--checkpoint-every", "3",
           "--device", "cpu"]  # fmt: skip
    # The CLI samples the paper's query-point counts: the single process does the same, with
    # the batch of both processes (DDP averages their gradients; GroupNorm is per example).
    one = config(toy_root, tmp_path / "one", steps=3, samples=SampleConfig(), device="cpu")
    single = train(one)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = list(csv.DictReader(open(tmp_path / "two" / "log.csv")))
    assert float(rows[-1]["loss"]) == pytest.approx(single[-1].loss, rel=1e-3)


def test_depth_input_is_standardized_from_the_training_data(toy_root, tmp_path):
    import json

    import numpy as np

    from ncf.bop import BopDataset

    train(config(toy_root, tmp_path / "s", steps=1))
    field = json.loads((tmp_path / "s" / "config.json").read_text())["model"]["field"]
    # The toy box is 60 × 40 × 30 mm: radius √(30² + 20² + 15²) = 39.05 mm.
    assert field["depth_unit_mm"] == pytest.approx(0.5 * 39.05, abs=0.01)
    depths = [g.cam_t_obj[2] for gts in BopDataset(toy_root).scene("test", 1).gt.values()
              for g in gts if g.obj_id == 1]  # fmt: skip
    assert min(depths) <= field["depth_centre_mm"] <= max(depths)
    train(config(toy_root, tmp_path / "r", steps=1, depth_input="raw"))
    raw = json.loads((tmp_path / "r" / "config.json").read_text())["model"]["field"]
    assert raw["depth_unit_mm"] == 0.0
    assert np.isfinite(field["depth_centre_mm"])


def test_epochs_set_the_steps_and_validation_estimates_poses(toy_root, tmp_path):
    run = config(toy_root, tmp_path / "e", epochs=2.0, val_split="test", val_every=100,
                 val_examples=2, val_poses=2)  # fmt: skip
    logs = train(run)
    # 2 epochs of the toy split's instances of object 1 at batch 2.
    from ncf.datasets.examples import InstanceSet

    n = len(InstanceSet(toy_root, "test", (1,)))
    assert logs[-1].step == -(-2 * n // 2)
    rows = list(csv.DictReader(open(tmp_path / "e" / "val.csv")))
    assert 0.0 <= float(rows[-1]["pose_recall_mssd"]) <= 1.0


def test_learning_rate_warms_up_then_follows_the_schedule():
    from ncf.training.loop import learning_rate

    cfg = TrainConfig("d", "s", (1,), "o", lr=1e-3, steps=100, warmup_steps=10,
                      schedule="cosine")  # fmt: skip
    lrs = [learning_rate(cfg, step) for step in range(100)]
    assert lrs[0] == pytest.approx(1e-4) and lrs[9] == pytest.approx(1e-3)
    assert all(a >= b for a, b in itertools.pairwise(lrs[9:]))  # decays after the warm-up
    assert lrs[55] == pytest.approx(0.5e-3) and lrs[-1] < 1e-5  # halfway: half
    flat = TrainConfig("d", "s", (1,), "o", lr=1e-3, steps=100)
    assert {learning_rate(flat, s) for s in range(100)} == {1e-3}  # the paper's: constant


def test_a_full_image_preset_trains_one_object(toy_root, tmp_path):
    with pytest.raises(DataError, match="one object"):
        train(config(toy_root, tmp_path / "two", obj_ids=(1, 2)))
    with pytest.raises(DataError, match="detector preset"):
        train(config(toy_root, tmp_path / "det", method="detector"))


def test_a_heads_own_delta_needs_a_head_and_the_run_keeps_it(toy_root, tmp_path):
    from ncf.runs import Run

    with pytest.raises(DataError, match="--near-delta"):
        train(config(toy_root, tmp_path / "headless", loss=LossConfig(near_delta=2.0)))
    assert not (tmp_path / "headless").exists()  # refused before anything is written
    train(config(toy_root, tmp_path / "headed", steps=1,
                 loss=LossConfig(near_weight=0.1, near_delta=2.0)))
    loss = Run.read(tmp_path / "headed").model.loss
    assert (loss.near_weight, loss.near_delta, loss.sdf_clamp) == (0.1, 2.0, 5.0)


@pytest.mark.parametrize("native", [True, False])
def test_auto_precision_is_bf16_only_where_native_and_the_run_records_it(
    toy_root, tmp_path, monkeypatch, native
):  # fmt: skip
    """On a CPU without AMX / AVX-512 BF16, bf16 is emulated (several times slower than fp32):
    ``auto`` must then train in fp32, and config.json says which precision ran."""
    import json

    import torch

    from ncf.methods.base import resolve_precision

    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: native)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False)
    cpu = torch.device("cpu")
    assert resolve_precision("auto", cpu) == ("bf16" if native else "fp32")
    assert resolve_precision("fp32", cpu) == "fp32" and resolve_precision("bf16", cpu) == "bf16"
    train(config(toy_root, tmp_path / "r", steps=1, precision="auto", device="cpu"))
    recorded = json.loads((tmp_path / "r" / "config.json").read_text())["train"]["precision"]
    assert recorded == ("bf16" if native else "fp32")


def test_resume_refuses_other_settings_and_allows_more_steps(toy_root, tmp_path):
    train(config(toy_root, tmp_path, steps=3))
    stored = (tmp_path / "config.json").read_text()
    for change, field in (({"lr": 3e-3}, "train.lr"), ({"preset": "small"}, "train.preset"),
                          ({"samples": dataclasses.replace(SAMPLES, inside=151)},
                           "train.samples.inside")):  # fmt: skip
        with pytest.raises(DataError) as error:
            train(config(toy_root, tmp_path, **change), resume=True)
        assert error.value.field == field and error.value.path == tmp_path / "config.json"
    assert (tmp_path / "config.json").read_text() == stored  # nothing rewritten
    # Longer, reporting otherwise, from another folder name of the dataset: the same run.
    logs = train(config(toy_root, tmp_path, steps=4, log_every=2, dataset=str(toy_root) + "/"),
                 resume=True)  # fmt: skip
    assert [log.step for log in logs] == [4]


def test_validation_draws_the_same_points_whatever_the_training_seed(toy_root, tmp_path,
                                                                     monkeypatch):  # fmt: skip
    """Two seeds of one recipe are a measurement of the spread between runs only if their
    curves are measured on the same validation points."""
    from ncf.config import preset
    from ncf.methods.registry import method_of
    from ncf.training.loop import VALIDATION_SEED

    seeds = []  # (training seed, the seed a split was prepared with)
    kind = type(method_of("ncf", preset("tiny")))
    prepare = kind.dataset

    def recording(self, cfg, split, model_cfg, augment, seed, *rest):
        seeds.append((cfg.seed, seed))
        return prepare(self, cfg, split, model_cfg, augment, seed, *rest)

    monkeypatch.setattr(kind, "dataset", recording)
    validated = dict(val_split="test", val_every=2, val_examples=1, steps=2)
    for seed in (0, 5):
        train(config(toy_root, tmp_path / str(seed), seed=seed, **validated))
    assert seeds == [(0, 0), (0, VALIDATION_SEED), (5, 5), (5, VALIDATION_SEED)]


def test_a_run_starts_from_another_runs_weights_with_a_fresh_optimizer(toy_root, tmp_path):
    """A curriculum's later stage (or another object's network as a start): --init-from loads
    the source's weights, float16 ones (as shipped) too; a resumed stage needs the source no
    more."""
    import shutil

    from ncf.runs import store_weights_in_float16

    source = tmp_path / "easy"
    train(config(toy_root, source, steps=3))
    shipped = shutil.copytree(source, tmp_path / "shipped")
    store_weights_in_float16(shipped)
    trained = load_file(str(source / "weights.safetensors"))
    still = dict(steps=1, lr=1e-12)  # an update too small to move a weight: the start itself
    train(config(toy_root, tmp_path / "fresh", **still))
    fresh = load_file(str(tmp_path / "fresh" / "weights.safetensors"))
    for start, tolerance in ((source, 1e-9), (shipped, 1e-3)):
        out = tmp_path / f"from_{start.name}"
        train(config(toy_root, out, init_from=str(start), **still))
        weights = load_file(str(out / "weights.safetensors"))
        assert weights.keys() == trained.keys()
        for key, value in trained.items():
            assert value.float() == pytest.approx(weights[key].float(), abs=tolerance), key
    moved = [k for k in trained if not (trained[k].float() == fresh[k].float()).all()]
    assert moved, "three steps of training left every weight at its random start"
    shutil.rmtree(shipped)  # the second stage resumes without its source
    logs = train(config(toy_root, tmp_path / "from_shipped", init_from=str(shipped), steps=2,
                        lr=1e-12), resume=True)  # fmt: skip
    assert [log.step for log in logs] == [2]


def test_a_start_from_another_run_is_checked_before_any_data(toy_root, tmp_path, monkeypatch):
    import ncf.training.loop as loop

    train(config(toy_root, tmp_path / "ncf", steps=1))
    train(config(toy_root, tmp_path / "head", steps=1, loss=LossConfig(near_weight=0.1)))
    cases = (
        ("ncf", dict(method="bl-full"), "method"),  # another method's weights
        ("ncf", dict(preset="small"), "train.preset"),  # another network
        ("head", dict(), "model.loss.near_weight"),  # the source has a head, this run none
        ("ncf", dict(loss=LossConfig(near_weight=0.1)), "model.loss.near_weight"),  # and back
    )
    with monkeypatch.context() as patch:
        patch.setattr(loop, "method_of", lambda *a: pytest.fail("prepared data before the check"))
        for source, change, field in cases:
            with pytest.raises(DataError) as error:
                train(config(toy_root, tmp_path / "new", init_from=str(tmp_path / source),
                             steps=1, **change))  # fmt: skip
            assert error.value.field == field, str(error.value)
            assert error.value.path == tmp_path / source / "config.json"
        with pytest.raises(DataError, match="own folder"):
            train(config(toy_root, tmp_path / "ncf", init_from=str(tmp_path / "ncf"), steps=2))
        with pytest.raises(DataError, match=r"nowhere/config\.json"):
            train(config(toy_root, tmp_path / "new", init_from=str(tmp_path / "nowhere")))
    assert not (tmp_path / "new").exists()  # refused before anything is written


def test_a_named_augmentation_trains_is_stored_and_changes_the_batches(toy_root, tmp_path):
    import json

    mild = [log.loss for log in train(config(toy_root, tmp_path / "mild", steps=2))]
    strong = [log.loss for log in train(config(toy_root, tmp_path / "strong", steps=2,
                                               augmentation="strong"))]  # fmt: skip
    stored = json.loads((tmp_path / "strong" / "config.json").read_text())["train"]
    assert stored["augmentation"] == "strong" and strong != mild
