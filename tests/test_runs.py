"""A run folder is self-contained: it estimates, draws and resumes without its dataset."""

import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from ncf.app.cli import app
from ncf.errors import DataError
from ncf.runs import Run

runner = CliRunner()


@pytest.fixture
def moved(tiny_run, toy_root, tmp_path):
    """A copy of the run and of its training dataset; the dataset copy is what the run's config
    names, and it is deleted: only the run folder is left."""
    data = shutil.copytree(toy_root, tmp_path / "data")
    run = shutil.copytree(tiny_run, tmp_path / "run")
    config = run / "config.json"
    content = json.loads(config.read_text())
    content["train"]["dataset"] = str(data)
    config.write_text(json.dumps(content))
    image = tmp_path / "image.png"
    shutil.copy(next((data / "test" / "000001" / "rgb").iterdir()), image)
    shutil.rmtree(data)
    return run, image


def test_a_run_without_its_dataset_estimates_and_draws(moved, tmp_path):
    run, image = moved
    args = ["estimate", "--run", str(run), "--image", str(image), "--K", "300,300,160,120",
            "--json", str(tmp_path / "p.json"), "--overlay", str(tmp_path / "o.png")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "p.json").read_text())["obj_id"] == 1
    assert (tmp_path / "o.png").stat().st_size > 1000
    result = runner.invoke(app, ["visualize", "--run", str(run), "--image", str(image), "--K",
                                 "300,300,160,120", "--out", str(tmp_path / "fig")])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert (tmp_path / "fig" / "overlay.png").is_file()


