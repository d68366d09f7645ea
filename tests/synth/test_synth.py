import filecmp
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from ncf import bop
from ncf.bop.check import check_dataset
from ncf.geometry.camera import depth_to_distance
from ncf.render.visibility import visible_mask
from ncf.synth.config import SynthConfig
from ncf.synth.job import SynthJob
from ncf.synth.writer import synthesize

SMALL = SynthConfig(width=160, height=120, depth_range=(250.0, 500.0))


def job(out: Path, **kwargs) -> SynthJob:
    fields = {"split": "test", "num_images": 6, "config": SMALL, "scene_size": 4, "seed": 3}
    return SynthJob(out=out, **{**fields, **kwargs})


def tree(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def synth_root(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("synth") / "ds"
    synthesize(job(out), None, workers=1)
    return out


def test_a_generated_dataset_is_complete_and_passes_check_dataset(synth_root):
    report = check_dataset(synth_root)
    assert report.ok, report.problems
    assert report.obj_ids == [1, 2, 3, 4]
    (split,) = report.splits
    assert (split.scenes, split.images) == (2, 6)  # scenes of at most 4 images
    assert split.images_with_depth == 6 and split.instances_with_mask == split.instances
    assert (synth_root / "test_targets_bop19.json").is_file()
    infos = bop.load_models_info(synth_root / "models_eval" / "models_info.json")
    assert len(infos[2].symmetries_discrete) == 3 and len(infos[3].symmetries_continuous) == 1


def test_visib_fract_and_masks_agree_with_a_recomputation_from_the_files(synth_root):
    from ncf.render.raycast import raycast

    ds = bop.BopDataset(synth_root)
    scene = ds.scene("test", 0)
    checked = 0
    for im_id in scene.im_ids:
        depth = scene.load_depth(im_id)
        K = scene.camera[im_id].K
        for gt_id, (gt, info) in enumerate(zip(scene.gt[im_id], scene.gt_info[im_id], strict=True)):
            mesh = ds.load_model(gt.obj_id)
            # calc_gt_info, the slow way: the whole 3× canvas, no ray window.
            K3 = K.copy()
            K3[:2, 2] += [160, 120]
            large = raycast([mesh], [(gt.cam_R_obj, gt.cam_t_obj)], K3, 480, 360).depth
            own = large[120:240, 160:320]
            vis = visible_mask(depth_to_distance(depth, K), depth_to_distance(own, K), 15.0)
            fract = vis.sum() / max((large > 0).sum(), 1)
            assert info.visib_fract == pytest.approx(fract, abs=1e-12)
            np.testing.assert_array_equal(scene.load_mask(im_id, gt_id), own > 0)
            np.testing.assert_array_equal(scene.load_mask(im_id, gt_id, visible=True), vis)
            checked += 1
    assert checked >= 4


def test_the_same_seed_gives_the_same_bytes_with_any_number_of_workers(synth_root, tmp_path):
    synthesize(job(tmp_path / "again"), None, workers=2)
    assert tree(tmp_path / "again") == tree(synth_root)
    synthesize(job(tmp_path / "other", seed=4), None, workers=1)
    a = (synth_root / "test" / "000000" / "rgb" / "000000.jpg").read_bytes()
    assert (tmp_path / "other" / "test" / "000000" / "rgb" / "000000.jpg").read_bytes() != a


def test_an_interrupted_run_resumes_to_the_same_result(synth_root, tmp_path):
    out = tmp_path / "resumed"

    def interrupt_after_5(done: int) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        synthesize(job(out), None, progress=interrupt_after_5)
    assert (out / "test" / "000000" / "scene_gt_info.json").is_file()  # scene 0 finished
    assert not (out / "test" / "000001" / "scene_gt_info.json").exists()  # scene 1 was not
    # What a SIGKILL in the middle of a write leaves: atomic_path's temporary file.
    (out / "test" / "000001" / "rgb" / ".000001.k1ll3d.jpg").write_bytes(b"\xff\xd8")
    seen = []
    counts = synthesize(job(out), None, progress=seen.append)
    assert counts == {"scenes": 1, "images": 2, "resumed_images": 4}
    assert seen[0] == 4 and seen[-1] == 6
    assert tree(out) == tree(synth_root)
    assert filecmp.cmp(out / "test_targets_bop19.json", synth_root / "test_targets_bop19.json")


def test_resuming_with_other_settings_is_refused_naming_the_setting(synth_root, tmp_path):
    out = Path(shutil.copytree(synth_root, tmp_path / "copy"))
    with pytest.raises(Exception, match=r"other settings \(seed: 3 before, 9 now\)"):
        synthesize(job(out, seed=9), None)
    other = SynthConfig(width=160, height=120, depth_range=(250.0, 600.0))
    with pytest.raises(Exception, match=r"config\.depth_range: \[250.0, 500.0\] before"):
        synthesize(job(out, config=other), None)
    with pytest.raises(Exception, match="num_images: 6 before, 3 now"):
        synthesize(job(out, num_images=3), None)
    settings = json.loads((out / "synth_config.json").read_text())
    assert settings["test"]["seed"] == 3


def test_a_split_is_extended_with_more_images_of_the_same_settings(synth_root, tmp_path):
    out = Path(shutil.copytree(synth_root, tmp_path / "copy"))
    counts = synthesize(job(out, num_images=9), None)
    assert counts["resumed_images"] == 4 and counts["images"] == 5  # scene 1 completed, scene 2
    straight = tmp_path / "straight"
    synthesize(job(straight, num_images=9), None)
    assert tree(out) == tree(straight)  # the same bytes as a split made at that size


def test_models_of_a_dataset_root_are_suggested(toy_root):
    with pytest.raises(Exception, match=r"did you mean .*/models\?"):
        synthesize(job(toy_root / "x"), toy_root)


def test_a_test_split_covers_every_visibility_bin(tmp_path):
    config = SynthConfig(
        width=160, height=120, depth_range=(250.0, 500.0), targets_per_image=(2, 4)
    )
    out = tmp_path / "vis"
    synthesize(SynthJob(out=out, split="test", num_images=24, config=config, seed=1), None)
    fracts = [
        i.visib_fract
        for s in bop.BopDataset(out).scene_ids("test")
        for infos in bop.BopDataset(out).scene("test", s).gt_info.values()
        for i in infos
    ]
    hist = np.histogram(fracts, np.linspace(0.1, 1.0, 10))[0]
    assert (hist > 0).all(), hist


def test_bad_models_are_one_line_errors(tmp_path):
    from ncf.errors import DataError

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataError, match=r"no obj_XXXXXX\.ply models"):
        synthesize(job(tmp_path / "o1"), empty)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "obj_000001.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n"
    )
    with pytest.raises(DataError, match="not a triangle mesh"):
        synthesize(job(tmp_path / "o2"), bad)
    assert not (tmp_path / "o1").exists() and not (tmp_path / "o2").exists()


def test_user_models_with_symmetries_pass_through(toy_root, tmp_path):
    out = tmp_path / "user"
    synthesize(job(out, num_images=2, obj_ids=(2,)), toy_root / "models")
    infos = bop.load_models_info(out / "models" / "models_info.json")
    assert len(infos[2].symmetries_continuous) == 1 and len(infos[1].symmetries_discrete) == 3
    scene = bop.BopDataset(out).scene("test", 0)
    assert all(any(g.obj_id == 2 for g in gts) for gts in scene.gt.values())  # 2 is the target


def test_depth_beyond_the_uint16_range_is_stored_as_missing(tmp_path):
    config = SynthConfig(
        width=160, height=120, depth_range=(4500.0, 6000.0), ground_plane_share=1.0
    )
    out = tmp_path / "far"
    synthesize(SynthJob(out=out, split="test", num_images=2, config=config, seed=2), None)
    scene = bop.BopDataset(out).scene("test", 0)
    for im_id in scene.im_ids:
        depth = scene.load_depth(im_id)
        assert depth.max() <= 65535 * 0.1 and (depth == 0).any()  # the far table is not measured
