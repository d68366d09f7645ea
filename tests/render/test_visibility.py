import numpy as np
import pytest

from ncf.geometry.mesh import Mesh
from ncf.render.raycast import raycast
from ncf.render.visibility import bbox_xywh, instance_visibility, visible_mask

K = np.array([[200.0, 0, 50.0], [0, 200.0, 40.0], [0, 0, 1]])
SQUARE = Mesh(  # a 40 mm square facing the camera, at z = 0 in its frame
    vertices=np.array([[-20.0, -20, 0], [20.0, -20, 0], [20.0, 20, 0], [-20.0, 20, 0]]),
    faces=np.array([[0, 1, 2], [0, 2, 3]]),
)


def test_visible_mask_follows_the_bop19_rule():
    test = np.array([[1000.0, 1000.0, 0.0, 1000.0]])
    model = np.array([[1010.0, 1020.0, 1500.0, 0.0]])
    # within δ: visible; behind by 20 > δ = 15: hidden; missing test depth: visible; no model: no
    assert visible_mask(test, model, 15.0).tolist() == [[True, False, True, False]]


def test_raycast_depth_is_camera_z_through_pixel_centres():
    cast = raycast([SQUARE], [(np.eye(3), np.array([0.0, 0.0, 400.0]))], K, 100, 80)
    hit = cast.depth > 0
    assert np.allclose(cast.depth[hit], 400.0)
    # The square spans ±20 mm at 400 mm: u ∈ [50 − 10, 50 + 10) → 20 pixel centres per row.
    assert hit.sum() == 20 * 20
    assert bbox_xywh(hit) == (40, 30, 19, 19)  # BOP's boxes are max − min, not max − min + 1
    assert (cast.instance[hit] == 0).all() and (cast.instance[~hit] == -1).all()
    np.testing.assert_allclose(np.abs(cast.normals[hit][:, 2]), 1.0, atol=1e-6)


def test_instance_visibility_counts_truncation_and_occlusion():
    # The square covers u ∈ [85, 105), v ∈ [30, 50): its right quarter leaves the 100 px image.
    pose = (np.eye(3), np.array([90.0, 0.0, 400.0]))
    empty_depth = np.zeros((80, 100), np.float32)
    vis = instance_visibility(SQUARE, pose, K, 100, 80, empty_depth)
    assert vis.info.px_count_all == 400  # the whole silhouette, counted on the 3× canvas
    assert vis.mask.sum() == vis.info.px_count_visib == 15 * 20  # missing depth counts visible
    assert vis.info.visib_fract == pytest.approx(0.75)
    assert vis.info.px_count_valid == 0
    assert vis.info.bbox_obj == (85, 30, 19, 19)  # not clipped to the image
    occluder = empty_depth.copy()
    occluder[:, :92] = 300.0  # a wall in front covers the left part of the square
    vis = instance_visibility(SQUARE, pose, K, 100, 80, occluder)
    assert vis.info.px_count_visib == (100 - 92) * 20
    assert vis.info.px_count_valid == (92 - 85) * 20
    assert vis.info.bbox_visib == (92, 30, 7, 19)
    hidden = instance_visibility(SQUARE, pose, K, 100, 80, np.full((80, 100), 100.0, np.float32))
    assert hidden.info.bbox_obj == (-1, -1, -1, -1) and hidden.info.visib_fract == 0.0
