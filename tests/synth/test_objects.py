import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree

from ncf.geometry import symmetry_transforms
from ncf.synth.objects import builtin_objects


@pytest.fixture(scope="module")
def objects():
    return builtin_objects()


def test_four_deterministic_coloured_closed_objects(objects):
    again = builtin_objects.__wrapped__()  # a fresh build, not the cached one
    assert sorted(objects) == [1, 2, 3, 4]
    for obj_id, obj in objects.items():
        np.testing.assert_array_equal(obj.mesh.vertices, again[obj_id].mesh.vertices)
        np.testing.assert_array_equal(obj.mesh.colors, again[obj_id].mesh.colors)
        assert len(np.unique(obj.mesh.colors, axis=0)) > 2  # printed, not flat
        o3d_mesh = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(obj.mesh.vertices),
            o3d.utility.Vector3iVector(obj.mesh.faces),
        )
        assert o3d_mesh.is_watertight()
        centre = obj.info.min_xyz + obj.info.size_xyz / 2
        np.testing.assert_allclose(centre, 0.0, atol=1e-9)  # origin at the bbox centre, as BOP
    sizes = {i: o.info.size_xyz for i, o in objects.items()}
    assert sizes[4].max() / sizes[4].min() > 20  # the ruler is thin and elongated


@pytest.mark.parametrize("obj_id", [2, 3])
def test_listed_symmetries_map_shape_and_colour_onto_themselves(objects, obj_id):
    obj = objects[obj_id]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(obj.mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(obj.mesh.faces.astype(np.uint32)),
    )
    R_sym, t_sym = symmetry_transforms(obj.info)
    assert len(R_sym) == (4 if obj_id == 2 else 315)
    for R, t in list(zip(R_sym, t_sym, strict=True))[::20]:
        moved = obj.mesh.vertices @ R.T + t
        dist = scene.compute_distance(o3d.core.Tensor(moved.astype(np.float32))).numpy()
        assert dist.max() < 0.5
        # The print is symmetric too: a moved vertex lands on a vertex of the same colour.
        if obj_id == 2:
            nearest = cKDTree(obj.mesh.vertices).query(moved)[1]
            assert (obj.mesh.colors[nearest] == obj.mesh.colors).mean() > 0.99


def test_asymmetric_objects_list_no_symmetry(objects):
    for obj_id in (1, 4):
        assert len(symmetry_transforms(objects[obj_id].info)[0]) == 1
