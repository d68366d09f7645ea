import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from tests.conftest import TINY_RUN_OPTIONS

runner = CliRunner()


def test_check_dataset_prints_a_summary(toy_root):
    result = runner.invoke(app, ["check-dataset", str(toy_root), "--split", "test"])
    assert result.exit_code == 0, result.output
    assert "2 objects (1, 2)" in result.stdout
    assert "test: 1 scenes, 3 images, 6 instances" in result.stdout
    assert "visib_fract histogram" in result.stdout and "status    ok" in result.stdout


def test_bad_dataset_exits_2_with_one_line_per_problem(toy_copy):
    gt = toy_copy / "test" / "000001" / "scene_gt.json"
    content = json.loads(gt.read_text())
    content["0"][0]["cam_R_m2c"] = [1, 0, 0, 0, 1, 0, 0, 0, 2]
    gt.write_text(json.dumps(content))
    result = runner.invoke(app, ["check-dataset", str(toy_copy)])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and 'scene_gt.json: "0"[0].cam_R_m2c: not a rotation' in line


def test_missing_split_and_folder_exit_2(toy_root, tmp_path):
    result = runner.invoke(app, ["check-dataset", str(toy_root), "--split", "val"])
    assert result.exit_code == 2 and "split not found" in result.stderr
    result = runner.invoke(app, ["check-dataset", str(tmp_path / "none")])
    assert result.exit_code == 2 and "dataset folder not found" in result.stderr


def test_toy_dataset_refuses_a_non_empty_folder(tmp_path):
    (tmp_path / "x").write_text("keep me")
    result = runner.invoke(app, ["toy-dataset", str(tmp_path)])
    assert result.exit_code == 2 and "not empty" in result.stderr
    assert (tmp_path / "x").read_text() == "keep me"


