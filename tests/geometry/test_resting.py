import numpy as np
import open3d as o3d
import pytest

from ncf.geometry.mesh import Mesh
from ncf.geometry.polygon import convex_hull_2d, overlap
from ncf.geometry.resting import centre_of_mass, resting_poses
from ncf.geometry.transforms import random_rotation


def _mesh(o3d_mesh) -> Mesh:
    return Mesh(np.asarray(o3d_mesh.vertices, np.float64), np.asarray(o3d_mesh.triangles, np.int64))


def _rectangle_solid_angle(a: float, b: float, d: float) -> float:
    """Solid angle of an a × b rectangle seen from distance d on its axis."""
    return 4.0 * np.arcsin(a * b / np.sqrt((a * a + 4 * d * d) * (b * b + 4 * d * d)))


def test_a_box_rests_on_each_face_with_the_probability_of_its_solid_angle():
    sides = np.array([10.0, 20.0, 40.0])
    poses = resting_poses(_mesh(o3d.geometry.TriangleMesh.create_box(*sides)))
    assert len(poses.probabilities) == 6
    expected = {}
    for axis in range(3):
        a, b = np.delete(sides, axis)
        expected[axis] = _rectangle_solid_angle(a, b, sides[axis] / 2) / (4 * np.pi)
    for normal, probability in zip(poses.normals, poses.probabilities, strict=True):
        axis = int(np.argmax(np.abs(normal)))
        assert probability == pytest.approx(expected[axis], rel=1e-9)
    assert poses.probabilities.sum() == pytest.approx(1.0)


def test_the_centre_of_mass_of_a_solid_is_not_its_vertex_mean():
    # A cone: the solid's centre is a quarter of the height above the base; its vertices crowd
    # the base rim, so their mean sits lower.
    cone = _mesh(o3d.geometry.TriangleMesh.create_cone(radius=30.0, height=100.0, resolution=64))
    assert centre_of_mass(cone)[2] == pytest.approx(25.0, abs=0.05)
    assert cone.vertices[:, 2].mean() < 10.0


def test_a_leaning_prism_cannot_rest_on_its_base():
    # Base square [0, 10]² at z = 0, top square shifted by 25 mm in x at z = 10: the centre of mass
    # (x = 17.5) projects outside the base, so the object topples off it.
    base = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], np.float64)
    top = base + np.array([25.0, 0.0, 10.0])
    pts = o3d.utility.Vector3dVector(np.vstack([base, top]))
    hull, _ = o3d.geometry.PointCloud(pts).compute_convex_hull()
    poses = resting_poses(_mesh(hull))
    assert not any(np.allclose(n, [0, 0, -1], atol=1e-6) for n in poses.normals)
    assert not any(np.allclose(n, [0, 0, 1], atol=1e-6) for n in poses.normals)  # the top, too
    assert len(poses.normals) >= 1


def test_every_resting_rotation_puts_a_face_down_with_the_centre_of_mass_over_it():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(40, 3)) * [30.0, 15.0, 8.0]
    hull, _ = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points)).compute_convex_hull()
    mesh = _mesh(hull)
    com = centre_of_mass(mesh)
    poses = resting_poses(mesh, min_probability=0.0)
    for R in poses.rotations:
        posed = mesh.vertices @ R.T
        low = posed[:, 2].min()
        contact = posed[posed[:, 2] < low + 1e-6][:, :2]
        assert len(contact) >= 3  # a face, not an edge or a corner
        foot = (R @ com)[:2]
        polygon = convex_hull_2d(contact)
        edges = np.roll(polygon, -1, axis=0) - polygon
        side = edges[:, 0] * (foot[1] - polygon[:, 1]) - edges[:, 1] * (foot[0] - polygon[:, 0])
        assert (side >= -1e-6).all()  # counter-clockwise: inside is on the left of each edge
    drawn = poses.sample(rng)
    assert np.allclose(drawn @ drawn.T, np.eye(3), atol=1e-9)


def test_resting_poses_do_not_depend_on_how_the_mesh_is_turned_or_scaled():
    box = _mesh(o3d.geometry.TriangleMesh.create_box(10.0, 20.0, 40.0))
    R = random_rotation(np.random.default_rng(0))
    turned = Mesh(box.vertices @ R.T * 3.0, box.faces)
    a, b = resting_poses(box), resting_poses(turned)
    assert sorted(a.probabilities) == pytest.approx(sorted(b.probabilities), rel=1e-9)


def test_overlap_of_convex_polygons_by_separating_axes():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)

    def moved(polygon, dx, dy):
        return polygon + np.array([dx, dy])

    assert overlap(square, moved(square, 0.5, 0.5))
    assert not overlap(square, moved(square, 2.0, 0.0))
    assert not overlap(square, moved(square, 1.0, 0.0))  # touching along an edge
    assert overlap(square, moved(square, 1.0, 0.0), clearance=0.1)  # too close for a 0.1 gap
    assert not overlap(square, moved(square, 0.95, 0.0), clearance=-0.1)  # allowed overlap
    # A diamond beside the square's corner: their bounding boxes overlap, the polygons do not
    # (its edge x + y = 2.6 passes the corner (1, 1) at a distance of 0.42).
    diamond = moved(np.array([[1.0, 0.0], [2.0, 1.0], [1.0, 2.0], [0.0, 1.0]]), 0.8, 0.8)
    assert not overlap(square, diamond)
    assert overlap(square, moved(diamond, -0.5, -0.5))


def test_a_flat_mesh_rests_as_modelled():
    sheet = Mesh(np.array([[0, 0, 0], [50, 0, 0], [50, 30, 0], [0, 30, 0]], np.float64),
                 np.array([[0, 1, 2], [0, 2, 3]]))  # fmt: skip
    poses = resting_poses(sheet)
    assert np.array_equal(poses.rotations, np.eye(3)[None]) and poses.probabilities.tolist() == [1]
