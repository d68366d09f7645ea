"""PLY read (ASCII and binary, either byte order) and write (binary, bop_toolkit-readable)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ncf.bop.files import atomic_path
from ncf.errors import DataError
from ncf.geometry.mesh import Mesh

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
# Per-vertex texture coordinates: BOP's names first, then other exporters' (Blender, MeshLab).
_UV_NAMES = (("texture_u", "texture_v"), ("s", "t"), ("u", "v"))


@dataclass
class _Property:
    name: str
    dtype: str
    count_dtype: str | None = None  # set for list properties


@dataclass
class _Element:
    name: str
    count: int
    properties: list[_Property] = field(default_factory=list)


def read_ply(path: str | Path) -> Mesh:
    """Reads a triangle mesh: vertices, faces, and normals, colours, texture coords if present.

    Vertex properties x y z, nx ny nz, red green blue (alpha ignored), texture_u texture_v (or
    s t, or u v);
    face properties vertex_indices (or vertex_index) and texcoord; the texture file from a
    ``comment TextureFile NAME`` header line. Polygons with more than 3 corners are split into
    triangle fans.

    Raises:
        DataError: missing file, bad header, truncated data, non-triangulable faces.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DataError(path, None, "model file not found") from None
    fmt, elements, texture, body = _parse_header(path, data)
    columns = (
        _read_ascii(path, elements, body)
        if fmt is None
        else _read_binary(path, elements, body, fmt)
    )
    return _to_mesh(path, columns, texture)


def _parse_header(path: Path, data: bytes) -> tuple[str | None, list[_Element], str | None, bytes]:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise DataError(path, "header", "not a PLY file (no 'ply' ... 'end_header')")
    newline = data.find(b"\n", end)
    body = data[newline + 1 :] if newline >= 0 else b""
    fmt: str | None = None
    elements: list[_Element] = []
    texture = None
    for line in data[:end].decode("ascii", errors="replace").splitlines()[1:]:
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            if len(words) < 2 or words[1] not in _FORMATS:
                raise DataError(path, "header.format", f"unknown format {line!r}")
            fmt = _FORMATS[words[1]]
        elif words[0] == "comment" and len(words) >= 3 and words[1] == "TextureFile":
            texture = " ".join(words[2:])
        elif words[0] == "element":
            elements.append(_Element(words[1], int(words[2])))
        elif words[0] == "property":
            if not elements:
                raise DataError(path, "header", "property before any element")
            elements[-1].properties.append(_parse_property(path, words))
    if not any(e.name == "vertex" for e in elements):
        raise DataError(path, "header", "no vertex element")
    return fmt, elements, texture, body


def _parse_property(path: Path, words: list[str]) -> _Property:
    try:
        if words[1] == "list":
            return _Property(words[4], _TYPES[words[3]], _TYPES[words[2]])
        return _Property(words[2], _TYPES[words[1]])
    except (KeyError, IndexError):
        raise DataError(path, "header", f"bad property line {' '.join(words)!r}") from None


def _read_ascii(path: Path, elements: list[_Element], body: bytes) -> dict[str, dict]:
    lines = body.decode("ascii", errors="replace").split("\n")
    lines = [ln for ln in lines if ln.strip()]
    columns: dict[str, dict] = {}
    pos = 0
    for el in elements:
        rows = lines[pos : pos + el.count]
        pos += el.count
        if len(rows) < el.count:
            raise DataError(
                path, f"element {el.name}", f"{el.count} rows declared, {len(rows)} found"
            )
        columns[el.name] = _ascii_columns(path, el, rows)
    return columns


def _ascii_columns(path: Path, el: _Element, rows: list[str]) -> dict[str, np.ndarray | list]:
    if el.count == 0:
        return {p.name: np.zeros((0,)) for p in el.properties}
    tokens = [r.split() for r in rows]
    widths = {len(t) for t in tokens}
    try:
        if len(widths) == 1:  # fast path: every row has the same layout
            table = np.array(tokens, dtype=np.float64)
            out, col = {}, 0
            for p in el.properties:
                if p.count_dtype is None:
                    out[p.name] = table[:, col].astype(p.dtype)
                    col += 1
                else:
                    n = int(table[0, col])
                    out[p.name] = table[:, col + 1 : col + 1 + n].astype(p.dtype)
                    col += 1 + n
            return out
        out_lists: dict[str, list] = {p.name: [] for p in el.properties}
        for t in tokens:
            col = 0
            for p in el.properties:
                if p.count_dtype is None:
                    out_lists[p.name].append(float(t[col]))
                    col += 1
                else:
                    n = int(t[col])
                    out_lists[p.name].append([float(v) for v in t[col + 1 : col + 1 + n]])
                    col += 1 + n
        return out_lists
    except (ValueError, IndexError):
        raise DataError(path, f"element {el.name}", "malformed ASCII row") from None


