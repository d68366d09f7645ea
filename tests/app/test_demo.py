import dataclasses
import json
import shutil

from ncf.app.demo import DemoRecipe, find_runs, run_demo


def test_demo_pipeline_writes_a_report(tiny_run, tiny_baseline_run, tmp_path):
    """The whole chain on 3 images with briefly trained toy runs standing in for the shipped
    ones (their poses are wrong; the test is about the plumbing and the report)."""
    runs = tmp_path / "runs"
    shutil.copytree(tiny_run, runs / "ncf_obj01")
    shutil.copytree(tiny_baseline_run, runs / "bl-full_obj01")
    shutil.copytree(tiny_baseline_run, runs / "bl-visib_obj01")
    config = runs / "bl-full_obj01" / "config.json"  # the same network stands in for BL-full
    config.write_text(config.read_text().replace('"method": "bl-visib"', '"method": "bl-full"'))
    # the NCF run as if trained with the head: the report reads the training settings only
    ncf_config = runs / "ncf_obj01" / "config.json"
    content = json.loads(ncf_config.read_text())
    content["train"]["near_weight"] = 0.1
    ncf_config.write_text(json.dumps(content))
    lines = []
    result = run_demo(tmp_path / "demo", recipe=DemoRecipe(test_images=3), runs_dir=runs,
                      workers=1, say=lines.append)  # fmt: skip
    assert set(result.scores) == {"NCF", "BL-full", "BL-visib"}
    for scores in result.scores.values():
        assert 0.0 <= scores["bop19_average_recall"] <= 1.0
    page = result.report.read_text()
    for needle in ("AR_VSD", "AR_MSSD", "AR_MSPD", "occlusion.png", "Gallery", "pebble"):
        assert needle in page
    assert (tmp_path / "demo" / "occlusion.png").stat().st_size > 10_000
    gallery = list((tmp_path / "demo" / "gallery").rglob("overlay.png"))
    assert gallery, "the gallery has at least one estimate"
    assert any("AR" in line for line in lines)
    # the runs know object 1 only: the other objects' targets would score as misses
    targets = json.loads((tmp_path / "demo" / "eval" / "targets_bop19_test.json").read_text())
    assert targets and {t["obj_id"] for t in targets} == {1}
    assert any("targets of objects [1]" in line for line in lines)
    assert "Scored: the targets of objects 1 (those every method has a model for)" in page
    assert page.count("near-surface head λ_n 0.1") == 1  # NCF's, not the baselines'


def test_runs_are_found_by_their_config_not_their_name(tiny_run, tiny_baseline_run, tmp_path):
    shutil.copytree(tiny_run, tmp_path / "anything")
    shutil.copytree(tiny_baseline_run, tmp_path / "ncf_obj03")  # a misleading name
    (tmp_path / "other").mkdir()
    found = find_runs(tmp_path)
    assert sorted(found) == ["bl-visib", "ncf"]
    assert [run.path.name for run in found["ncf"]] == ["anything"]


def test_demo_with_zoom_runs_and_a_detector(toy_root, tmp_path):
    """Zoom-mode runs look through the detector run; each again through the GT boxes (the
    oracle rows);
    another test seed draws another test split."""
    from ncf.config import TrainConfig, ZoomSampleConfig
    from ncf.training.loop import train

    samples = ZoomSampleConfig(near_surface=400, in_sphere=50, in_ball=100, inside=100,
                               outside=100, per_view=64, mask_pixels=64,
                               other_pixels=64)  # fmt: skip
    runs = tmp_path / "runs"
    common = dict(dataset=str(toy_root), split="test", steps=2, batch_size=2, lr=1e-3,
                  optimizer="adam", zoom_samples=samples)  # fmt: skip
    for method, objects in (("ncf", (1, 2)), ("bl-full", (1,)), ("bl-visib", (1,))):
        train(TrainConfig(obj_ids=objects, out=str(runs / method), preset="zoom-tiny",
                          method=method, **common))  # fmt: skip
    train(TrainConfig(obj_ids=(1, 2), out=str(runs / "detector"), preset="detector-tiny",
                      method="detector", **common))  # fmt: skip
    lines = []
    result = run_demo(tmp_path / "demo", recipe=DemoRecipe(test_images=2), runs_dir=runs,
                      workers=1, say=lines.append, test_seed=9)  # fmt: skip
    assert set(result.scores) == {"NCF", "BL-full", "BL-visib", "NCF, GT boxes",
                                  "BL-full, GT boxes", "BL-visib, GT boxes"}  # fmt: skip
    assert (tmp_path / "demo" / "data" / "test9").is_dir()
    assert (tmp_path / "demo" / "data" / "test9_targets_bop19.json").is_file()
    assert not (tmp_path / "demo" / "data" / "test_targets_bop19.json").exists()
    assert (tmp_path / "demo" / "eval" / "ncf-gt-boxes" / "scores_bop19.json").is_file()
    assert any("recall_bbox_obj" in line for line in lines)  # the detector's own scores
    # the table compares the methods on object 1 (what every method has), the per-object table
    # shows NCF on object 2 too, and the baselines without a model there as "–"
    targets = json.loads((tmp_path / "demo" / "eval" / "targets_bop19_test9.json").read_text())
    assert {t["obj_id"] for t in targets} == {1}
    own = tmp_path / "demo" / "eval" / "ncf-own-objects" / "per_object.json"
    assert {int(row["obj_id"]) for row in json.loads(own.read_text())} == {1, 2}
    assert not (tmp_path / "demo" / "eval" / "bl-full-own-objects").exists()
    assert any(line.strip().startswith("NCF per object") for line in lines)
    page = result.report.read_text()
    assert "Per visible fraction" in page and "NCF, GT boxes" in page
    row = page[page.index("<td>2 (box)</td>"):].split("</tr>")[0]
    # BL-full and BL-visib, from the image and through GT boxes, and the ratio: no model of the box
    assert row.count("<td>–</td>") == 5, row


