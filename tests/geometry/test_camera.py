import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from ncf.geometry import (
    crop_resize_K,
    depth_to_distance,
    frustum_grid,
    pixel_centers,
    project,
    unproject,
)

K_LM = np.array([[572.4114, 0.0, 325.2611], [0.0, 573.57043, 242.04899], [0.0, 0.0, 1.0]])


@given(
    u=st.floats(-100, 740),
    v=st.floats(-100, 580),
    z=st.floats(10.0, 5000.0),
    f=st.floats(100.0, 2000.0),
)
def test_project_after_unproject_is_identity(u, v, z, f):
    K = np.array([[f, 0.0, 320.0], [0.0, 1.1 * f, 240.0], [0.0, 0.0, 1.0]])
    uv = np.array([[u, v]])
    pts = unproject(uv, np.array([z]), K)
    assert pts[0, 2] == pytest.approx(z)
    np.testing.assert_allclose(project(pts, K), uv, atol=1e-7 * max(1.0, abs(u), abs(v)))


def test_project_unproject_torch_batched():
    K = torch.as_tensor(K_LM)[None].repeat(2, 1, 1)
    pts = torch.tensor([[[10.0, -20.0, 800.0], [0.0, 0.0, 500.0]]], dtype=torch.float64).repeat(
        2, 1, 1
    )
    uv = project(pts, K)
    torch.testing.assert_close(unproject(uv, pts[..., 2], K), pts)
    torch.testing.assert_close(uv[0, 1], torch.tensor([325.2611, 242.04899], dtype=torch.float64))


def test_pixel_centres_follow_the_half_pixel_convention():
    c = pixel_centers(2, 3)
    assert c.shape == (2, 3, 2)
    np.testing.assert_array_equal(c[0, 0], [0.5, 0.5])
    np.testing.assert_array_equal(c[1, 2], [2.5, 1.5])


def test_crop_resize_K_moves_points_with_the_image():
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-200, 200, (50, 2)), rng.uniform(500, 1500, 50)]
    x0, y0, s = 100.0, 60.0, 0.5
    K2 = crop_resize_K(K_LM, (x0, y0), s)
    np.testing.assert_allclose(project(pts, K2), (project(pts, K_LM) - [x0, y0]) * s, atol=1e-9)
    # The centre of the crop's first pixel is the centre of a 2×2 block of original pixels.
    corner_block_centre = np.array([x0 + 1.0, y0 + 1.0])
    np.testing.assert_allclose((corner_block_centre - [x0, y0]) * s, [0.5, 0.5])
    K3 = crop_resize_K(K_LM, scale=(2.0, 3.0))
    np.testing.assert_allclose(np.diag(K3), [2 * K_LM[0, 0], 3 * K_LM[1, 1], 1.0])


def test_frustum_grid_fills_the_frustum_at_the_voxel_density():
    near, far, step = 600.0, 1000.0, 10.0
    pts = frustum_grid(K_LM, 640, 480, near, far, step)
    uv = project(pts.astype(np.float64), K_LM)
    assert ((uv[:, 0] >= 0) & (uv[:, 0] < 640) & (uv[:, 1] >= 0) & (uv[:, 1] < 480)).all()
    assert pts[:, 2].min() >= near and pts[:, 2].max() <= far
    # Voxel centres: x, y at (k + 0.5)·step, z at near + (k + 0.5)·step.
    np.testing.assert_allclose(np.mod(pts[:, :2] / step - 0.5, 1.0), 0.0, atol=1e-4)
    np.testing.assert_allclose(np.mod((pts[:, 2] - near) / step - 0.5, 1.0), 0.0, atol=1e-4)
    volume = 640 * 480 / (K_LM[0, 0] * K_LM[1, 1]) * (far**3 - near**3) / 3.0
    assert len(pts) == pytest.approx(volume / step**3, rel=0.02)


def test_frustum_grid_rejects_bad_ranges():
    with pytest.raises(ValueError):
        frustum_grid(K_LM, 640, 480, 1000.0, 600.0)


def test_depth_to_distance_matches_the_bop_formula():
    depth = np.zeros((4, 5), np.float32)
    depth[2, 3] = 1000.0
    dist = depth_to_distance(depth, K_LM)
    x = (3 - K_LM[0, 2]) / K_LM[0, 0]
    y = (2 - K_LM[1, 2]) / K_LM[1, 1]
    assert dist[2, 3] == pytest.approx(1000.0 * np.sqrt(1 + x * x + y * y))
    assert dist[0, 0] == 0.0


def test_reference_homography_of_a_turned_camera_moves_pixels_with_the_points():
    from scipy.spatial.transform import Rotation

    from ncf.geometry.camera import reference_homography

    rng = np.random.default_rng(4)
    K_src = np.array([[600.0, 0, 310.0], [0, 590.0, 250.0], [0, 0, 1]])
    K_ref = np.array([[286.2, 0, 160.0], [0, 286.2, 120.0], [0, 0, 1]])
    R = Rotation.from_rotvec([0.05, -0.08, 2.5]).as_matrix()
    pts = np.c_[rng.uniform(-100, 100, (50, 2)), rng.uniform(300, 900, 50)]
    H = reference_homography(K_src, K_ref, R)
    src = np.c_[project(pts, K_src) - 0.5, np.ones(50)]  # OpenCV's pixel coordinates
    mapped = src @ H.T
    np.testing.assert_allclose(mapped[:, :2] / mapped[:, 2:] + 0.5, project(pts @ R.T, K_ref),
                               atol=1e-9)  # fmt: skip
