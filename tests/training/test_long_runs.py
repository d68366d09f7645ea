"""Runs that stop (a time limit, SIGTERM, SIGINT, SIGKILL) and go on — in their folder or from a
snapshot on regenerated data — end with the weights of the run never interrupted, bit for bit
(fp32, CPU), and log every step once."""

import csv
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from ncf.config import TrainConfig, ZoomSampleConfig
from ncf.errors import DataError
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.writer import synthesize
from ncf.training.loop import train
from ncf.training.resume import stored_train_config
from ncf.training.snapshot import due, read_snapshot, restore, write_snapshot
from ncf.training.stopping import SIGTERM, TIME_LIMIT, StopRequest

RENDER = SynthConfig(width=160, height=120, depth_range=(300.0, 500.0))
SAMPLES = ZoomSampleConfig(near_surface=400, in_sphere=100, in_ball=100, inside=150,
                           outside=150, per_view=128)  # fmt: skip


def render(out: Path) -> Path:
    """A rendered dataset of the built-in can: 6 training images in two scenes, 2 validation."""
    synthesize(SynthJob(out, "train_s", 6, RENDER, obj_ids=(3,), seed=3, scene_size=3), None)
    synthesize(SynthJob(out, "val_s", 2, RENDER, obj_ids=(3,), seed=4), None)
    return out


@pytest.fixture(scope="session")
def rendered(tmp_path_factory) -> Path:
    """Tests must not modify it (copy it)."""
    return render(tmp_path_factory.mktemp("rendered") / "data")


def recipe(data: Path, out: Path, **changes) -> TrainConfig:
    """A zoom run with what makes exactness hard: augmentation, a warm-up and cosine schedule,
    Adam, validation, checkpoints between the logged steps."""
    fields = dict(dataset=str(data), split="train_s", obj_ids=(3,), out=str(out), preset="zoom",
                  steps=12, batch_size=2, lr=1e-3, optimizer="adam", schedule="cosine",
                  warmup_steps=3, checkpoint_every=5, log_every=1, val_split="val_s",
                  val_every=4, val_examples=2, val_poses=0, zoom_samples=SAMPLES,
                  device="cpu")  # fmt: skip
    return TrainConfig(**{**fields, **changes})


class StopAt(StopRequest):
    """Asks to stop after a given step, as a signal arriving during it would."""

    def __init__(self, step: int, reason: str = SIGTERM) -> None:
        super().__init__()
        self.at, self.why = step, reason

    def requested(self, step: int) -> str | None:
        return self.why if step == self.at else None


def weights(run: Path) -> dict[str, torch.Tensor]:
    return load_file(str(run / "weights.safetensors"))


def assert_identical(a: Path, b: Path) -> None:
    wa, wb = weights(a), weights(b)
    assert wa.keys() == wb.keys()
    different = [k for k in wa if not torch.equal(wa[k], wb[k])]
    assert not different, f"{len(different)} tensors differ, e.g. {different[0]}"
    for name in ("log.csv", "val.csv"):
        assert (a / name).is_file() == (b / name).is_file(), name
        if (a / name).is_file():
            steps = [[row["step"] for row in csv.DictReader(open(run / name))] for run in (a, b)]
            assert steps[0] == steps[1], name
    with open(a / "log.csv") as fa, open(b / "log.csv") as fb:
        losses = [[row["loss"] for row in csv.DictReader(f)] for f in (fa, fb)]
    assert losses[0] == losses[1]


@pytest.fixture(scope="session")
def straight(rendered, tmp_path_factory) -> Path:
    """The run never interrupted, with two DataLoader workers."""
    out = tmp_path_factory.mktemp("straight") / "run"
    train(recipe(rendered, out, workers=2))
    return out


def test_a_run_stopped_at_a_random_step_resumes_to_the_same_weights(rendered, straight,
                                                                     tmp_path):  # fmt: skip
    at = random.Random(65).randrange(1, 11)  # neither a checkpoint (5, 10) nor the last step
    at = at + 1 if at % 5 == 0 else at
    stop = StopAt(at)
    logs = train(recipe(rendered, tmp_path, workers=2), stop=stop)
    assert (stop.reason, stop.step, logs[-1].step) == (SIGTERM, at, at)
    assert int(load_file(str(tmp_path / "state.safetensors"))["step"]) == at
    train(recipe(rendered, tmp_path, workers=2), resume=True)
    assert_identical(straight, tmp_path)


