import numpy as np
import pytest

from ncf.eval import metrics
from ncf.geometry import random_rotation, symmetry_transforms
from ncf.geometry.camera import depth_to_distance
from ncf.render.raycast import raycast
from ncf.synth.objects import builtin_objects

K = np.array([[572.4, 0.0, 325.3], [0.0, 573.6, 242.0], [0.0, 0.0, 1.0]])
NO_SYM = (np.eye(3)[None], np.zeros((1, 3)))


@pytest.fixture(scope="module")
def box():
    return builtin_objects()[2]


def pose(seed=0):
    return random_rotation(np.random.default_rng(seed)), np.array([30.0, -20.0, 700.0])


def test_identical_poses_give_zero_errors(box):
    R, t = pose()
    pts = box.mesh.vertices
    assert metrics.mssd(R, t, R, t, pts, NO_SYM) == pytest.approx(0.0, abs=1e-9)
    assert metrics.mspd(R, t, R, t, K, pts, NO_SYM) == pytest.approx(0.0, abs=1e-9)
    assert metrics.add(R, t, R, t, pts) == 0.0 and metrics.adi(R, t, R, t, pts) == 0.0
    assert metrics.re(R, R) == pytest.approx(0.0, abs=1e-6) and metrics.te(t, t) == 0.0


def test_a_translation_offset_d_gives_mssd_and_add_d(box):
    R, t = pose(1)
    offset = np.array([3.0, -4.0, 12.0])  # |offset| = 13
    pts = box.mesh.vertices
    assert metrics.mssd(R, t + offset, R, t, pts, NO_SYM) == pytest.approx(13.0)
    assert metrics.add(R, t + offset, R, t, pts) == pytest.approx(13.0)
    assert metrics.te(t + offset, t) == pytest.approx(13.0)


def test_a_symmetric_pose_has_zero_mssd_and_mspd_but_not_add(box):
    R, t = pose(2)
    syms = symmetry_transforms(box.info)
    R_flip, t_flip = syms[0][1], syms[1][1]  # 180° about x
    R_e, t_e = R @ R_flip, R @ t_flip + t
    pts = box.mesh.vertices
    assert metrics.mssd(R_e, t_e, R, t, pts, syms) == pytest.approx(0.0, abs=1e-9)
    assert metrics.mspd(R_e, t_e, R, t, K, pts, syms) == pytest.approx(0.0, abs=1e-9)
    assert metrics.mssd(R_e, t_e, R, t, pts, NO_SYM) > 50.0
    assert metrics.add(R_e, t_e, R, t, pts) > 10.0
    assert metrics.adi(R_e, t_e, R, t, pts) < 1.0  # indistinguishable views
    assert metrics.re(R_e, R) == pytest.approx(180.0)


def test_mspd_matches_a_direct_projection(box):
    R, t = pose(3)
    R_e = random_rotation(np.random.default_rng(4)) @ R
    pts = box.mesh.vertices

    def proj(R, t):
        p = pts @ R.T + t
        return (p @ K.T)[:, :2] / p[:, 2:3]

    expected = np.linalg.norm(proj(R_e, t) - proj(R, t), axis=1).max()
    assert metrics.mspd(R_e, t, R, t, K, pts, NO_SYM) == pytest.approx(expected, rel=1e-12)


def test_vsd_is_zero_for_the_gt_pose_and_one_far_away(box):
    R, t = pose(5)
    depth = raycast([box.mesh], [(R, t)], K, 640, 480).depth
    dist = depth_to_distance(depth, K)
    renderer = metrics.DepthRenderer(640, 480)
    taus = [0.05, 0.2, 0.5]
    d = box.info.diameter
    assert metrics.vsd(R, t, R, t, dist, K, 15.0, taus, d, box.mesh, renderer) == [0.0, 0.0, 0.0]
    far = t + np.array([250.0, 0.0, 0.0])  # no overlap of the silhouettes
    assert metrics.vsd(R, far, R, t, dist, K, 15.0, taus, d, box.mesh, renderer) == [1.0] * 3


def test_vsd_with_missing_depth_compares_the_two_renders_only(box):
    """Missing test depth counts as visible: an occluder that left no depth changes nothing."""
    R, t = pose(6)
    shifted = t + np.array([4.0, 0.0, 0.0])
    renderer = metrics.DepthRenderer(640, 480)
    d = box.info.diameter
    empty = np.zeros((480, 640))
    no_depth = metrics.vsd(R, shifted, R, t, empty, K, 15.0, [0.05], d, box.mesh, renderer)
    # The same by hand: union and intersection of the two silhouettes, distances compared.
    gt = raycast([box.mesh], [(R, t)], K, 640, 480).depth
    est = raycast([box.mesh], [(R, shifted)], K, 640, 480).depth
    dg, de = depth_to_distance(gt, K), depth_to_distance(est, K)
    union, inter = (dg > 0) | (de > 0), (dg > 0) & (de > 0)
    wrong = (np.abs(dg - de)[inter] / d >= 0.05).sum() + union.sum() - inter.sum()
    assert no_depth == [pytest.approx(wrong / union.sum())]
    assert 0.0 < no_depth[0] < 1.0
