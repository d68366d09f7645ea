import pytest

from ncf.bop.files import atomic_path, write_text
from ncf.bop.images import write_rgb
from ncf.errors import DataError


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "scene_gt.json"
    write_text(target, "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene_gt.json"]


def test_temporary_keeps_the_suffix_so_image_writers_pick_the_format(tmp_path):
    import numpy as np

    write_rgb(tmp_path / "a.jpg", np.zeros((4, 4, 3), np.uint8))
    assert (tmp_path / "a.jpg").read_bytes()[:2] == b"\xff\xd8"  # JPEG magic


def test_error_message_is_one_line_with_file_and_field(tmp_path):
    err = DataError(tmp_path / "x.json", '"3".cam_K', "expected 9 numbers, got 6")
    assert str(err) == f'{tmp_path / "x.json"}: "3".cam_K: expected 9 numbers, got 6'
    assert str(DataError("a.png", None, "image not found")) == "a.png: image not found"
