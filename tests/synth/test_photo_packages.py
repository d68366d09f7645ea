import io
import zipfile

import cv2
import numpy as np
import pytest
from PIL import Image

from ncf.errors import DataError
from ncf.synth import photo_packages
from ncf.synth.photo_packages import MAX_SIDE, collect_images, fetch


def picture(height: int, width: int) -> np.ndarray:
    rng = np.random.default_rng(height * width)
    return rng.integers(0, 255, (height, width, 3), np.uint8)


def test_every_image_kind_becomes_a_bounded_jpeg_and_small_ones_are_left_out(tmp_path):
    tree = tmp_path / "tree" / "usr" / "share"
    (tree / "backgrounds").mkdir(parents=True)
    cv2.imwrite(str(tree / "backgrounds" / "big.png"), picture(1500, 3000))
    cv2.imwrite(str(tree / "backgrounds" / "wall.webp"), picture(300, 400))
    cv2.imwrite(str(tree / "backgrounds" / "icon.png"), picture(32, 32))
    Image.fromarray(picture(128, 256)).save(tree / "stone.tga")
    tga = io.BytesIO()
    Image.fromarray(picture(100, 100)).save(tga, format="TGA")
    with zipfile.ZipFile(tree / "textures.pk3", "w") as archive:
        archive.writestr("textures/rock.jpg", cv2.imencode(".jpg", picture(200, 100))[1].tobytes())
        archive.writestr("textures/moss.tga", tga.getvalue())
        archive.writestr("scripts/shader.txt", "not an image")
    count = collect_images(tmp_path / "tree", tmp_path / "out")
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert count == 5 and len(written) == 5 and all(n.endswith(".jpg") for n in written)
    assert "usr_share_textures.pk3_textures_rock.jpg" in written
    big = cv2.imread(str(tmp_path / "out" / "usr_share_backgrounds_big.jpg"))
    assert big.shape == (MAX_SIDE // 2, MAX_SIDE, 3)


def test_fetching_without_apt_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(photo_packages.shutil, "which", lambda tool: None)
    with pytest.raises(DataError, match="apt-get: not found"):
        fetch(tmp_path)
