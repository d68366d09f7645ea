import numpy as np
import pytest

from ncf.geometry.camera import project
from ncf.geometry.pnp import pnp_ransac, reprojection_errors
from ncf.geometry.transforms import random_rotation, rotation_angle_deg

K = np.array([[572.4, 0, 325.3], [0, 573.6, 242.0], [0, 0, 1]])


def scene(rng, n=400, outlier_ratio=0.5, noise_px=0.5):
    R = random_rotation(rng)
    t = np.array([rng.uniform(-80, 80), rng.uniform(-60, 60), rng.uniform(500, 1000)])
    pts = rng.uniform(-40, 40, (n, 3))
    uv = project(pts @ R.T + t, K) + rng.normal(0, noise_px, (n, 2))
    bad = rng.random(n) < outlier_ratio
    uv[bad] = rng.uniform([0, 0], [640, 480], (bad.sum(), 2))
    return R, t, pts, uv, bad


@pytest.mark.parametrize("seed", range(5))
def test_pnp_ransac_recovers_the_pose_among_outliers(seed):
    rng = np.random.default_rng(seed)
    R, t, pts, uv, bad = scene(rng)
    result = pnp_ransac(pts, uv, K, iterations=200, threshold_px=4.0, seed=seed)
    assert result.has_pose
    assert rotation_angle_deg(result.R, R) < 0.5
    assert np.linalg.norm(result.t - t) < 5.0
    # The inliers are the correspondences that were not corrupted (outliers land within 4 px
    # of the right place only by chance).
    assert (result.inliers & ~bad).sum() >= 0.98 * (~bad).sum()
    assert (result.inliers & bad).sum() <= 0.02 * bad.sum() + 2


def test_exact_correspondences_give_the_exact_pose():
    rng = np.random.default_rng(7)
    R, t, pts, uv, _ = scene(rng, outlier_ratio=0.0, noise_px=0.0)
    result = pnp_ransac(pts, uv, K)
    np.testing.assert_allclose(result.R, R, atol=1e-6)
    np.testing.assert_allclose(result.t, t, atol=1e-3)
    assert result.num_inliers == len(pts)
    assert reprojection_errors(result.R, result.t, pts, uv, K).max() < 1e-3


def test_too_few_correspondences_is_no_pose():
    result = pnp_ransac(np.zeros((5, 3)), np.zeros((5, 2)), K)
    assert not result.has_pose and result.num_inliers == 0 and result.inliers.shape == (5,)


def test_same_seed_same_result():
    rng = np.random.default_rng(3)
    _, _, pts, uv, _ = scene(rng, outlier_ratio=0.7)
    a, b = (pnp_ransac(pts, uv, K, seed=11) for _ in range(2))
    np.testing.assert_array_equal(a.R, b.R)
