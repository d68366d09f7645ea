from pathlib import Path

import numpy as np
import pytest

from ncf.bop.ply import read_ply, write_ply
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh, bounding_box, diameter

TETRA = Mesh(
    vertices=np.array([[0.0, 0, 0], [10.0, 0, 0], [0, 20.0, 0], [0, 0, 30.0]]),
    faces=np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
)


def write_ascii(path: Path, header: list[str], rows: list[str]) -> Path:
    path.write_text("\n".join(["ply", "format ascii 1.0", *header, "end_header", *rows]) + "\n")
    return path


def test_lmo_ascii_model_with_normals_and_colours(lmo_root):
    mesh = read_ply(lmo_root / "models" / "obj_000001.ply")
    assert mesh.vertices.shape == (5841, 3) and mesh.faces.shape == (11678, 3)
    assert mesh.normals.shape == (5841, 3) and mesh.colors.dtype == np.uint8
    np.testing.assert_allclose(mesh.vertices[0], [-23.0565, 17.4191, -6.756])
    np.testing.assert_array_equal(mesh.colors[0], [148, 57, 57])
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-3)
    lo, size = bounding_box(mesh.vertices)  # models_info.json was computed from this model
    np.testing.assert_allclose(lo, [-37.9343, -38.7996, -45.8845], atol=1e-3)
    np.testing.assert_allclose(size, [75.8686, 77.5992, 91.769], atol=1e-3)
    assert diameter(mesh.vertices) == pytest.approx(102.099, abs=0.01)


def test_lmo_binary_eval_model_matches_models_info(lmo_root):
    mesh = read_ply(lmo_root / "models_eval" / "obj_000001.ply")
    assert mesh.vertices.shape == (2825, 3) and mesh.normals is None
    # The resampled eval model lies on the full model's surface, slightly inside its extremes.
    lo, _size = bounding_box(mesh.vertices)
    np.testing.assert_allclose(lo, [-37.9343, -38.7996, -45.8845], atol=0.05)
    assert diameter(mesh.vertices) == pytest.approx(102.099, rel=2e-3)


def test_binary_round_trip_keeps_every_attribute(tmp_path):
    rng = np.random.default_rng(0)
    mesh = Mesh(
        vertices=TETRA.vertices,
        faces=TETRA.faces,
        normals=rng.normal(size=(4, 3)),
        colors=rng.integers(0, 256, (4, 3)).astype(np.uint8),
        texture_uv=rng.random((4, 2)),
        texture_uv_face=rng.random((4, 6)),
        texture_file=tmp_path / "tex.png",
    )
    write_ply(tmp_path / "m.ply", mesh)
    text = (tmp_path / "m.ply").read_bytes().split(b"end_header")[0].decode()
    assert "comment TextureFile tex.png" in text
    assert "float32" not in text and "uint8" not in text  # only names bop_toolkit accepts
    back = read_ply(tmp_path / "m.ply")
    np.testing.assert_array_equal(back.faces, mesh.faces)
    np.testing.assert_array_equal(back.colors, mesh.colors)
    for name in ("vertices", "normals", "texture_uv", "texture_uv_face"):
        np.testing.assert_allclose(getattr(back, name), getattr(mesh, name), rtol=1e-6)
    assert back.texture_file == tmp_path / "tex.png"


def test_big_endian_binary(tmp_path):
    v = TETRA.vertices.astype(">f4")
    header = (
        "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
    )
    faces = b"".join(b"\x03" + f.astype(">i4").tobytes() for f in TETRA.faces)
    (tmp_path / "be.ply").write_bytes(header.encode() + v.tobytes() + faces)
    mesh = read_ply(tmp_path / "be.ply")
    np.testing.assert_array_equal(mesh.vertices, TETRA.vertices)
    np.testing.assert_array_equal(mesh.faces, TETRA.faces)


def test_ascii_polygons_are_split_into_triangle_fans(tmp_path):
    header = [
        "element vertex 4",
        "property float x",
        "property float y",
        "property float z",
        "element face 1",
        "property list uchar int vertex_indices",
    ]
    rows = ["0 0 0", "1 0 0", "1 1 0", "0 1 0", "4 0 1 2 3"]
    mesh = read_ply(write_ascii(tmp_path / "quad.ply", header, rows))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])


def test_binary_mixed_polygons_use_the_slow_path(tmp_path):
    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty double x\n"
        "property double y\nproperty double z\nelement face 2\n"
        "property list uchar uint vertex_indices\nend_header\n"
    )
    faces = (
        b"\x03"
        + np.array([0, 1, 2], "<u4").tobytes()
        + b"\x04"
        + np.array([0, 1, 2, 3], "<u4").tobytes()
    )
    (tmp_path / "mixed.ply").write_bytes(
        header.encode() + TETRA.vertices.astype("<f8").tobytes() + faces
    )
    mesh = read_ply(tmp_path / "mixed.ply")
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 1, 2], [0, 2, 3]])


@pytest.mark.parametrize(
    ("content", "field"),
    [
        (b"not a ply", "header"),
        (b"ply\nformat ascii 1.0\nelement face 0\nend_header\n", "header"),
        (
            b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
            b"property float y\nproperty float z\nend_header\n\x00\x00",
            "element vertex",
        ),
        (
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            b"end_header\n"
            b"0 0 0\n3 0 1 5\n",
            "face.vertex_indices",
        ),
    ],
)
def test_bad_files_name_the_file_and_field(tmp_path, content, field):
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(DataError) as err:
        read_ply(path)
    assert err.value.path == path and err.value.field == field


def test_missing_file(tmp_path):
    with pytest.raises(DataError, match="model file not found"):
        read_ply(tmp_path / "nope.ply")


def test_diameter_is_the_farthest_vertex_pair():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(300, 3)) * [30.0, 20.0, 10.0]
    brute = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1)).max()
    assert diameter(pts) == pytest.approx(brute)
    assert diameter(np.array([[0.0, 0, 0], [3.0, 4.0, 0], [1.0, 1.0, 0]])) == pytest.approx(5.0)


def test_ascii_texture_coordinates_under_other_exporters_names(tmp_path):
    header = ["comment TextureFile wood.png", "element vertex 3", "property float x",
              "property float y", "property float z", "property float s", "property float t",
              "element face 1", "property list uchar int vertex_indices"]  # fmt: skip
    rows = ["0 0 0 0 0", "1 0 0 1 0", "0 1 0 0 1", "3 0 1 2"]
    mesh = read_ply(write_ascii(tmp_path / "tex.ply", header, rows))
    np.testing.assert_array_equal(mesh.texture_uv, [[0, 0], [1, 0], [0, 1]])
    assert mesh.texture_file == tmp_path / "wood.png"
