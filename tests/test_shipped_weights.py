"""The weights in ncf/weights: runs that read, whose shared models are the ones they were trained
on, within the package's size budget."""

import re
from pathlib import PurePosixPath

from ncf.app.demo import WEIGHTS, find_runs
from ncf.runs import vertices_digest

BUDGET_BYTES = 20_000_000


def test_every_shipped_run_reads_its_own_models_from_the_shared_folder():
    runs = [run for found in find_runs(WEIGHTS).values() for run in found]
    assert {run.method for run in runs} >= {"ncf", "bl-full", "bl-visib", "detector"}
    for run in runs:
        assert run.models == "../objects" and not (run.path / "objects").exists(), run.path
        infos = run.models_info()
        for obj_id, obj in run.objects.items():
            assert vertices_digest(run.load_model(obj_id)) == obj.digest, (run.path, obj_id)
            assert infos[obj_id].diameter > 0


def package_data_globs() -> list[str]:
    """pyproject.toml's package-data globs of ncf (relative to the ncf folder)."""
    text = (WEIGHTS.parents[1] / "pyproject.toml").read_text()
    line = re.search(r"^ncf = \[(.*)\]$", text, re.MULTILINE)
    assert line, "no package-data line for ncf in pyproject.toml"
    return re.findall(r'"([^"]+)"', line.group(1))


def test_the_packaged_weights_fit_the_budget():
    """What the package ships of ncf/weights (its package-data globs) stays within 20 MB; the
    LM-O runs (ncf/weights/lmo, ~12 MB) are the repository's only."""
    globs = package_data_globs()
    packaged = [f for f in WEIGHTS.rglob("*") if f.is_file()
                and any(PurePosixPath(f.relative_to(WEIGHTS.parent).as_posix()).match(g)
                        for g in globs)]  # fmt: skip
    assert not [f for f in packaged if "lmo" in f.relative_to(WEIGHTS).parts]
    assert any(f.suffix == ".safetensors" for f in packaged)
    assert sum(f.stat().st_size for f in packaged) <= BUDGET_BYTES


def test_every_shipped_run_was_trained_with_the_recipe(tmp_path):
    """What ``experiments/train_demo_weights.py`` trains is what ships: each run's training
    settings are its recipe config's, but for those a resumed run may change (where its files
    are, how long, on what machine)."""
    import dataclasses

    from ncf.app.demo import training_configs
    from ncf.runs import first_training_change

    recipe = training_configs(tmp_path / "data", tmp_path / "runs")
    runs = [run for found in find_runs(WEIGHTS).values() for run in found]
    assert {run.path.name for run in runs} == set(recipe)
    for run in runs:
        asked = dataclasses.asdict(recipe[run.path.name])
        assert first_training_change(run.train, asked) is None, run.path.name


def test_every_shipped_ncf_run_carries_its_objects_ray_band():
    """The test-time ray band of an object's recipe (the ruler's B = 2) is stored with its NCF
    run, so that ``ncf estimate`` and ``ncf demo`` use it without being told."""
    from ncf.app.demo import DemoRecipe

    recipe = DemoRecipe()
    for run in find_runs(WEIGHTS)["ncf"]:
        band = recipe.ray_band(run.obj_ids[0])
        assert run.model.zoom.ray_band == band, run.path.name
