import numpy as np
import open3d as o3d
import pytest

from ncf.bop import load_models_info
from ncf.bop.ply import read_ply
from ncf.geometry import random_rotation, symmetry_transforms


def flip(axis: int) -> list[float]:
    d = np.ones(4)
    d[[i for i in range(3) if i != axis]] = -1.0
    return np.diag(d).reshape(16).tolist()


def test_counts_as_bop():
    none = {"diameter": 1.0}
    cont = {"symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]}
    both = {**cont, "symmetries_discrete": [flip(0)]}
    three = {"symmetries_discrete": [flip(0), flip(1), flip(2)]}
    two_axes = {"symmetries_continuous": cont["symmetries_continuous"] * 2}
    assert len(symmetry_transforms(none)[0]) == 1
    assert len(symmetry_transforms(cont)[0]) == 315
    assert len(symmetry_transforms(both)[0]) == 630
    assert len(symmetry_transforms(three)[0]) == 4
    assert len(symmetry_transforms(two_axes)[0]) == 630  # concatenated, not composed
    assert len(symmetry_transforms(cont, max_sym_disc_step=0.1)[0]) == 32


def test_transforms_are_rotations_identity_first_and_continuous_after_discrete():
    info = {
        "symmetries_continuous": [{"axis": [0, 0, 2.0], "offset": [1.0, 2.0, 0.0]}],
        "symmetries_discrete": [flip(0)],
    }
    R, t = symmetry_transforms(info)
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(R[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t[0], 0.0, atol=1e-12)
    # Entry 315 + i is Rot_z(i·step) ∘ flip_x; step = 2π/315.
    step = 2 * np.pi / 315
    c, s = np.cos(step), np.sin(step)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(R[316], Rz @ np.diag([1.0, -1, -1]), atol=1e-12)
    offset = np.array([1.0, 2.0, 0.0])
    np.testing.assert_allclose(t[316], offset - Rz @ offset, atol=1e-12)  # about the offset axis


def test_accepts_our_model_info_type(lmo_root):
    infos = load_models_info(lmo_root / "models_eval" / "models_info.json")
    assert len(symmetry_transforms(infos[10])[0]) == 2
    assert len(symmetry_transforms(infos[1])[0]) == 1


@pytest.mark.parametrize("obj_id", [10, 11])  # eggbox and glue: one discrete flip each
def test_each_transform_maps_the_lmo_model_onto_itself(lmo_root, obj_id):
    infos = load_models_info(lmo_root / "models_eval" / "models_info.json")
    mesh = read_ply(lmo_root / "models" / f"obj_{obj_id:06d}.ply")
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(mesh.faces.astype(np.uint32)),
    )

    def mean_surface_distance(R, t):
        moved = (mesh.vertices @ R.T + t).astype(np.float32)
        return scene.compute_distance(o3d.core.Tensor(moved)).numpy().mean()

    R_sym, t_sym = symmetry_transforms(infos[obj_id])
    diameter = infos[obj_id].diameter
    for R, t in zip(R_sym, t_sym, strict=True):
        assert mean_surface_distance(R, t) < 0.01 * diameter
    R_other = random_rotation(np.random.default_rng(obj_id))
    assert mean_surface_distance(R_other, np.zeros(3)) > 0.03 * diameter
