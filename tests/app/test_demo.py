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


def test_runs_are_found_by_their_config_not_their_name(tiny_run, tiny_baseline_run, tmp_path):
    shutil.copytree(tiny_run, tmp_path / "anything")
    shutil.copytree(tiny_baseline_run, tmp_path / "ncf_obj03")  # a misleading name
    (tmp_path / "other").mkdir()
    found = find_runs(tmp_path)
    assert sorted(found) == ["bl-visib", "ncf"]
    assert [run.path.name for run in found["ncf"]] == ["anything"]