def test_a_time_limit_stops_after_the_step_it_passes(rendered, straight, tmp_path):
    stop = StopRequest(time_limit_s=3600.0)

    def progress(log) -> None:  # the limit passes during step 4
        if log.step == 4:
            stop.deadline = time.monotonic()

    logs = train(recipe(rendered, tmp_path, workers=2), progress=progress, stop=stop)
    assert [log.step for log in logs] == [1, 2, 3, 4]
    assert (stop.reason, stop.step, stop.exit_code) == (TIME_LIMIT, 4, 0)
    train(recipe(rendered, tmp_path, workers=2), resume=True)
    assert_identical(straight, tmp_path)


def test_a_stop_during_data_preparation_trains_nothing(rendered, tmp_path):
    stop = StopRequest(time_limit_s=0.0)  # passed while the zoom queries are cached
    assert train(recipe(rendered, tmp_path), stop=stop) == []
    assert (stop.reason, stop.step) == (TIME_LIMIT, 0)
    assert not (tmp_path / "state.safetensors").exists()
    signalled = StopRequest()
    signalled.signalled = SIGTERM
    train(recipe(rendered, tmp_path, steps=2))
    assert train(recipe(rendered, tmp_path, steps=4), resume=True, stop=signalled) == []
    assert (signalled.reason, signalled.step, signalled.exit_code) == (SIGTERM, 2, 143)


def test_a_snapshot_continues_in_a_fresh_folder_on_regenerated_data(rendered, straight, tmp_path):
    data = Path(shutil.copytree(rendered, tmp_path / "data"))
    train(recipe(data, tmp_path / "a", workers=2), stop=StopAt(7))
    file = tmp_path / "a.safetensors"
    written = write_snapshot(tmp_path / "a", file)
    assert (written.state.step, written.target_steps) == (7, 12)
    shutil.rmtree(data)  # the other machine has neither the run nor its data
    shutil.rmtree(tmp_path / "a")
    snapshot = read_snapshot(file)
    train_fields = restore(snapshot, tmp_path / "b", dataset=str(data))
    assert (data / "train_s" / "000001" / "scene_gt_info.json").is_file()
    assert train_fields["out"] == str(tmp_path / "b")
    train(stored_train_config(tmp_path / "b"), resume=True)
    assert_identical(straight, tmp_path / "b")


def test_a_snapshot_refuses_other_data_and_writes_nothing(rendered, tmp_path):
    data = Path(shutil.copytree(rendered, tmp_path / "data"))
    train(recipe(data, tmp_path / "a"), stop=StopAt(2))
    write_snapshot(tmp_path / "a", tmp_path / "a.st")
    snapshot = read_snapshot(tmp_path / "a.st")
    rgb = sorted((data / "train_s" / "000001" / "rgb").iterdir())[0]
    rgb.write_bytes(rgb.read_bytes()[:-1] + b"\0")
    with pytest.raises(DataError, match=r"train_s/000001/rgb: differs from the data the run"):
        restore(snapshot, tmp_path / "b")
    assert not (tmp_path / "b").exists()
    with pytest.raises(DataError, match="exists and is not empty"):
        restore(snapshot, tmp_path / "a")


def test_a_snapshot_is_compact_and_holds_the_whole_state(rendered, straight, tmp_path):
    file = tmp_path / "s.safetensors"
    snapshot = write_snapshot(straight, file)
    state = snapshot.state
    parameters = sum(v.numel() for v in state.model.values())
    assert file.stat().st_size < 13 * parameters + 200_000  # weights + two Adam moments, fp32
    assert {name for s in state.optimizer.values() for name in s} == {"step", "exp_avg",
                                                                      "exp_avg_sq"}
    assert snapshot.train_data.synth["seed"] == 3 and snapshot.val_data.split == "val_s"
    assert snapshot.logs["log.csv"].count("\n") == 13 and "torch" in state.rng
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a snapshot")
    with pytest.raises(DataError, match=r"bad\.safetensors: not a safetensors file"):
        read_snapshot(bad)