def _read_binary(path: Path, elements: list[_Element], body: bytes, order: str) -> dict[str, dict]:
    columns: dict[str, dict] = {}
    offset = 0
    for el in elements:
        if all(p.count_dtype is None for p in el.properties):
            dtype = np.dtype([(p.name, order + p.dtype) for p in el.properties])
            arr = _frombuffer(path, el, body, dtype, offset)
            offset += dtype.itemsize * el.count
            columns[el.name] = {p.name: arr[p.name] for p in el.properties}
        else:
            columns[el.name], offset = _read_binary_lists(path, el, body, order, offset)
    return columns


def _frombuffer(path: Path, el: _Element, body: bytes, dtype: np.dtype, offset: int) -> np.ndarray:
    if offset + dtype.itemsize * el.count > len(body):
        raise DataError(path, f"element {el.name}", "file is truncated")
    return np.frombuffer(body, dtype=dtype, count=el.count, offset=offset)


def _read_binary_lists(
    path: Path, el: _Element, body: bytes, order: str, offset: int
) -> tuple[dict, int]:
    """Elements with list properties; fast when every row has the first row's list lengths."""
    if el.count == 0:
        return {p.name: np.zeros((0, 3)) for p in el.properties}, offset
    fields, pos = [], offset
    for p in el.properties:  # read the first row to learn the list lengths
        if p.count_dtype is None:
            fields.append((p.name, order + p.dtype))
            pos += np.dtype(p.dtype).itemsize
        else:
            n = int(np.frombuffer(body, order + p.count_dtype, 1, pos)[0])
            fields += [(p.name + "#n", order + p.count_dtype), (p.name, order + p.dtype, (n,))]
            pos += np.dtype(p.count_dtype).itemsize + n * np.dtype(p.dtype).itemsize
    dtype = np.dtype(fields)
    if offset + dtype.itemsize * el.count <= len(body):
        arr = np.frombuffer(body, dtype=dtype, count=el.count, offset=offset)
        lists = [p for p in el.properties if p.count_dtype is not None]
        if all((arr[p.name + "#n"] == arr.dtype[p.name].shape[0]).all() for p in lists):
            return {p.name: arr[p.name] for p in el.properties}, offset + dtype.itemsize * el.count
    out: dict[str, list] = {p.name: [] for p in el.properties}
    pos = offset
    try:
        for _ in range(el.count):
            for p in el.properties:
                if p.count_dtype is None:
                    out[p.name].append(np.frombuffer(body, order + p.dtype, 1, pos)[0])
                    pos += np.dtype(p.dtype).itemsize
                else:
                    n = int(np.frombuffer(body, order + p.count_dtype, 1, pos)[0])
                    pos += np.dtype(p.count_dtype).itemsize
                    out[p.name].append(np.frombuffer(body, order + p.dtype, n, pos))
                    pos += n * np.dtype(p.dtype).itemsize
    except ValueError:
        raise DataError(path, f"element {el.name}", "file is truncated") from None
    return out, pos


def _to_mesh(path: Path, columns: dict[str, dict], texture: str | None) -> Mesh:
    vert = columns["vertex"]
    missing = [k for k in ("x", "y", "z") if k not in vert]
    if missing:
        raise DataError(path, "vertex", f"missing properties {missing}")
    vertices = np.stack([np.asarray(vert[k], np.float64) for k in "xyz"], axis=-1)
    normals = _stack(vert, ("nx", "ny", "nz"), np.float64)
    colors = _stack(vert, ("red", "green", "blue"), np.uint8)
    uv = next(
        (_stack(vert, names, np.float64) for names in _UV_NAMES if all(n in vert for n in names)),
        None,
    )
    faces, uv_face = _faces(path, columns.get("face", {}), len(vertices))
    return Mesh(
        vertices=vertices,
        faces=faces,
        normals=normals,
        colors=colors,
        texture_uv=uv,
        texture_uv_face=uv_face,
        texture_file=None if texture is None else _texture_path(path, texture),
    )


