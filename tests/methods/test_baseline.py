import numpy as np
import pytest
import torch

from ncf.bop import BopDataset
from ncf.config import SampleConfig, preset
from ncf.datasets.pixels import PixelExamples, collate_pixels
from ncf.geometry.camera import project
from ncf.methods.baseline import BaselineEstimator
from ncf.methods.registry import load_estimator
from ncf.models.baseline import Baseline, baseline_loss
from ncf.models.losses import SymmetricTargets

SAMPLES = SampleConfig(mask_pixels=200, other_pixels=200)


def test_pixel_targets_are_the_visible_or_full_surface(toy_root):
    cfg = preset("tiny")
    full = PixelExamples(toy_root, "test", 1, cfg, SAMPLES, False, 0, mask="full")
    visib = PixelExamples(toy_root, "test", 1, cfg, SAMPLES, False, 0, mask="visib")
    a, b = full[0], visib[0]
    # Pixels in the mask carry object coordinates on the model's surface (the box 60×40×30).
    inside = a["mask"] > 0
    coords = a["coords_mm"][inside]
    assert np.abs(coords).max(0) == pytest.approx([30, 20, 15], abs=0.6)
    on_face = np.isclose(np.abs(coords), [30, 20, 15], atol=0.05).any(axis=1)
    assert on_face.mean() > 0.99
    # Re-projecting y with the GT pose lands on the pixel it was sampled at.
    e = full.examples[0]
    gt = BopDataset(toy_root).scene("test", e.scene_id).gt[e.im_id][e.gt_id]
    from ncf.geometry.reference import reference_K

    uv = project(coords @ gt.cam_R_obj.T + gt.cam_t_obj, reference_K(cfg.camera))
    np.testing.assert_allclose(uv, a["uv"][inside], atol=1e-3)
    # The visible mask is a subset of the full one: fewer (or as many) distinct mask pixels.
    count = lambda item: len({tuple(p) for p in item["uv"][item["mask"] > 0]})  # noqa: E731
    assert count(b) <= count(a)


def test_the_mask_choice_is_honoured(toy_root):
    """On an occluded instance the visible and the full mask differ, and each dataset uses its
    own: every BL-visib mask pixel is in the full mask, not every BL-full one is visible."""
    cfg = preset("tiny")
    big = SampleConfig(mask_pixels=4000, other_pixels=100)
    ds_full = PixelExamples(toy_root, "test", 1, cfg, big, False, 0, mask="full")
    ds_vis = PixelExamples(toy_root, "test", 1, cfg, big, False, 0, mask="visib")
    differs = 0
    for i in range(len(ds_full)):
        full = {tuple(p) for p in ds_full[i]["uv"][ds_full[i]["mask"] > 0]}
        vis = {tuple(p) for p in ds_vis[i]["uv"][ds_vis[i]["mask"] > 0]}
        assert len(vis - full) <= 0.02 * len(vis) + 2  # visible ⊂ full (up to sampling)
        differs += len(full - vis) > 0.05 * len(full)
    assert differs >= 1  # the toy scenes have occlusion


def test_baseline_overfits_one_batch(toy_root):
    torch.manual_seed(0)
    cfg = preset("tiny")
    data = PixelExamples(toy_root, "test", 1, cfg, SAMPLES, False, 0, mask="visib")
    batch = collate_pixels([data[0], data[1]])
    model = Baseline(cfg)
    half = torch.tensor([30.0, 20.0, 15.0])
    gt = batch.coords_mm / half
    targets = SymmetricTargets.of_transforms(gt, torch.eye(3)[None], torch.zeros(1, 3))
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)

    def errors():
        with torch.no_grad():
            out = model(batch.image, batch.uv)[-1]
        inside = batch.mask > 0
        coord = ((out.coords - gt).norm(dim=-1)[inside]).mean().item()
        wrong = ((out.probability() > 0.5) != inside).float().mean().item()
        return coord, wrong

    start = errors()
    for _ in range(300):
        optimizer.zero_grad()
        baseline_loss(model(batch.image, batch.uv), batch.mask, targets, cfg.loss).total.backward()
        optimizer.step()
    coord, wrong = errors()
    assert coord < start[0] / 5
    assert wrong < 0.05


def test_baseline_estimator_is_loaded_for_a_baseline_run(tiny_baseline_run, toy_root):
    est = load_estimator(tiny_baseline_run)
    assert isinstance(est, BaselineEstimator)
    scene = BopDataset(toy_root).scene("test", 1)
    im_id = scene.im_ids[0]
    (result,) = est.estimate(scene.load_rgb(im_id), scene.camera[im_id].K, 1,
                             return_correspondences=True)  # fmt: skip
    assert result.num_queries == 160 * 120
    if result.has_pose:
        np.testing.assert_allclose(result.cam_R_obj @ result.cam_R_obj.T, np.eye(3), atol=1e-6)
    corr = result.correspondences
    assert corr.pts_cam is None and corr.uv.shape == (result.num_correspondences, 2)


def test_baseline_with_planted_outputs_finds_the_exact_pose(tiny_baseline_run, toy_root):
    """q and y planted from the GT pose: the pixels → input image mapping and PnP are exact."""
    from ncf.geometry.camera import unproject
    from ncf.geometry.reference import reference_K
    from ncf.render.raycast import raycast

    est = load_estimator(tiny_baseline_run)
    scene = BopDataset(toy_root).scene("test", 1)
    im_id = scene.im_ids[0]
    gt = scene.gt[im_id][0]
    mesh = BopDataset(toy_root).load_model(gt.obj_id)
    K_ref = reference_K(est.cfg.camera)

    centre, half = est.normalization(gt.obj_id)

    def pixels(maps, size, obj):
        from ncf.geometry.camera import pixel_centers

        uv = pixel_centers(120, 160).reshape(-1, 2)
        depth = raycast([mesh], [(gt.cam_R_obj, gt.cam_t_obj)], K_ref, 160, 120).depth.ravel()
        pts = unproject(uv, np.where(depth > 0, depth, 1.0), K_ref)
        coords = ((pts - gt.cam_t_obj) @ gt.cam_R_obj - centre) / half
        return uv, coords, (depth > 0).astype(np.float32)

    est.pixels = pixels
    (result,) = est.estimate(scene.load_rgb(im_id), scene.camera[im_id].K, gt.obj_id)
    assert result.has_pose
    np.testing.assert_allclose(result.cam_R_obj, gt.cam_R_obj, atol=1e-3)
    np.testing.assert_allclose(result.cam_t_obj, gt.cam_t_obj, atol=0.5)
