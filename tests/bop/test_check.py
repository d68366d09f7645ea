import json

import numpy as np

from ncf.bop import images
from ncf.bop.check import check_dataset


def test_toy_dataset_passes_with_counts(toy_root):
    report = check_dataset(toy_root)
    assert report.ok, report.problems
    assert report.obj_ids == [1, 2]
    (split,) = report.splits
    assert (split.scenes, split.images, split.instances) == (1, 3, 6)
    assert split.images_with_depth == 3 and split.instances_with_mask == 6
    assert split.visib_hist.sum() == 6


def test_lmo_passes_and_counts_absent_parts(lmo_root):
    report = check_dataset(lmo_root, split="test")
    assert report.ok, report.problems
    (split,) = report.splits
    assert (split.images, split.instances, split.images_with_depth) == (40, 299, 1)
    assert split.instances_with_mask == 0
    assert split.visib_hist.sum() == 299 and split.visib_hist[0] == 6


def edit_json(path, fn):
    content = json.loads(path.read_text())
    fn(content)
    path.write_text(json.dumps(content))


def test_every_problem_is_one_line_naming_file_and_field(toy_copy):
    scene = toy_copy / "test" / "000001"
    edit_json(scene / "scene_gt.json", lambda c: c["1"][0].update(obj_id=7))
    edit_json(scene / "scene_gt_info.json", lambda c: c["2"].pop())
    edit_json(toy_copy / "models" / "models_info.json", lambda c: c["1"].update(diameter=10.0))
    images.write_depth(scene / "depth" / "000000.png", np.zeros((10, 10)), 0.1)
    images.write_rgb(scene / "rgb" / "000002.png", np.zeros((240, 300, 3), np.uint8))
    edit_json(toy_copy / "test_targets_bop19.json", lambda c: c[0].update(im_id=99))
    report = check_dataset(toy_copy)
    problems = "\n".join(report.problems)
    assert 'scene_gt.json: "1"[0].obj_id: 7 is not in models_info' in problems
    assert 'scene_gt_info.json: "2": 1 entries, scene_gt.json has 2 instances' in problems
    assert 'models_info.json: "1".diameter: 10 mm' in problems
    assert "depth/000000.png: size: 10×10, camera says 320×240" in problems
    assert "rgb/000002.png: size: 300×240, camera says 320×240" in problems
    assert "test_targets_bop19.json: [0]: scene 1 image 99 is not in any test split" in problems
    assert len(report.problems) == 6


def test_a_broken_json_file_is_reported_and_the_rest_still_checked(toy_copy):
    (toy_copy / "test" / "000001" / "scene_camera.json").write_text("{")
    (toy_copy / "models" / "obj_000001.ply").unlink()
    report = check_dataset(toy_copy)
    assert any("scene_camera.json: malformed JSON" in p for p in report.problems)
    assert any("obj_000001.ply: model file not found" in p for p in report.problems)


def test_every_image_is_checked_against_its_role(toy_copy):
    """Size alone is not enough: an rgb image that is gray, a depth map of 8 bits, a mask of
    three channels are each one line naming the file."""
    from PIL import Image

    scene = toy_copy / "test" / "000001"
    rgb = next((scene / "rgb").iterdir())
    Image.new("L", (320, 240)).save(rgb)
    depth = scene / "depth" / "000001.png"
    Image.new("L", (320, 240)).save(depth)
    mask = scene / "mask" / "000002_000000.png"
    Image.new("RGB", (320, 240)).save(mask)
    report = check_dataset(toy_copy)
    problems = "\n".join(report.problems)
    assert f"{rgb}: format: L image, a rgb image must be 8-bit RGB" in problems
    assert f"{depth}: format: L image, a depth image must be 16-bit single-channel" in problems
    assert f"{mask}: format: RGB image, a mask image must be 8-bit single-channel" in problems
    assert len(report.problems) == 3