def _texture_path(path: Path, name: str) -> Path:
    """The texture named in the PLY header, which must lie in the PLY's folder (or below it):
    a model file may not point us at files elsewhere on the machine."""
    folder = path.parent.resolve()
    resolved = (folder / name).resolve()
    if not resolved.is_relative_to(folder):
        raise DataError(path, "comment TextureFile", f"{name!r} lies outside the model folder")
    return path.parent / name


def _stack(cols: dict, names: tuple[str, ...], dtype: type) -> np.ndarray | None:
    if not all(n in cols for n in names):
        return None
    return np.stack([np.asarray(cols[n]).astype(dtype) for n in names], axis=-1)


def _faces(path: Path, face: dict, num_vertices: int) -> tuple[np.ndarray, np.ndarray | None]:
    idx = face.get("vertex_indices", face.get("vertex_index"))
    if idx is None:
        return np.zeros((0, 3), np.int64), None
    uv = face.get("texcoord")
    if isinstance(idx, np.ndarray) and idx.ndim == 2 and idx.shape[1] == 3:
        faces = idx.astype(np.int64)
        uv_face = None if uv is None else np.asarray(uv, np.float64).reshape(len(faces), 6)
    else:
        faces, uv_face = _triangulate(path, idx, uv)
    if len(faces) and (faces.min() < 0 or faces.max() >= num_vertices):
        raise DataError(path, "face.vertex_indices", f"index outside [0, {num_vertices})")
    return faces, uv_face


def _triangulate(path: Path, polygons, uv) -> tuple[np.ndarray, np.ndarray | None]:
    tris, tri_uv = [], []
    for i, poly in enumerate(polygons):
        poly = np.asarray(poly, np.int64).ravel()
        if len(poly) < 3:
            raise DataError(path, "face.vertex_indices", f"face {i} has {len(poly)} corners")
        corners_uv = None if uv is None else np.asarray(uv[i], np.float64).reshape(-1, 2)
        for k in range(1, len(poly) - 1):
            tris.append([poly[0], poly[k], poly[k + 1]])
            if corners_uv is not None:
                tri_uv.append(corners_uv[[0, k, k + 1]].ravel())
    faces = np.asarray(tris, np.int64).reshape(-1, 3)
    return faces, (np.asarray(tri_uv, np.float64) if uv is not None else None)


def write_ply(path: str | Path, mesh: Mesh) -> None:
    """Writes ``mesh`` as binary little-endian PLY, atomically.

    Uses only the property types bop_toolkit's ``load_ply`` accepts (float, uchar, int), and
    writes the texture file name (relative to the PLY's folder when possible) as a comment.
    """
    path = Path(path)
    n = len(mesh.vertices)
    vfields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    cols = [mesh.vertices.astype(np.float32)]
    if mesh.normals is not None:
        vfields += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
        cols.append(mesh.normals.astype(np.float32))
    if mesh.colors is not None:
        vfields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        cols.append(mesh.colors.astype(np.uint8))
    if mesh.texture_uv is not None:
        vfields += [("texture_u", "<f4"), ("texture_v", "<f4")]
        cols.append(mesh.texture_uv.astype(np.float32))
    vert = np.empty(n, dtype=vfields)
    names = iter(vert.dtype.names)
    for block in cols:
        for j in range(block.shape[1]):
            vert[next(names)] = block[:, j]
    ffields = [("n", "u1"), ("vertex_indices", "<i4", (3,))]
    if mesh.texture_uv_face is not None:
        ffields += [("m", "u1"), ("texcoord", "<f4", (6,))]
    face = np.empty(len(mesh.faces), dtype=ffields)
    face["n"] = 3
    face["vertex_indices"] = mesh.faces
    if mesh.texture_uv_face is not None:
        face["m"] = 6
        face["texcoord"] = mesh.texture_uv_face
    header = ["ply", "format binary_little_endian 1.0", "comment written by ncf"]
    if mesh.texture_file is not None:
        tex = Path(mesh.texture_file)
        header.append(f"comment TextureFile {tex.name if tex.parent == path.parent else tex}")
    header.append(f"element vertex {n}")
    ply_types = {"<f4": "float", "u1": "uchar"}
    header += [f"property {ply_types[t]} {name}" for name, t in vfields]
    header += [f"element face {len(mesh.faces)}", "property list uchar int vertex_indices"]
    if mesh.texture_uv_face is not None:
        header.append("property list uchar float texcoord")
    header.append("end_header")
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(vert.tobytes())
        f.write(face.tobytes())
