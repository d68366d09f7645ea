import numpy as np

from ncf.synth.objects import builtin_objects
from ncf.viz.overlay import ESTIMATE_COLOUR, GT_COLOUR, coordinate_colours, pose_overlay
from ncf.viz.reconstruction import predicted_mesh, render_views

K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])


def sphere_field(centre, radius):
    def field(pts):
        d = np.linalg.norm(pts - centre, axis=1) - radius
        return d.astype(np.float32), pts - centre, np.ones(len(pts), bool)

    return field


def test_marching_cubes_recovers_a_sphere_with_coordinate_colours():
    centre, radius = np.array([10.0, -5.0, 500.0]), 30.0
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(500, 3))
    on_surface = centre + radius * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    lo, size = np.full(3, -radius), np.full(3, 2 * radius)
    mesh = predicted_mesh(sphere_field(centre, radius), on_surface, lo, size, step=2.0)
    distances = np.linalg.norm(mesh.vertices - centre, axis=1)
    assert np.abs(distances - radius).max() < 0.5
    # Colours are the object coordinates scaled by the box: the +x pole is red-most.
    expected = coordinate_colours(mesh.vertices - centre, lo, size)
    np.testing.assert_array_equal(mesh.colors, expected)
    # Faces point outwards: the mean normal·(v − centre) is positive.
    a, b, c = (mesh.vertices[mesh.faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    assert (np.einsum("ij,ij->i", normals, a - centre) > 0).mean() > 0.99
    camera, novel = render_views(mesh, K, 320, 240)
    assert camera.shape == novel.shape == (240, 320, 3)
    assert (camera != 255).any(axis=2).sum() > 1000  # the sphere covers ~π·18² px


def test_no_surface_no_mesh():
    def empty(pts):
        return np.full(len(pts), 40.0, np.float32), pts, np.ones(len(pts), bool)

    assert predicted_mesh(empty, np.array([[0.0, 0, 500]]), np.zeros(3), np.ones(3)) is None
    assert predicted_mesh(empty, np.zeros((0, 3)), np.zeros(3), np.ones(3)) is None


def test_pose_overlay_draws_both_contours_where_the_object_is():
    mesh = builtin_objects()[2].mesh  # the box
    rgb = np.full((240, 320, 3), 128, np.uint8)
    R, t = np.eye(3), np.array([0.0, 0.0, 500.0])
    shifted = np.array([150.0, 0.0, 500.0])
    out = pose_overlay(rgb, mesh, K, (R, shifted), (R, t))
    green = np.all(out == GT_COLOUR, axis=2)
    red = np.all(out == ESTIMATE_COLOUR, axis=2)
    assert green.any() and red.any()
    # The estimate is 150 mm to the right at 500 mm: 90 px in the image (no overlap).
    shift = np.nonzero(red)[1].mean() - np.nonzero(green)[1].mean()
    assert abs(shift - 90) < 3