def test_a_failing_overlay_writes_no_json(moved, tmp_path):
    run, image = moved
    (run / "objects" / "obj_000001.ply").write_bytes(b"not a ply")
    args = ["estimate", "--run", str(run), "--image", str(image), "--K", "300,300,160,120",
            "--json", str(tmp_path / "p.json"), "--overlay", str(tmp_path / "o.png")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 2 and "obj_000001.ply" in result.output
    assert not (tmp_path / "p.json").exists()


def test_the_run_records_what_inference_needs(tiny_run, toy_root):
    from ncf.bop import BopDataset

    run = Run.read(tiny_run)
    info = run.models_info()[1]
    assert info.diameter == pytest.approx(BopDataset(toy_root).models_info()[1].diameter)
    mesh = run.load_model(1)
    np.testing.assert_allclose(mesh.vertices, BopDataset(toy_root).load_model(1).vertices)
    near, far = run.objects[1].depth_range
    z = [g.cam_t_obj[2] for gts in BopDataset(toy_root).scene("test", 1).gt.values()
         for g in gts if g.obj_id == 1]  # fmt: skip
    assert near < min(z) and far > max(z)
    assert run.trained_steps() == 20


def test_a_copied_run_resumes_with_more_steps(tiny_run, toy_root, tmp_path):
    from ncf.config import SampleConfig, TrainConfig
    from ncf.training.loop import train

    run = shutil.copytree(tiny_run, tmp_path / "run")
    samples = SampleConfig(near_surface=600, in_sphere=100, in_frustum=100, inside=150, outside=150)
    cfg = TrainConfig(dataset=str(toy_root), split="test", obj_ids=(1,), out=str(run),
                      preset="tiny", steps=24, batch_size=2, lr=1e-3, optimizer="adam",
                      checkpoint_every=20, samples=samples, augment=False)  # fmt: skip
    logs = train(cfg, resume=True)
    assert [log.step for log in logs] == [21, 22, 23, 24]
    assert Run.read(run).trained_steps() == 24


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda run: (run / "config.json").unlink(), "config.json: not found"),
        (lambda run: (run / "config.json").write_text("{"), "config.json: not JSON"),
        (lambda run: (run / "config.json").write_text("[1]"), "not a run config"),
        (lambda run: (run / "config.json").write_text('{"format": 1}'), "format 1"),
        (lambda run: (run / "weights.safetensors").write_bytes(b"x" * 10), "not a safetensors"),
        (lambda run: (run / "weights.safetensors").unlink(), "weights.safetensors: not found"),
        (lambda run: (run / "objects" / "models_info.json").write_text("{"), "models_info.json"),
    ],
)
def test_a_damaged_run_is_one_line_naming_the_file(tiny_run, toy_root, tmp_path, damage,
                                                  message):  # fmt: skip
    run = shutil.copytree(tiny_run, tmp_path / "run")
    damage(run)
    args = ["estimate", "--run", str(run), "--dataset", str(toy_root), "--out",
            str(tmp_path / "x_toy-test.csv")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    (line,) = result.output.strip().splitlines()
    assert line.startswith("error: ") and message in line


def test_a_config_with_a_field_of_the_wrong_type_is_refused(tiny_run, tmp_path):
    run = shutil.copytree(tiny_run, tmp_path / "run")
    content = json.loads((run / "config.json").read_text())
    content["objects"]["1"]["coord_half"] = "wide"
    (run / "config.json").write_text(json.dumps(content))
    with pytest.raises(DataError, match="objects"):
        Run.read(run)


def test_weights_stored_in_float16_load_as_the_same_network_to_rounding(tiny_run, tmp_path):
    import torch
    from safetensors.torch import load_file, save_file

    from ncf.methods.registry import method_of
    from ncf.runs import WEIGHTS, load_weights, store_weights_in_float16

    run = Run.read(shutil.copytree(tiny_run, tmp_path / "run"))
    before = run.weights()
    assert store_weights_in_float16(run.path) == 2 * sum(
        v.numel() for v in before.values() if v.dtype == torch.float32
    )
    after = run.weights()
    assert run.trained_steps() == 20  # the metadata kept
    for key, value in before.items():
        expected = torch.float16 if value.dtype == torch.float32 else value.dtype
        assert after[key].dtype == expected, key
        torch.testing.assert_close(after[key].float(), value.float(), rtol=2**-11, atol=2**-25)
    assert store_weights_in_float16(run.path) == 0  # already stored so

    method = method_of(run.method, run.model)
    models = [method.network(run.model, 1) for _ in range(2)]
    for model, weights in zip(models, (before, after), strict=True):
        load_weights(model, weights, run.path / WEIGHTS)
        model.eval()
    assert all(p.dtype == torch.float32 for p in models[1].parameters())
    width, height = run.model.image_size
    image = torch.rand(1, 3, height, width) * 2 - 1
    points = torch.rand(1, 64, 3) * torch.tensor([40.0, 40, 100]) + torch.tensor([-20.0, -20, 350])
    with torch.no_grad():
        fp32, fp16 = (model(image, points)[-1] for model in models)
    assert not torch.equal(fp32.coords, fp16.coords)  # the rounding is there ...
    for a, b in ((fp32.coords, fp16.coords), (fp32.sdf, fp16.sdf)):  # ... and small
        torch.testing.assert_close(b, a, rtol=0, atol=0.01 * a.abs().max().item())

    huge = {**load_file(run.path / WEIGHTS), "huge": torch.full((2,), 1e5)}
    save_file(huge, run.path / WEIGHTS)
    store_weights_in_float16(run.path)
    assert load_file(run.path / WEIGHTS)["huge"].dtype == torch.float32  # beyond ±65504


def test_runs_sharing_one_models_folder_read_and_estimate_as_before(moved, tiny_baseline_run,
                                                                   tmp_path):  # fmt: skip
    from ncf.runs import vertices_digest

    run, image = moved
    other = shutil.copytree(tiny_baseline_run, tmp_path / "other")
    before = Run.read(run)
    info, vertices = before.models_info(), before.load_model(1).vertices
    shared = tmp_path / "models"
    for path in (run, other):
        moved_run = Run.read(path).share_models(shared)
        assert not (path / "objects").exists()
        assert moved_run == Run.read(path) and Run.read(path).models == "../models"
    assert sorted(p.name for p in shared.iterdir()) == ["models_info.json", "obj_000001.ply"]
    for path in (run, other):
        after = Run.read(path)
        assert after.models_info()[1].to_json() == info[1].to_json()
        np.testing.assert_array_equal(after.load_model(1).vertices, vertices)
        assert vertices_digest(after.load_model(1)) == after.objects[1].digest
    args = ["estimate", "--run", str(run), "--image", str(image), "--K", "300,300,160,120",
            "--json", str(tmp_path / "p.json")]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert json.loads((tmp_path / "p.json").read_text())["obj_id"] == 1


def test_a_run_is_not_pointed_at_a_models_folder_with_another_model(tiny_run, tmp_path):
    run = shutil.copytree(tiny_run, tmp_path / "run")
    shared = tmp_path / "models"
    shared.mkdir()
    (shared / "obj_000001.ply").write_bytes(b"another model")
    config = (run / "config.json").read_bytes()
    with pytest.raises(DataError, match=r"obj_000001\.ply: differs"):
        Run.read(run).share_models(shared)
    assert (run / "config.json").read_bytes() == config  # nothing changed
    assert (run / "objects" / "obj_000001.ply").is_file()
    assert sorted(p.name for p in shared.iterdir()) == ["obj_000001.ply"]


@pytest.mark.parametrize("models", ["/abs/objects", "", 3])
def test_a_models_folder_that_is_not_a_relative_path_is_refused(tiny_run, tmp_path, models):
    run = shutil.copytree(tiny_run, tmp_path / "run")
    content = json.loads((run / "config.json").read_text())
    content["models"] = models
    (run / "config.json").write_text(json.dumps(content))
    with pytest.raises(DataError, match=r"config\.json: models"):
        Run.read(run)


def test_a_training_change_is_found_and_a_setting_an_older_run_lacks_counts_as_its_default():
    import dataclasses

    from ncf.config import LossConfig, TrainConfig
    from ncf.runs import first_training_change

    cfg = TrainConfig(dataset="d", split="train", obj_ids=(1,), out="r", preset="zoom")
    stored = json.loads(json.dumps(dataclasses.asdict(cfg)))
    assert first_training_change(stored, dataclasses.asdict(cfg)) is None
    more = dataclasses.replace(cfg, steps=5_000, out="elsewhere", precision="bf16")
    assert first_training_change(stored, dataclasses.asdict(more)) is None  # resumable
    headed = dataclasses.asdict(dataclasses.replace(cfg, loss=LossConfig(near_weight=0.1)))
    assert first_training_change(stored, headed) == ("loss.near_weight", 0.0, 0.1)
    older = {k: v for k, v in stored.items() if k != "loss"}  # before the head existed
    older["zoom_samples"] = {k: v for k, v in stored["zoom_samples"].items() if k != "along_rays"}
    assert first_training_change(older, dataclasses.asdict(cfg)) is None
    assert first_training_change(older, headed) == ("loss.near_weight", 0.0, 0.1)
    # a run from before TrainConfig.loss kept the head's λ_n and δ in the training config
    flat = older | {"near_weight": 0.1, "near_delta": None}
    assert first_training_change(flat, headed) is None
    assert first_training_change(flat, dataclasses.asdict(cfg)) == ("loss.near_weight", 0.1, 0.0)
    rays = dataclasses.replace(cfg, zoom_samples=dataclasses.replace(cfg.zoom_samples,
                                                                     along_rays=4_000))
    assert first_training_change(older, dataclasses.asdict(rays)) == (
        "zoom_samples.along_rays", 0, 4_000)
    later = stored | {"a_later_setting": 1}
    assert first_training_change(later, dataclasses.asdict(cfg)) is None
