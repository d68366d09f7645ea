import numpy as np
import pytest
import tifffile

from ncf.bop import images
from ncf.errors import DataError


def test_depth_png_round_trip_in_mm(tmp_path):
    depth = np.array([[0.0, 500.0], [1234.5, 6553.4]], np.float32)
    images.write_depth(tmp_path / "d.png", depth, depth_scale=0.1)
    stored = images._read(tmp_path / "d.png")
    assert stored.dtype == np.uint16 and stored[1, 1] == 65534
    back = images.read_depth(tmp_path / "d.png", depth_scale=0.1)
    assert back.dtype == np.float32
    np.testing.assert_allclose(back, depth, atol=0.05)
    with pytest.raises(ValueError, match="does not fit uint16"):
        images.write_depth(tmp_path / "e.png", np.array([[7000.0]]), depth_scale=0.1)


def test_depth_tif_as_itodd(tmp_path):
    tifffile.imwrite(tmp_path / "d.tif", np.array([[0, 100], [200, 300]], np.uint16))
    np.testing.assert_array_equal(
        images.read_depth(tmp_path / "d.tif", depth_scale=0.5), [[0.0, 50.0], [100.0, 150.0]]
    )


def test_rgb_gray_and_masks(tmp_path):
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (6, 8, 3)).astype(np.uint8)
    images.write_rgb(tmp_path / "a.png", rgb)
    np.testing.assert_array_equal(images.read_rgb(tmp_path / "a.png"), rgb)
    assert images.image_size(tmp_path / "a.png") == (8, 6)
    smooth = np.broadcast_to(np.linspace(0, 255, 8).astype(np.uint8)[None, :, None], (6, 8, 3))
    images.write_rgb(tmp_path / "a.jpg", np.ascontiguousarray(smooth))
    assert np.abs(images.read_rgb(tmp_path / "a.jpg").astype(int) - smooth).max() < 12
    gray = rgb[..., 0]
    images.write_mask(tmp_path / "m.png", gray > 128)
    np.testing.assert_array_equal(images.read_mask(tmp_path / "m.png"), gray > 128)
    tifffile.imwrite(tmp_path / "g.tif", gray.astype(np.uint16))
    assert images.read_gray(tmp_path / "g.tif").dtype == np.uint16
    assert images.read_rgb(tmp_path / "m.png").shape == (6, 8, 3)  # gray → 3 channels


def test_unreadable_and_missing_images(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"not a png")
    with pytest.raises(DataError, match="unreadable image"):
        images.read_rgb(tmp_path / "bad.png")
    with pytest.raises(DataError, match="unreadable image"):
        images.image_size(tmp_path / "bad.png")
    with pytest.raises(DataError, match="image not found"):
        images.read_depth(tmp_path / "none.png", 1.0)
