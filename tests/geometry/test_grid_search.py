import numpy as np
import pytest

from ncf.geometry.camera import frustum_grid
from ncf.geometry.grid_search import coarse_to_fine, safe_levels, voxel_indices

K = np.array([[500.0, 0, 160], [0, 500.0, 120], [0, 0, 1]])
NEAR, FAR, STEP, DELTA = 400.0, 900.0, 10.0, 5.0


def clamped_sphere(centre, radius, clamp=DELTA):
    """A trained-like field: the SDF of a sphere clamped to ±clamp beyond which nothing is known
    (values there are 2·clamp with the right sign), inside everywhere."""

    def field(pts):
        d = np.linalg.norm(pts - centre, axis=1) - radius
        return np.where(np.abs(d) < clamp, d, np.sign(d) * 2 * clamp), np.ones(len(pts), bool)

    return field


def clamped_box(centre, half):
    def field(pts):
        q = np.abs(pts - centre) - half
        outside = np.linalg.norm(np.maximum(q, 0), axis=1)
        d = outside + np.minimum(q.max(axis=1), 0)
        return np.where(np.abs(d) < DELTA, d, np.sign(d) * 2 * DELTA), np.ones(len(pts), bool)

    return field


CASES = [  # (field, smallest half size of the object)
    (clamped_sphere(np.array([13.0, -7.0, 650.0]), 45.0), 45.0),
    (clamped_sphere(np.array([-40.0, 30.0, 520.0]), 25.0), 25.0),
    (clamped_box(np.array([5.0, 3.0, 700.0]), np.array([60.0, 30.0, 20.0])), 20.0),
]


@pytest.mark.parametrize("requested", [1, 2, 3])
@pytest.mark.parametrize("case", range(len(CASES)))
def test_coarse_to_fine_finds_the_dense_grids_correspondences_with_fewer_queries(case, requested):
    field, smallest_half = CASES[case]
    levels = safe_levels(STEP, smallest_half, requested)
    assert levels >= 1
    points = frustum_grid(K, 320, 240, NEAR, FAR, STEP)
    sdf, _ = field(points)
    dense = set(np.flatnonzero(np.abs(sdf) < DELTA))
    assert len(dense) > 100
    search = coarse_to_fine(points, STEP, np.array([0, 0, NEAR]), field, DELTA, levels, DELTA)
    s, _ = field(search.points)
    found = set(search.index[np.abs(s) < DELTA])
    assert found == dense
    assert search.evaluations * 5 <= len(points)
    np.testing.assert_array_equal(search.points, points[search.index])


def test_with_a_true_sdf_the_distance_bound_alone_is_exact():
    centre, radius = np.array([0.0, 10.0, 600.0]), 50.0

    def sphere(pts):
        return np.linalg.norm(pts - centre, axis=1) - radius, np.ones(len(pts), bool)

    points = frustum_grid(K, 320, 240, NEAR, FAR, STEP)
    dense = set(np.flatnonzero(np.abs(sphere(points)[0]) < DELTA))
    search = coarse_to_fine(points, STEP, np.array([0, 0, NEAR]), sphere, DELTA, 2)
    assert set(search.index[np.abs(sphere(search.points)[0]) < DELTA]) == dense
    assert search.evaluations * 5 <= len(points)


def test_zero_levels_is_the_dense_grid():
    points = frustum_grid(K, 320, 240, NEAR, FAR, STEP)
    search = coarse_to_fine(
        points, STEP, np.array([0, 0, NEAR]), clamped_sphere(np.zeros(3), 1), DELTA, 0
    )
    assert search.evaluations == len(points)
    np.testing.assert_array_equal(search.index, np.arange(len(points)))


def test_points_outside_the_image_are_always_refined():
    points = frustum_grid(K, 320, 240, NEAR, FAR, STEP)

    def nowhere(pts):  # far outside everywhere, but nothing is inside the image
        return np.full(len(pts), 50.0), np.zeros(len(pts), bool)

    search = coarse_to_fine(points, STEP, np.array([0, 0, NEAR]), nowhere, DELTA, 2)
    assert len(search.points) == len(points)


def test_voxel_indices_invert_the_grid_centres():
    index = np.array([[-3, 4, 0], [0, 0, 7], [12, -1, 2]])
    origin = np.array([0.0, 0.0, NEAR])
    centres = origin + STEP * (index + 0.5)
    np.testing.assert_array_equal(voxel_indices(centres, STEP, origin), index)


def test_safe_levels_keep_coarse_voxels_within_the_object():
    assert safe_levels(10.0, 45.0, 3) == 2
    assert safe_levels(10.0, 25.0, 3) == 1
    assert safe_levels(10.0, 2.5, 2) == 0  # a thin ruler: dense
    assert safe_levels(10.0, 500.0, 1) == 1


def test_a_coarse_voxel_larger_than_the_object_can_miss_it():
    """Why safe_levels exists: a 25 mm sphere between 40 mm voxel centres is not found."""
    field = CASES[1][0]
    points = frustum_grid(K, 320, 240, NEAR, FAR, STEP)
    search = coarse_to_fine(points, STEP, np.array([0, 0, NEAR]), field, DELTA, 2, DELTA)
    assert not np.any(np.abs(field(search.points)[0]) < DELTA)
