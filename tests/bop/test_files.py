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


def test_written_files_get_the_mode_of_a_plain_open(tmp_path):
    """mkstemp makes its files 0600: an atomic write must not leave datasets and results
    unreadable by collaborators (0644 under umask 022, and the umask is honoured)."""
    import os
    import stat

    import numpy as np
    from safetensors.numpy import save_file

    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.json", "{}")
        write_rgb(tmp_path / "sub" / "b.png", np.zeros((2, 2, 3), np.uint8))
        with atomic_path(tmp_path / "w.safetensors") as tmp:  # a writer that makes its file 0600
            save_file({"w": np.zeros(2, np.float32)}, str(tmp))
        os.umask(0o077)
        write_text(tmp_path / "private.json", "{}")
    finally:
        os.umask(old)
    mode = lambda p: stat.S_IMODE(p.stat().st_mode)  # noqa: E731
    assert mode(tmp_path / "a.json") == 0o644
    assert mode(tmp_path / "sub" / "b.png") == 0o644
    assert mode(tmp_path / "w.safetensors") == 0o644
    assert mode(tmp_path / "sub") == 0o755
    assert mode(tmp_path / "private.json") == 0o600
