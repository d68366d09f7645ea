"""Jobs killed with SIGKILL at a random point and rerun: nothing lost, nothing half-written."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from safetensors.torch import load_file

from ncf.bop.results import read_results

NCF = [sys.executable, "-m", "ncf"]
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


def kill_when(command: list[str], ready, delay: float, timeout: float = 120.0) -> bool:
    """Starts ``command``, waits until ``ready()`` holds, then ``delay`` seconds more, and kills
    it with SIGKILL; returns False when it finished before that."""
    process = subprocess.Popen(command, env=ENV, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)  # fmt: skip
    began = time.monotonic()
    while not ready() and process.poll() is None and time.monotonic() - began < timeout:
        time.sleep(0.05)
    time.sleep(delay)
    if process.poll() is not None:
        return False
    process.send_signal(signal.SIGKILL)
    process.wait()
    return True


def run(command: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(command, env=ENV, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("seed", [0])
def test_killed_training_resumes_to_the_same_weights(toy_root, tmp_path, seed):
    delay = np.random.default_rng(seed).uniform(0.2, 2.0)
    train = [*NCF, "train", "--dataset", str(toy_root), "--split", "test", "--obj-id", "1",
             "--preset", "tiny", "--steps", "24", "--checkpoint-every", "2", "--optimizer", "adam",
             "--lr", "1e-3"]  # fmt: skip
    straight = run([*train, "--out", str(tmp_path / "a")])
    assert straight.returncode == 0, straight.stderr
    out = tmp_path / "b"
    killed = kill_when([*train, "--out", str(out)], lambda: (out / "state.safetensors").exists(),
                       delay)  # fmt: skip
    resumed = run([*train, "--out", str(out), "--resume"])
    assert resumed.returncode == 0, resumed.stderr
    a = load_file(str(tmp_path / "a" / "weights.safetensors"))
    b = load_file(str(out / "weights.safetensors"))
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_allclose(a[key].numpy(), b[key].numpy(), rtol=1e-5, atol=1e-6)
    assert killed or "nothing to do" in resumed.stdout


def test_killed_synthesis_completes_without_truncated_files(tmp_path):
    out = tmp_path / "ds"
    synth = [*NCF, "synth", "--objects", "builtin", "--out", str(out), "--split", "test",
             "--num-images", "10", "--scene-size", "4", "--width", "160", "--height", "120",
             "--workers", "1"]  # fmt: skip
    rgb_files = lambda: list(out.glob("test/*/rgb/*"))  # noqa: E731
    kill_when(synth, lambda: len(rgb_files()) >= 3, 0.3)
    rerun = run(synth)
    assert rerun.returncode == 0, rerun.stderr
    check = run([*NCF, "check-dataset", str(out)])
    assert check.returncode == 0, check.stderr
    assert len([p for p in rgb_files() if p.suffix in (".jpg", ".png")]) == 10
    # atomic_path's temporary files are hidden (".NAME.XXXX.SUFFIX"), and a SIGKILL leaves them.
    leftovers = [p for p in out.rglob("*") if p.is_file() and p.name.startswith(".")]
    assert leftovers == []


def test_killed_estimation_never_leaves_a_half_written_csv(tiny_run, toy_root, tmp_path):
    out = tmp_path / "ncf_toy-test.csv"
    partial = Path(str(out) + ".partial")
    estimate = [*NCF, "estimate", "--run", str(tiny_run), "--dataset", str(toy_root),
                "--out", str(out), "--step-mm", "5"]  # fmt: skip
    straight = tmp_path / "straight" / "ncf_toy-test.csv"
    assert run([*estimate[:-4], "--out", str(straight), "--step-mm", "5"]).returncode == 0
    lines = lambda: len(partial.read_text().splitlines()) if partial.exists() else 0  # noqa: E731
    killed = kill_when(estimate, lambda: lines() >= 2, 0.0)
    if killed:
        assert not out.exists()
    rerun = run(estimate)
    assert rerun.returncode == 0, rerun.stderr
    assert not partial.exists()
    # The same estimates as an uninterrupted run (times differ).
    key = lambda r: (r.scene_id, r.im_id, r.obj_id, tuple(np.round(r.cam_t_obj, 3)))  # noqa: E731
    assert sorted(map(key, read_results(out))) == sorted(map(key, read_results(straight)))


def test_a_partial_file_cut_mid_line_is_tolerated(tiny_run, toy_root, tmp_path):
    """What a kill during a write leaves: a last line without its end."""
    out = tmp_path / "ncf_toy-test.csv"
    estimate = [*NCF, "estimate", "--run", str(tiny_run), "--dataset", str(toy_root),
                "--out", str(out)]  # fmt: skip
    assert run(estimate).returncode == 0
    first = out.read_text()
    out.unlink()
    partial = Path(str(out) + ".partial")
    # Rebuild a partial file: settings line from a fresh run that is cut, then a broken line.
    kill_when(
        estimate, lambda: partial.exists() and len(partial.read_text().splitlines()) >= 2, 0.0
    )
    if partial.exists():
        with open(partial, "a") as f:
            f.write('{"scene_id": 1, "im_id": 2, "rows": [{"sce')
    assert run(estimate).returncode == 0
    assert read_results(out) and out.read_text().splitlines()[0] == first.splitlines()[0]