def test_real_process_prints_no_traceback(toy_copy):
    (toy_copy / "test" / "000001" / "scene_camera.json").write_text('{"0": {"cam_K": [1, 2, 3]}}')
    proc = subprocess.run(
        [sys.executable, "-m", "ncf", "check-dataset", str(toy_copy)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert 'scene_camera.json: "0".cam_K: expected 9 numbers, got 3' in proc.stderr


def test_synth_objects_and_preview_commands(tmp_path):
    out = tmp_path / "ds"
    args = ["synth", "--objects", "builtin", "--out", str(out), "--split", "train_synth"]
    small = ["--num-images", "2", "--width", "160", "--height", "120", "--depth-range", "250,500"]
    result = runner.invoke(app, args + small)
    assert result.exit_code == 0, result.output
    assert "wrote 2 images in 1 scenes" in result.stdout
    result = runner.invoke(app, args + small)  # resuming a finished split keeps it
    assert result.exit_code == 0 and "kept 2 finished" in result.stdout
    assert runner.invoke(app, ["check-dataset", str(out)]).exit_code == 0
    result = runner.invoke(
        app, ["preview", str(out), "--split", "train_synth", "--out", str(tmp_path / "p.png")]
    )
    assert result.exit_code == 0 and (tmp_path / "p.png").is_file()
    result = runner.invoke(app, ["objects", "--out", str(tmp_path / "models")])
    assert result.exit_code == 0 and "obj 4: ruler" in result.stdout
    assert len(list((tmp_path / "models").glob("obj_*.ply"))) == 4


def test_synth_bad_input_is_one_line_exit_2(tmp_path):
    base = ["synth", "--out", str(tmp_path / "o"), "--split", "s", "--num-images", "1"]
    cases = [
        (["--objects", "builtin", "--depth-range", "900,300"], "need 0 < NEAR < FAR"),
        (["--objects", "builtin", "--depth-range", "abc"], "expected two numbers"),
        ([], "exactly one of --models FOLDER or --objects builtin"),
        (["--models", str(tmp_path)], "no obj_XXXXXX.ply models"),
        (["--objects", "builtin", "--obj-ids", "7"], "unknown ids [7]"),
    ]
    for extra, message in cases:
        result = runner.invoke(app, base + extra)
        assert result.exit_code == 2, (extra, result.output)
        (line,) = result.stderr.strip().splitlines()
        assert message in line
    assert not (tmp_path / "o").exists()


def test_estimate_a_split_writes_a_results_csv(tiny_run, toy_root, tmp_path):
    from ncf.bop.results import read_results

    out = tmp_path / "res" / "ncf_toy-test.csv"
    corr = tmp_path / "corr"
    args = ["estimate", "--run", str(tiny_run), "--dataset", str(toy_root), "--split", "test",
            "--out", str(out), "--save-correspondences", str(corr)]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    rows = read_results(out)
    assert all(r.obj_id == 1 for r in rows)
    assert len({(r.scene_id, r.im_id) for r in rows}) <= 3
    assert not (out.parent / (out.name + ".partial")).exists()
    assert len(list(corr.glob("*.safetensors"))) >= 1


def test_estimate_resumes_from_the_finished_images(tiny_run, toy_root, tmp_path, monkeypatch):
    from ncf.bop.results import read_results
    from ncf.methods.ncf import NcfEstimator

    out = tmp_path / "r.csv"
    calls = []
    original = NcfEstimator.estimate

    def interrupted(self, *args, **kwargs):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(NcfEstimator, "estimate", interrupted)
    args = ["estimate", "--run", str(tiny_run), "--dataset", str(toy_root), "--out", str(out)]
    runner.invoke(app, args)
    assert not out.exists()  # never a half-written CSV
    partial = out.with_name("r.csv.partial")
    assert len(partial.read_text().splitlines()) == 3  # settings + 2 finished images
    monkeypatch.setattr(NcfEstimator, "estimate", original)
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "(2 done before)" in result.output
    assert not partial.exists()
    assert {r.im_id for r in read_results(out)} <= {0, 1, 2}


def test_estimate_one_image_writes_json_and_overlay(tiny_run, toy_root, tmp_path):
    import json

    image = toy_root / "test" / "000001" / "rgb" / "000000.png"
    if not image.exists():
        image = next((toy_root / "test" / "000001" / "rgb").iterdir())
    args = ["estimate", "--run", str(tiny_run), "--image", str(image), "--K", "300,300,160,120",
            "--depth-range", "300,800", "--json", str(tmp_path / "p.json"),
            "--overlay", str(tmp_path / "p.png")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    content = json.loads((tmp_path / "p.json").read_text())
    assert content["obj_id"] == 1 and len(content["cam_R_obj"]) == 9
    assert (tmp_path / "p.png").is_file()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--K", "1,2,3"], "--K"),
        (["--K", "300,300,160,120", "--depth-range", "800,300"], "--depth-range"),
        (["--K", "300,300,160,120", "--depth-range", "300,800"], "--json"),
        (["--K", "300,300,160,120", "--near-probability", "1"], "--near-probability"),
        (["--K", "300,300,160,120", "--near-test", "sdf"], "--near-test"),
        (["--K", "300,300,160,120", "--ray-band", "-1"], "--ray-band"),
    ],
)
def test_estimate_bad_options_exit_2(tiny_run, toy_root, tmp_path, extra, message):
    image = next((toy_root / "test" / "000001" / "rgb").iterdir())
    result = runner.invoke(app, ["estimate", "--run", str(tiny_run), "--image", str(image), *extra])
    assert result.exit_code == 2
    assert message in result.output


def test_estimate_with_a_folder_that_is_not_a_run_exits_2(tmp_path, toy_root):
    result = runner.invoke(app, ["estimate", "--run", str(tmp_path), "--dataset", str(toy_root),
                                 "--out", str(tmp_path / "x.csv")])  # fmt: skip
    assert result.exit_code == 2 and "config.json" in result.output


def test_visualize_writes_the_pictures(tiny_run, toy_root, tmp_path):
    from ncf.bop.images import read_rgb

    args = ["visualize", "--run", str(tiny_run), "--dataset", str(toy_root), "--scene-id", "1",
            "--im-id", "0", "--out", str(tmp_path / "fig")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    for name in ("input", "overlay", "correspondences"):
        assert read_rgb(tmp_path / "fig" / f"{name}.png").shape == (240, 320, 3)


def test_a_dataset_with_another_model_is_warned_about_and_refused_with_strict(
    tiny_run, toy_root, toy_copy, tmp_path
):
    """The run was trained on the toy's object 1; a dataset whose object 1 is another model
    (here the toy's object 2) is estimated with a warning, and refused with --strict."""
    import shutil

    for folder in ("models", "models_eval"):
        shutil.copy(toy_copy / folder / "obj_000002.ply", toy_copy / folder / "obj_000001.ply")
    args = ["estimate", "--run", str(tiny_run), "--dataset", str(toy_copy), "--out",
            str(tmp_path / "r_toy-test.csv")]  # fmt: skip
    warned = runner.invoke(app, args)
    assert warned.exit_code == 0, warned.output
    assert "warning: obj_id 1 of" in warned.stderr and "is not the model" in warned.stderr
    strict = runner.invoke(app, [*args[:-1], str(tmp_path / "s_toy-test.csv"), "--strict"])
    assert strict.exit_code == 2 and "is not the model" in strict.stderr
    assert not (tmp_path / "s_toy-test.csv").exists()
    same = runner.invoke(app, ["estimate", "--run", str(tiny_run), "--dataset", str(toy_root),
                               "--out", str(tmp_path / "t_toy-test.csv")])  # fmt: skip
    assert "warning" not in same.stderr


def test_help_lists_the_choices_in_words_and_version_prints():
    import ncf

    result = runner.invoke(app, ["train", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for choices in ("ncf|bl-full|bl-visib|detector", "rmsprop|adam|adamw", "auto|fp32|bf16",
                    "auto|cpu|cuda", "constant|cosine", "paper|small|tiny"):  # fmt: skip
        assert choices in result.output, choices
    for machine_word in ("<bool>", "<path>", "<int>", "<float>", "<str>", "list["):
        assert machine_word not in result.output
    assert "INTEGER" in result.output and "NUMBER" in result.output
    version = runner.invoke(app, ["--version"])
    assert version.exit_code == 0 and version.output.strip() == f"ncf {ncf.__version__}"


def test_no_command_shows_a_choice_as_a_python_type_and_the_list_follows_a_users_order():
    from ncf.app.cli import COMMAND_ORDER

    listing = runner.invoke(app, ["--help"], env={"COLUMNS": "200"}).output
    commands = listing[listing.index("Commands"):]
    names = [line.split()[1] for line in commands.splitlines()
             if line.startswith("│ ") and line[2] != " "]  # fmt: skip
    assert names == list(COMMAND_ORDER) and names[:2] == ["demo", "estimate"]
    for command in COMMAND_ORDER:
        result = runner.invoke(app, [command, "--help"], env={"COLUMNS": "200"})
        assert result.exit_code == 0, command
        assert "TYPING" not in result.output.upper() or "typing" in command, command
    estimate = runner.invoke(app, ["estimate", "--help"], env={"COLUMNS": "200"}).output
    assert "auto|cpu|cuda" in estimate and "auto|fp32|bf16" in estimate


def test_help_into_a_pipe_is_not_cut_to_80_columns():
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "TERMINAL_WIDTH")}
    out = subprocess.run([sys.executable, "-m", "ncf", "train", "--help"], capture_output=True,
                         text=True, env=env, timeout=120).stdout  # fmt: skip
    assert max(len(line) for line in out.splitlines()) > 120
    assert "auto (CUDA when present), cpu or cuda." in out  # one option's help on one line


def test_a_copy_of_a_shipped_run_estimates_anywhere(toy_root, tmp_path):
    from ncf.app.demo import WEIGHTS
    from ncf.runs import SHIPPED_MODELS, Run

    copy = Path(shutil.copytree(WEIGHTS / "box_ncf", tmp_path / "elsewhere" / "run"))
    assert Run.read(copy).models_folder == SHIPPED_MODELS
    image = toy_root / "test" / "000001" / "rgb" / "000000.png"
    args = ["estimate", "--run", str(copy), "--image", str(image), "--K", "300,300,160,120",
            "--obj-id", "2", "--box", "100,60,120,100", "--json", str(tmp_path / "p.json"),
            "--overlay", str(tmp_path / "p.png")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "p.png").is_file()
    config = json.loads((copy / "config.json").read_text())
    config["objects"]["2"]["digest"] = "0" * 16  # another model of the same id: not borrowed
    (copy / "config.json").write_text(json.dumps(config))
    assert Run.read(copy).models_folder == copy / "../objects"
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "objects" in result.stderr


def test_an_unknown_option_or_a_bad_value_is_one_line():
    cases = ((["train", "--bogus"], "No such option: --bogus"),
             (["train", "--steps", "x"], "'--steps'"),
             (["estimate", "--run", "r", "--precision", "fp8"], "'--precision'"))  # fmt: skip
    for args, needle in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2
        (line,) = result.stderr.strip().splitlines()
        assert line.startswith("error: ") and needle in line


def test_objects_into_a_non_empty_folder_refuses_unless_forced(tmp_path):
    (tmp_path / "keep.txt").write_text("mine")
    refused = runner.invoke(app, ["objects", "--out", str(tmp_path)])
    assert refused.exit_code == 2 and "--force" in refused.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    forced = runner.invoke(app, ["objects", "--out", str(tmp_path), "--force"])
    assert forced.exit_code == 0 and (tmp_path / "obj_000004.ply").is_file()


def test_options_defaulting_to_none_keep_their_name_and_help_on_every_python():
    """Python 3.10's get_type_hints wraps ``Annotated[X | None, Option]`` with default None in
    Optional[...]; typer then loses the option's name (``--json`` became ``--json-out``)."""
    from typing import Annotated, Optional

    from ncf.app.options import _without_implicit_optional

    annotated = Annotated[Optional[int], "option"]  # noqa: UP045
    assert _without_implicit_optional(Optional[annotated]) is annotated  # noqa: UP045
    assert _without_implicit_optional(annotated) is annotated
    assert _without_implicit_optional(Optional[int]) == Optional[int]  # noqa: UP045
    help_text = runner.invoke(app, ["estimate", "--help"], terminal_width=200).output
    assert "--json " in help_text and "JSON of --image" in help_text


def test_train_resumes_with_the_runs_settings_and_refuses_others_in_one_line(tiny_run, toy_root,
                                                                             tmp_path):  # fmt: skip
    run = shutil.copytree(tiny_run, tmp_path / "run")
    args = ["train", "--dataset", str(toy_root), *TINY_RUN_OPTIONS, "--out", str(run),
            "--steps", "21", "--resume"]  # fmt: skip
    switched_on = [a for a in args if a != "--no-augment"]  # augmentation's default: on
    result = runner.invoke(app, switched_on)
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.strip().splitlines()
    assert "config.json: train.augment: the run was trained with False" in line
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert json.loads((run / "config.json").read_text())["train"]["steps"] == 21
