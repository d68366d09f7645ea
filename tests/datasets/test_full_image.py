import json

import cv2
import numpy as np
import pytest

from ncf.config import SampleConfig, preset
from ncf.datasets.full_image import NcfExamples, collate_fields
from ncf.errors import DataError
from ncf.geometry.camera import reference_homography
from ncf.geometry.mesh import coordinate_normalization
from ncf.geometry.reference import remap_to_reference

SMALL_SAMPLES = SampleConfig(
    near_surface=800, in_sphere=100, in_frustum=100, inside=200, outside=200
)


def test_reference_homography_keeps_pixel_centres():
    K = np.array([[500.0, 0.0, 100.0], [0.0, 500.0, 80.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(reference_homography(K, K), np.eye(3), atol=1e-12)
    ramp = np.tile(np.arange(200, dtype=np.float32), (160, 1))  # value = OpenCV column index
    K2 = K.copy()
    K2[:2] *= 2.0  # twice the resolution
    H = reference_homography(K, K2)
    out = cv2.warpPerspective(ramp, H, (400, 320), flags=cv2.INTER_LINEAR)
    c = np.arange(10, 390)
    # Our pixel c of the new image has its centre at c + 0.5 = 2 (u + 0.5) in the old one's
    # continuous coordinates, i.e. at OpenCV column (c + 0.5) / 2 − 0.5.
    np.testing.assert_allclose(out[100, c], (c + 0.5) / 2 - 0.5, atol=1e-3)


def test_remapped_images_agree_where_the_3d_points_project(toy_root):
    from ncf.bop import BopDataset
    from ncf.geometry import project

    cfg = preset("tiny")
    scene = BopDataset(toy_root).scene("test", 1)
    rgb, K = scene.load_rgb(0), scene.camera[0].K
    ref = remap_to_reference(rgb, K, cfg.camera)
    cam = cfg.camera
    K_ref = np.array([[cam.focal, 0, cam.width / 2], [0, cam.focal, cam.height / 2], [0, 0, 1.0]])
    pts = np.c_[np.random.default_rng(0).uniform(-60, 60, (400, 2)), np.full(400, 450.0)]
    a = np.floor(project(pts, K)).astype(int)
    b = np.floor(project(pts, K_ref)).astype(int)
    ok = (b[:, 0] > 1) & (b[:, 0] < cam.width - 2) & (b[:, 1] > 1) & (b[:, 1] < cam.height - 2)
    diff = np.abs(rgb[a[ok, 1], a[ok, 0]].astype(int) - ref[b[ok, 1], b[ok, 0]].astype(int))
    assert np.median(diff) < 25  # one reference pixel averages about two source pixels


def test_instances_and_their_targets(toy_root):
    ds = NcfExamples(toy_root, "test", 1, preset("tiny"), SMALL_SAMPLES, seed=3)
    assert len(ds) == 3
    item = ds[1]
    assert (
        item["image"].shape == (3, 120, 160)
        and -1.0 <= item["image"].min() <= item["image"].max() <= 1.0
    )
    example = ds.examples[1]
    gt = ds.dataset.scene("test", example.scene_id).gt[example.im_id][example.gt_id]
    np.testing.assert_allclose(
        item["coords_mm"] @ gt.cam_R_obj.T + gt.cam_t_obj, item["pts_cam"], atol=1e-3
    )
    assert (item["sdf"] < 0).sum() == 200
    again = ds[1]
    np.testing.assert_array_equal(again["pts_cam"], item["pts_cam"])  # reproducible per item
    ds.epoch = 1
    assert not np.array_equal(ds[1]["pts_cam"], item["pts_cam"])  # new samples each epoch
    batch = collate_fields([ds[0], ds[1]])
    assert batch.image.shape == (2, 3, 120, 160) and batch.sdf.shape == (2, 400)
    centre, half = coordinate_normalization(ds.obj.mesh.vertices)
    np.testing.assert_allclose(centre, 0.0, atol=1e-9)
    np.testing.assert_allclose(half, [30.0, 20.0, 15.0], atol=1e-9)


def test_bad_object_or_no_visible_instance(toy_copy):
    with pytest.raises(DataError, match='"7": unknown obj_id'):
        NcfExamples(toy_copy, "test", 7, preset("tiny"))
    info = toy_copy / "test" / "000001" / "scene_gt_info.json"
    content = json.loads(info.read_text())
    for entries in content.values():
        for e in entries:
            e["visib_fract"] = 0.0
    info.write_text(json.dumps(content))
    with pytest.raises(DataError, match="no visible instance of obj_id 1"):
        NcfExamples(toy_copy, "test", 1, preset("tiny"))


def test_items_do_not_reread_the_scene_files(toy_copy, monkeypatch):
    """A scene's JSON files hold every image's cameras and GT: the dataset reads them once
    when it is built, not per item (that cost more than the rest of a training step)."""
    import shutil

    from ncf.bop import BopDataset
    from ncf.datasets.pixels import PixelExamples

    shutil.copytree(toy_copy / "test" / "000001", toy_copy / "test" / "000002")
    ds = NcfExamples(toy_copy, "test", 1, preset("tiny"), SMALL_SAMPLES, seed=3)
    pixels = PixelExamples(toy_copy, "test", 1, preset("tiny"), SMALL_SAMPLES, seed=3)
    before = ds[1]
    for scene in ("000001", "000002"):
        for name in ("scene_gt.json", "scene_camera.json", "scene_gt_info.json"):
            (toy_copy / "test" / scene / name).unlink()

    def no_scene(*args):
        raise AssertionError("a scene was read for an item")

    monkeypatch.setattr(BopDataset, "scene", no_scene)
    assert len(ds) == 6
    for i in (0, 3, 1, 4):  # alternating between the two scenes
        ds[i], pixels[i]
    np.testing.assert_array_equal(ds[1]["pts_cam"], before["pts_cam"])


@pytest.mark.parametrize("method", ["bl-full", "ncf"])
def test_camera_roll_turns_the_image_and_the_pose_together(toy_root, method):
    """The GT silhouette rendered at the rolled pose covers the mask file warped like the
    image; the 3D targets are the rolled pose's."""
    from ncf.bop.images import read_mask
    from ncf.config import TrainConfig
    from ncf.geometry.reference import reference_K
    from ncf.methods.registry import method_of
    from ncf.render.raycast import raycast

    cfg = preset("tiny")
    train = TrainConfig(str(toy_root), "test", (1,), "", samples=SMALL_SAMPLES, roll_deg=180.0)
    data = method_of(method, cfg).dataset(train, "test", cfg, True, 3)
    data.augment_images = False
    cam = cfg.camera
    angles = []
    for index in range(len(data)):
        view = data.view(index)
        example = view.example
        angles.append(np.degrees(np.arctan2(view.roll[1, 0], view.roll[0, 0])))
        np.testing.assert_allclose(view.gt.cam_R_obj, view.roll @ example.gt.cam_R_obj)
        H = reference_homography(example.K, reference_K(cfg.camera), view.roll)
        size = (cam.width, cam.height)
        mask = read_mask(example.mask).astype(np.uint8)
        mask = cv2.warpPerspective(mask, H, size, flags=cv2.INTER_NEAREST) > 0
        hits = raycast([data.obj.mesh], [(view.gt.cam_R_obj, view.gt.cam_t_obj)],
                       reference_K(cfg.camera), cam.width, cam.height)  # fmt: skip
        silhouette = hits.depth > 0
        assert (mask & silhouette).sum() / (mask | silhouette).sum() > 0.85
        item = data[index]
        if method == "ncf":
            np.testing.assert_allclose(
                item["coords_mm"] @ view.gt.cam_R_obj.T + view.gt.cam_t_obj,
                item["pts_cam"],
                atol=1e-3,
            )
    assert np.ptp(angles) > 30  # the rolls differ
