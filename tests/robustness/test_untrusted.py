"""Files a user hands us are data, never code: checkpoints are safetensors + JSON only."""

import pickle
import shutil

from typer.testing import CliRunner

from ncf.app.cli import app
from tests.conftest import TINY_RUN_OPTIONS

runner = CliRunner()


class Payload:
    def __reduce__(self):  # what a malicious pickle does on load
        return (exec, ("open('/tmp/ncf_pwned', 'w').write('x')",))


def test_a_pickled_training_state_is_refused_on_resume(tiny_run, toy_root, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "state.safetensors").write_bytes(pickle.dumps(Payload()))
    result = runner.invoke(app, ["train", "--dataset", str(toy_root), *TINY_RUN_OPTIONS,
                                 "--out", str(run), "--steps", "30", "--resume"])  # fmt: skip
    assert result.exit_code == 2
    assert "state.safetensors" in result.output and "not a safetensors" in result.output
    assert not __import__("pathlib").Path("/tmp/ncf_pwned").exists()


def test_pickled_weights_are_refused_by_estimate(tiny_run, toy_root, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "weights.safetensors").write_bytes(pickle.dumps(Payload()))
    result = runner.invoke(app, ["estimate", "--run", str(run), "--dataset", str(toy_root),
                                 "--out", str(tmp_path / "r.csv")])  # fmt: skip
    assert result.exit_code == 2
    assert "weights.safetensors" in result.output and "not a safetensors file" in result.output
    assert not (tmp_path / "r.csv").exists()


def test_a_config_with_code_in_it_is_just_bad_json(tiny_run, toy_root, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "config.json").write_text("__import__('os').system('true')")
    result = runner.invoke(app, ["estimate", "--run", str(run), "--dataset", str(toy_root),
                                 "--out", str(tmp_path / "r.csv")])  # fmt: skip
    assert result.exit_code == 2 and "config.json" in result.output