def test_a_snapshot_with_bfloat16_moments_continues_close_to_the_straight_run(rendered, straight,
                                                                             tmp_path):  # fmt: skip
    train(recipe(rendered, tmp_path / "a", workers=2), stop=StopAt(7))
    full, compact = tmp_path / "full.safetensors", tmp_path / "compact.safetensors"
    write_snapshot(tmp_path / "a", full, moments="float32")
    written = write_snapshot(tmp_path / "a", compact, moments="bfloat16")
    moments = sum(v.numel() for s in written.state.optimizer.values() for k, v in s.items()
                  if k != "step")  # fmt: skip
    saved = full.stat().st_size - compact.stat().st_size
    assert abs(saved - 2 * moments) < 4096  # 4 → 2 bytes each, the header's offsets apart
    state, exact = read_snapshot(compact).state, written.state
    assert all(torch.equal(state.model[k], exact.model[k]) for k in exact.model)  # weights: exact
    for index, entries in exact.optimizer.items():
        for name, value in entries.items():
            restored = state.optimizer[index][name]
            assert restored.dtype == value.dtype
            if name != "step":
                assert torch.equal(restored, value.bfloat16().float())
    shutil.rmtree(tmp_path / "a")
    restore(read_snapshot(compact), tmp_path / "b")
    train(stored_train_config(tmp_path / "b"), resume=True)
    ours, theirs = weights(tmp_path / "b"), weights(straight)
    # the moments' rounding moves the five remaining Adam steps by a little of their size
    change = sum((ours[k] - theirs[k]).norm() ** 2 for k in theirs) ** 0.5
    total = sum(theirs[k].norm() ** 2 for k in theirs) ** 0.5
    assert 0 < change < 1e-4 * total
    with pytest.raises(DataError, match="--moments"):
        write_snapshot(straight, tmp_path / "c.safetensors", moments="float16")


def test_a_snapshot_is_replaced_only_after_the_hours_of_training_asked(rendered, tmp_path):
    file = tmp_path / "s.safetensors"
    train(recipe(rendered, tmp_path / "run"), stop=StopAt(7))
    assert due(tmp_path / "run", file, 2.0) is None  # no file yet
    write_snapshot(tmp_path / "run", file)
    train(recipe(rendered, tmp_path / "run"), resume=True)
    behind = due(tmp_path / "run", file, 2.0)
    assert behind is not None and 0 < behind < 2.0  # kept: a few seconds of training behind
    assert due(tmp_path / "run", file, behind / 2) is None  # older than asked: written again
    assert due(tmp_path / "run", file, 0.0) is None  # always written
    other = tmp_path / "other"
    train(recipe(rendered, other, steps=8, lr=2e-3))
    assert due(other, file, 2.0) is None  # another run's snapshot is replaced


def test_signals_ask_once_and_a_second_ctrl_c_aborts():
    stop = StopRequest()
    told = []
    before = signal.getsignal(signal.SIGINT)  # the default, or SIG_IGN under nohup
    with stop.catching_signals(told.append):
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested(1) == "SIGINT" and told == ["SIGINT"]
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) == before


def test_a_resumed_run_keeps_its_settings(straight):
    assert stored_train_config(straight, steps=20, workers=0).steps == 20
    with pytest.raises(DataError, match=r"--lr: the run was trained with 0\.001, not 0\.01"):
        stored_train_config(straight, lr=1e-2)


# -- the command line, in processes ----------------------------------------------------------

CLI_RUN = ("--split", "train_s", "--obj-ids", "3", "--preset", "zoom", "--batch-size", "2",
           "--lr", "1e-3", "--optimizer", "adam", "--checkpoint-every", "3", "--log-every", "1",
           "--zoom-samples-near-surface", "400", "--zoom-samples-in-sphere", "100",
           "--zoom-samples-in-ball", "100", "--zoom-samples-inside", "150",
           "--zoom-samples-outside", "150", "--zoom-samples-per-view", "128",
           "--device", "cpu")  # fmt: skip


def ncf(*args: str) -> list[str]:
    return [sys.executable, "-m", "ncf", *args]