def test_the_recipe_gives_the_ruler_points_along_its_rays_and_a_larger_network(tmp_path):
    from ncf.app.demo import DemoRecipe, training_configs
    from ncf.config import ZoomSampleConfig

    configs = training_configs(tmp_path / "data", tmp_path / "runs")
    for name in ("ruler_ncf", "ruler_bl-full", "ruler_bl-visib"):  # one recipe per object
        assert configs[name].zoom_samples.along_rays == 4_000
        assert configs[name].preset == "zoom-96-large"
        assert configs[name].method == name.removeprefix("ruler_")
    for name in ("pebble_ncf", "box_ncf", "can_ncf", "pebble_bl-full"):
        assert configs[name].zoom_samples == ZoomSampleConfig()  # along_rays 0
        assert configs[name].preset == "zoom"
    assert configs["ruler_ncf"].out == str(tmp_path / "runs" / "ruler_ncf")
    assert DemoRecipe().ray_band(4) == 2  # NCF's only, at test time
    assert DemoRecipe().ray_band(1) == 0


def test_the_recipe_gives_only_the_ncf_runs_a_near_surface_head(tmp_path):
    from ncf.app.demo import DemoRecipe, training_configs

    configs = training_configs(tmp_path / "data", tmp_path / "runs")
    for obj in ("pebble", "box", "can", "ruler"):
        assert configs[f"{obj}_ncf"].loss.near_weight == 0.1
        assert configs[f"{obj}_bl-full"].loss.near_weight == 0.0  # a baseline refuses a head
        assert configs[f"{obj}_bl-visib"].loss.near_weight == 0.0
    assert configs["detector"].loss.near_weight == 0.0
    assert DemoRecipe().pose_recipe("ncf", 2) == "demo-ncf"
    assert DemoRecipe().pose_recipe("bl-full", 4) == "demo-pose-thin"


def test_an_objects_ncf_seed_changes_its_ncf_runs_seed_only(tmp_path):
    from ncf.app.demo import training_configs

    configs = training_configs(tmp_path / "data", tmp_path / "runs")  # the ruler's NCF: seed 1
    assert {name for name, cfg in configs.items() if cfg.seed != 0} == {"ruler_ncf"}
    assert configs["ruler_ncf"].seed == 1


def test_the_report_names_every_preset_and_step_count_of_a_methods_runs():
    from types import SimpleNamespace

    from ncf.app.demo import recipe_of
    from ncf.config import ZoomConfig, preset

    def run(name, steps, band=0.0, obj_ids=(1,)):
        train = {"preset": name, "batch_size": 16, "lr": 1e-3, "optimizer": "adam",
                 "roll_deg": 180.0, "steps": 20_000}  # fmt: skip
        model = dataclasses.replace(preset("zoom"), zoom=ZoomConfig(ray_band=band))
        return SimpleNamespace(train=train, trained_steps=lambda: steps, model=model,
                               obj_ids=obj_ids)  # fmt: skip

    settings = recipe_of([run("zoom", 20_000), run("zoom-96", 20_000), run("zoom", 7_500)])
    assert settings["preset"] == "zoom / zoom-96"
    assert settings["steps"] == "7500 / 20000"
    assert settings["lr"] == 1e-3 and settings["roll_deg"] == 180.0
    assert settings["near_weight"] == ""  # runs from before the head: none
    headed = run("zoom", 20_000)
    headed.train["loss"] = {"near_weight": 0.1}
    assert recipe_of([headed, run("zoom", 20_000)])["near_weight"] == "0 / 0.1"
    assert recipe_of([headed])["near_weight"] == "0.1"
    assert settings["ray_band"] == ""
    banded = [run("zoom", 20_000, 2.0, (4,)), run("zoom", 20_000), run("zoom", 20_000, 1.5, (1, 2))]
    assert recipe_of(banded)["ray_band"] == "1.5 (objects 1, 2), 2 (object 4)"


def test_the_recipe_stores_an_objects_ray_band_with_its_trained_ncf_run(toy_root, tmp_path,
                                                                        monkeypatch):  # fmt: skip
    """``DemoRecipe.ray_bands`` reaches the NCF run's config.json once it is trained (a
    tiny zoom run stands in for the training); the recipe's other runs get none."""
    import ncf.training.loop
    from ncf.app.demo import train_models
    from ncf.config import TrainConfig, ZoomSampleConfig
    from ncf.runs import Run
    from ncf.training.loop import train

    samples = ZoomSampleConfig(near_surface=400, in_sphere=50, in_ball=100, inside=100,
                               outside=100, per_view=64)  # fmt: skip
    stand_in = tmp_path / "stand_in"
    train(TrainConfig(dataset=str(toy_root), split="test", obj_ids=(1,), out=str(stand_in),
                      preset="zoom-tiny", steps=2, batch_size=2, zoom_samples=samples))  # fmt: skip
    monkeypatch.setattr(ncf.training.loop, "train",
                        lambda cfg, resume, progress: shutil.copytree(stand_in, cfg.out))
    recipe = DemoRecipe(ray_bands=((4, 2.0),))
    done = train_models(tmp_path / "data", tmp_path / "runs", recipe,
                        names=("ruler_ncf", "box_ncf"))  # fmt: skip
    assert Run.read(done["ruler_ncf"]).model.zoom.ray_band == 2.0
    assert Run.read(done["box_ncf"]).model.zoom.ray_band == 0.0
