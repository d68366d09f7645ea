import numpy as np

from ncf.geometry.rays import ray_cells, ray_median_band


def on_ray(direction_xy, depths) -> np.ndarray:
    """(N, 3) points at the given depths (mm) on the camera ray through (x/z, y/z)."""
    depths = np.asarray(depths, np.float64)
    return np.c_[direction_xy[0] * depths, direction_xy[1] * depths, depths]


def test_points_share_a_cell_exactly_when_they_share_a_ray():
    depths = [380.0, 400.0, 450.0]
    a, b = on_ray((0.0021, -0.0013), depths), on_ray((0.0521, 0.0013), depths)
    cells = ray_cells(np.r_[a, b], 5.0)  # cells of 5 mm at 400 mm: a slope of 0.0125 apart
    assert len(set(cells[:3])) == 1 and len(set(cells[3:])) == 1
    assert cells[0] != cells[3]
    assert ray_cells(np.zeros((0, 3)), 5.0).shape == (0,)


def test_the_band_keeps_each_ray_near_its_own_median():
    front = on_ray((0.01, 0.0), [300.0, 340.0, 350.0, 360.0, 500.0])  # median 350
    back = on_ray((-0.2, 0.1), [600.0, 610.0, 700.0, 710.0])  # even: the nearer middle, 610
    points = np.r_[front, back]
    keep = ray_median_band(points, 5.0, 10.0)
    assert keep.tolist() == [False, True, True, True, False, True, True, False, False]
    # The order of the points does not matter.
    shuffle = np.random.default_rng(0).permutation(len(points))
    assert (ray_median_band(points[shuffle], 5.0, 10.0) == keep[shuffle]).all()
    # A zero band keeps each ray's median point only.
    assert ray_median_band(points, 5.0, 0.0).sum() == 2
    assert ray_median_band(np.zeros((0, 3)), 5.0, 10.0).shape == (0,)
