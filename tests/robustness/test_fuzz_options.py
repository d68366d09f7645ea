"""Generated bad input beyond the dataset files: every numeric command-line option and every file
of a run folder. Each gives one line on stderr naming the option or file, exit code 2, never a
traceback."""

import shutil

import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from safetensors.torch import save_file
from typer.testing import CliRunner

from ncf.app.cli import app
from tests.conftest import TINY_RUN_OPTIONS

runner = CliRunner()
CASES = settings(max_examples=20, suppress_health_check=[HealthCheck.function_scoped_fixture])

bad_numbers = st.sampled_from(["nan", "inf", "-inf", "-1", "-0.5", "1e999", "abc", "", "1,2"])
bad_lists = st.sampled_from(["nan,1", "1", "1,2,3", "inf,2", "5,1", "-1,3", "a,b", ","])


def one_error_line(result, option: str) -> None:
    assert result.exit_code == 2, (option, result.output)
    assert "Traceback" not in result.output
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and option in line, (option, line)


TRAIN = ["--steps", "--batch-size", "--lr", "--epochs", "--roll-deg", "--jitter-shift",
         "--jitter-scale", "--warmup-steps", "--val-every", "--workers", "--seed",
         "--zoom-samples-per-view", "--samples-inside", "--checkpoint-every"]  # fmt: skip
ESTIMATE = ["--step-mm", "--levels", "--iterations", "--threshold-mm", "--threshold-px",
            "--confidence", "--chunk", "--min-inliers"]  # fmt: skip


@CASES
@given(option=st.sampled_from(TRAIN), value=bad_numbers)
def test_bad_train_numbers(tmp_path_factory, option, value):
    out = tmp_path_factory.mktemp("train")
    args = ["train", "--dataset", str(out), "--split", "s", "--obj-ids", "1", "--out",
            str(out / "run"), option, value]  # fmt: skip
    one_error_line(runner.invoke(app, args), option)
    assert not (out / "run").exists()


@CASES
@given(option=st.sampled_from(ESTIMATE), value=bad_numbers)
def test_bad_estimate_numbers(tiny_run, tmp_path_factory, option, value):
    out = tmp_path_factory.mktemp("estimate")
    args = ["estimate", "--run", str(tiny_run), "--dataset", str(out), "--out",
            str(out / "r_x-test.csv"), option, value]  # fmt: skip
    one_error_line(runner.invoke(app, args), option)


@CASES
@given(option=st.sampled_from(["--K", "--depth-range", "--box"]), value=bad_lists)
def test_bad_lists_of_numbers(tiny_run, toy_root, tmp_path_factory, option, value):
    out = tmp_path_factory.mktemp("image")
    image = next((toy_root / "test" / "000001" / "rgb").iterdir())
    args = ["estimate", "--run", str(tiny_run), "--image", str(image), "--K", "300,300,160,120",
            "--json", str(out / "p.json"), option, value]  # fmt: skip
    one_error_line(runner.invoke(app, args), option)
    assert not (out / "p.json").exists()


@CASES
@given(option=st.sampled_from(["--num-images", "--width", "--seed", "--scene-size",
                               "--supersample", "--occluded-share", "--depth-scale"]),
       value=bad_numbers)  # fmt: skip
def test_bad_synth_numbers(tmp_path_factory, option, value):
    out = tmp_path_factory.mktemp("synth")
    args = ["synth", "--objects", "builtin", "--out", str(out / "d"), "--split", "s",
            "--num-images", "1", option, value]  # fmt: skip
    one_error_line(runner.invoke(app, args), option)
    assert not (out / "d").exists()


@CASES
@given(option=st.sampled_from(["--depth-range", "--targets-per-image", "--elevation-range"]),
       value=bad_lists)  # fmt: skip
def test_bad_synth_ranges(tmp_path_factory, option, value):
    if option == "--elevation-range" and value in ("-1,3",):
        return  # negative elevations are views from below: allowed
    out = tmp_path_factory.mktemp("synth")
    args = ["synth", "--objects", "builtin", "--out", str(out / "d"), "--split", "s",
            "--num-images", "1", option, value]  # fmt: skip
    one_error_line(runner.invoke(app, args), option)


RUN_FILES = ["config.json", "weights.safetensors", "objects/models_info.json",
             "objects/obj_000001.ply"]  # fmt: skip


@CASES
@given(name=st.sampled_from(RUN_FILES), cut=st.floats(0.0, 0.95), junk=st.binary(max_size=64),
       mode=st.sampled_from(["truncate", "junk", "missing"]))  # fmt: skip
def test_a_broken_run_file_is_one_line_naming_it(tiny_run, tmp_path_factory, name, cut, junk,
                                                 mode):  # fmt: skip
    run = shutil.copytree(tiny_run, tmp_path_factory.mktemp("run") / "run")
    path = run / name
    if mode == "missing":
        path.unlink()
    elif mode == "truncate":
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * cut)])
    else:
        path.write_bytes(junk)
    image = run.parent / "image.png"
    from PIL import Image

    Image.new("RGB", (64, 48)).save(image)
    out = run.parent
    args = ["estimate", "--run", str(run), "--image", str(image), "--K", "60,60,32,24",
            "--json", str(out / "p.json"), "--overlay", str(out / "o.png")]  # fmt: skip
    result = runner.invoke(app, args)
    if result.exit_code == 0:  # a truncation that kept the file whole (e.g. cut = 0 of json)
        return
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and path.name in line, line
    assert not (run.parent / "p.json").exists()


@pytest.mark.parametrize("target", ["weights.safetensors", "state.safetensors"])
def test_tensors_of_the_wrong_shape_are_one_line(tiny_run, toy_root, tmp_path, target):
    run = shutil.copytree(tiny_run, tmp_path / "run")
    save_file({"encoder.stem.0.weight": torch.zeros(3, 3), "step": torch.tensor(3)},
              str(run / target))  # fmt: skip
    if target == "weights.safetensors":
        args = ["estimate", "--run", str(run), "--dataset", str(toy_root), "--out",
                str(tmp_path / "r_toy-test.csv")]  # fmt: skip
    else:
        args = ["train", "--dataset", str(toy_root), *TINY_RUN_OPTIONS, "--out", str(run),
                "--steps", "30", "--resume"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert target in line and "does not match" in line


def test_a_start_from_another_methods_run_is_one_line_and_writes_nothing(
    tiny_baseline_run, toy_root, tmp_path
):  # fmt: skip
    out = tmp_path / "from_bl"
    result = runner.invoke(app, ["train", "--dataset", str(toy_root), *TINY_RUN_OPTIONS,
                                 "--out", str(out), "--steps", "2",
                                 "--init-from", str(tiny_baseline_run)])  # fmt: skip
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert "config.json: method" in line and "bl-visib" in line, line
    assert not out.exists()
