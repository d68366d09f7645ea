import numpy as np
import open3d as o3d
import pytest

from ncf.config import SampleConfig
from ncf.datasets.queries import PosedModel, sample_queries
from ncf.geometry.mesh import Mesh

K = np.array([[572.0, 0.0, 320.0], [0.0, 572.0, 240.0], [0.0, 0.0, 1.0]])
CENTRE = np.array([10.0, -5.0, 600.0])
R = 50.0


@pytest.fixture(scope="module")
def sphere():
    s = o3d.geometry.TriangleMesh.create_sphere(radius=R, resolution=100)
    return PosedModel(Mesh(np.asarray(s.vertices), np.asarray(s.triangles)), np.eye(3), CENTRE)


def exact_ray_sdf(pts):
    """Distance along the ray from the camera centre through x to the nearest sphere crossing."""
    u = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    b = (u * (pts - CENTRE)).sum(1)
    c = ((pts - CENTRE) ** 2).sum(1) - R * R
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    dist = np.where(disc >= 0, np.minimum(np.abs(-b - root), np.abs(-b + root)), np.inf)
    return np.where(c < 0, -dist, dist)


def test_3d_and_ray_sdf_are_exact_on_a_sphere_and_agree_in_sign(sphere):
    pts = CENTRE + np.random.default_rng(0).normal(size=(3000, 3)) * 40.0
    sdf3 = sphere.sdf_3d(pts)
    np.testing.assert_allclose(sdf3, np.linalg.norm(pts - CENTRE, axis=1) - R, atol=0.05)
    ray = sphere.sdf_ray(pts)
    exact = exact_ray_sdf(pts)
    np.testing.assert_array_equal(np.isfinite(ray), np.isfinite(exact))
    hit = np.isfinite(exact)
    # The mesh is a polyhedron: rays that graze it differ most; 0.2 mm at 100 segments.
    np.testing.assert_allclose(ray[hit], exact[hit], atol=0.2)
    assert (np.sign(ray) == np.sign(sdf3)).all()
    assert (np.abs(ray[hit]) >= np.abs(sdf3[hit]) - 0.05).all()  # along a ray is never shorter


def test_query_samples_have_the_configured_counts_and_exact_targets(sphere):
    cfg = SampleConfig(near_surface=2000, in_sphere=300, in_frustum=300, inside=500, outside=700)
    q = sample_queries(sphere, R, K, 640, 480, cfg, np.random.default_rng(1))
    assert q.pts_cam.shape == (1200, 3) and (q.sdf < 0).sum() == 500
    np.testing.assert_allclose(q.coords_obj, q.pts_cam - CENTRE)  # R = I: ȳ = x − t
    near = np.abs(q.sdf) < 5.0
    assert near.mean() > 0.3  # most samples are near the surface, as the paper's 12.5k of 14.5k
    rotated = PosedModel(sphere.mesh, np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]), CENTRE)
    q = sample_queries(rotated, R, K, 640, 480, cfg, np.random.default_rng(1))
    np.testing.assert_allclose(q.coords_obj @ rotated.R.T + CENTRE, q.pts_cam, atol=1e-9)


def test_points_along_rays_lie_on_rays_through_the_object_within_reach(sphere):
    from ncf.datasets.zoom import along_rays

    reach = 120.0
    pts = along_rays(sphere, 4000, reach, np.random.default_rng(3))
    assert pts.shape == (4000, 3)
    sdf = exact_ray_sdf(pts)
    assert np.isfinite(sdf).all()  # every ray crosses the sphere
    assert np.abs(sdf).max() <= reach + 1e-6
    depth = np.linalg.norm(pts - CENTRE, axis=1)
    in_front = np.linalg.norm(pts, axis=1) < np.linalg.norm(CENTRE) - R
    behind = np.linalg.norm(pts, axis=1) > np.linalg.norm(CENTRE) + R
    # Uniform offsets of ±120 mm about a crossing of a 50 mm sphere: both sides are covered,
    # and most points are away from the surface (what the other candidates rarely give).
    assert in_front.mean() > 0.15 and behind.mean() > 0.15
    assert (np.abs(sdf) > 20.0).mean() > 0.6
    assert depth.max() < R + reach + 1e-6
    assert along_rays(sphere, 0, reach, np.random.default_rng(3)).shape == (0, 3)