def env() -> dict[str, str]:
    clean = {k: v for k, v in os.environ.items() if k not in ("RANK", "WORLD_SIZE")}
    return clean | {"OMP_NUM_THREADS": "1"}


def logged_steps(run: Path) -> int:
    try:
        return len(open(run / "log.csv").read().splitlines()) - 1
    except FileNotFoundError:
        return 0


@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT", "SIGKILL"])
def test_a_killed_command_continues_to_the_same_weights(rendered, tmp_path, how):
    run = tmp_path / "run"
    cmd = ncf("train", "--dataset", str(rendered), "--out", str(run), "--steps", "100000",
              *CLI_RUN)  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env())  # fmt: skip
    deadline = time.monotonic() + 120
    while logged_steps(run) < 7 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    proc.send_signal(getattr(signal, how))
    out, err = proc.communicate(timeout=60)
    state = load_file(str(run / "state.safetensors"))
    stopped = int(state["step"])
    if how in ("SIGTERM", "SIGINT"):
        assert proc.returncode == {"SIGTERM": 143, "SIGINT": 130}[how], err[-2000:]
        assert f"continue with: ncf train --resume --out {run}" in out
        assert stopped >= 7 and f"{how}: stopping after this step" in err
    else:
        assert proc.returncode == -signal.SIGKILL
        assert stopped % 3 == 0 and stopped >= 6
    final = stopped + 4
    done = subprocess.run(ncf("train", "--resume", "--out", str(run), "--steps", str(final)),
                          capture_output=True, text=True, env=env(), timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    reference = tmp_path / "reference"
    subprocess.run(ncf("train", "--dataset", str(rendered), "--out", str(reference), "--steps",
                       str(final), *CLI_RUN), check=True, capture_output=True, env=env(),
                   timeout=300)  # fmt: skip
    assert_identical(reference, run)


def test_a_time_limit_exits_0_with_a_checkpoint_and_the_line_that_continues(toy_root, tmp_path):
    run = tmp_path / "run"
    proc = subprocess.run(ncf("train", "--dataset", str(toy_root), "--split", "test", "--obj-ids",
                              "1", "--preset", "tiny", "--out", str(run), "--steps", "100000",
                              "--time-limit", "0.05"),
                          capture_output=True, text=True, env=env(), timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "(time limit)" in proc.stdout and "continue with: ncf train --resume" in proc.stdout
    assert (run / "state.safetensors").is_file()
    again = subprocess.run(ncf("train", "--resume", "--out", str(run), "--lr", "1"),
                           capture_output=True, text=True, env=env(), timeout=300)  # fmt: skip
    assert again.returncode == 2 and again.stderr.startswith("error: --lr: the run was trained")


def test_every_ddp_process_stops_after_the_same_step(rendered, tmp_path):
    run = tmp_path / "two"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc-per-node", "2",
           "--master-port", "29533", "-m", "ncf", "train", "--dataset", str(rendered),
           "--out", str(run), "--steps", "100000", "--time-limit", "0.25", *CLI_RUN]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env(), timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [line for line in proc.stdout.splitlines() if line.startswith("stopped at step")]
    assert len(lines) == 1 and "torchrun --nproc-per-node 2 -m ncf train --resume" in lines[0]
    step = int(lines[0].split()[3])
    assert int(load_file(str(run / "state.safetensors"))["step"]) == step
    assert np.isfinite(float(open(run / "log.csv").read().splitlines()[-1].split(",")[1]))


def test_a_second_ctrl_c_aborts_the_command_with_130():
    """What a KeyboardInterrupt (the second SIGINT) becomes at the command line."""
    program = ("import typer\n"
               "from ncf.app.arguments import OneLineErrors\n"
               "app = typer.Typer(cls=OneLineErrors)\n"
               "@app.command()\n"
               "def run() -> None:\n"
               "    raise KeyboardInterrupt\n"
               "@app.command()\n"
               "def other() -> None:\n"
               "    pass\n"
               "app(['run'])\n")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                          env=env(), timeout=120)  # fmt: skip
    assert proc.returncode == 130 and "Traceback" not in proc.stderr
