"""Image files of the BOP layout: rgb, gray, depth (uint16 × depth_scale → mm) and masks.

Reading goes through imageio (Pillow for PNG/JPEG, tifffile for TIFF), as bop_toolkit does, so
decoded pixels agree with the toolkit's. Writes are atomic.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
from PIL import Image, UnidentifiedImageError

from ncf.bop.files import atomic_path
from ncf.errors import DataError


def image_size(path: str | Path) -> tuple[int, int]:
    """(width, height) from the file header, without decoding the pixels."""
    try:
        with Image.open(path) as im:
            return im.size
    except FileNotFoundError:
        raise DataError(path, None, "image not found") from None
    except (UnidentifiedImageError, OSError) as err:
        raise DataError(path, None, f"unreadable image: {err}") from None


#: The pixel formats (PIL modes) each kind of BOP image may have: 8-bit colour, 8- or 16-bit
#: gray, 16-bit (or float TIFF) depth, single-channel masks.
ROLE_MODES = {
    "rgb": ("RGB", "RGBA"),
    "gray": ("L", "I;16", "I;16B", "I;16L", "I"),
    "depth": ("I;16", "I;16B", "I;16L", "I", "F"),
    "mask": ("L", "1", "P"),
    "mask_visib": ("L", "1", "P"),
}
ROLE_WORDS = {"rgb": "8-bit RGB", "gray": "a gray image", "depth": "16-bit single-channel",
              "mask": "8-bit single-channel", "mask_visib": "8-bit single-channel"}  # fmt: skip


def image_format(path: str | Path) -> tuple[int, int, str]:
    """(width, height, PIL mode) from the file header, without decoding the pixels."""
    try:
        with Image.open(path) as im:
            return im.size[0], im.size[1], im.mode
    except FileNotFoundError:
        raise DataError(path, None, "image not found") from None
    except (UnidentifiedImageError, OSError) as err:
        raise DataError(path, None, f"unreadable image: {err}") from None


def role_problem(path: str | Path, role: str, mode: str) -> str | None:
    """A one-line problem when an image of ``role`` (rgb, gray, depth, mask, mask_visib) has
    the wrong channels or bit depth, else None."""
    if role in ROLE_MODES and mode not in ROLE_MODES[role]:
        return f"{path}: format: {mode} image, a {role} image must be {ROLE_WORDS[role]}"
    return None


def _read(path: str | Path) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise DataError(path, None, "image not found")
    plugin = "tifffile" if path.suffix.lower() in (".tif", ".tiff") else "pillow"
    try:
        return np.asarray(iio.imread(path, plugin=plugin))
    except Exception as err:  # imageio raises plugin-specific types for corrupt files
        raise DataError(path, None, f"unreadable image: {err}") from None


def read_rgb(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB; gray images are repeated to 3 channels, alpha is dropped."""
    im = _read(path)
    if im.ndim == 2:
        im = np.repeat(im[..., None], 3, axis=-1)
    if im.ndim != 3 or im.shape[-1] not in (3, 4):
        raise DataError(path, None, f"expected an RGB image, got shape {im.shape}")
    if im.dtype != np.uint8:
        raise DataError(path, None, f"expected 8-bit colour, got {im.dtype}")
    return np.ascontiguousarray(im[..., :3])


def read_gray(path: str | Path) -> np.ndarray:
    """(H, W) gray image in its stored dtype (uint8, or uint16 for ITODD)."""
    im = _read(path)
    if im.ndim != 2:
        raise DataError(path, None, f"expected a single-channel image, got shape {im.shape}")
    return im


def read_depth(path: str | Path, depth_scale: float) -> np.ndarray:
    """(H, W) float32 camera-Z depth in mm: stored value × depth_scale (in float32, as BOP).

    0 means no measurement.
    """
    im = _read(path)
    if im.ndim != 2:
        raise DataError(path, None, f"expected a single-channel depth image, got shape {im.shape}")
    return im.astype(np.float32) * np.float32(depth_scale)


def read_mask(path: str | Path) -> np.ndarray:
    """(H, W) bool mask: stored value > 0."""
    im = _read(path)
    if im.ndim == 3:
        im = im[..., 0]
    return im > 0


def write_rgb(path: str | Path, rgb: np.ndarray, jpeg_quality: int = 95) -> None:
    """Writes (H, W, 3) uint8 RGB as PNG or JPEG (chosen by the file extension)."""
    path = Path(path)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[-1] != 3:
        raise ValueError(f"need (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    kwargs = {"quality": jpeg_quality} if path.suffix.lower() in (".jpg", ".jpeg") else {}
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, rgb, **kwargs)


def write_depth(path: str | Path, depth_mm: np.ndarray, depth_scale: float) -> None:
    """Writes depth in mm as uint16 PNG holding round(depth / depth_scale).

    Raises:
        ValueError: a depth does not fit in 16 bits at this depth_scale.
    """
    stored = np.round(np.asarray(depth_mm, np.float64) / depth_scale)
    if stored.size and (stored.min() < 0 or stored.max() > np.iinfo(np.uint16).max):
        raise ValueError(
            f"depth range [{depth_mm.min()}, {depth_mm.max()}] mm does not fit uint16 at "
            f"depth_scale={depth_scale}; use a larger depth_scale"
        )
    with atomic_path(path) as tmp:  # fast zlib level: depth maps are written per image
        iio.imwrite(tmp, stored.astype(np.uint16), compress_level=1)


def write_mask(path: str | Path, mask: np.ndarray) -> None:
    """Writes a (H, W) bool mask as uint8 PNG with values 0 / 255 (as BOP's masks)."""
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, np.asarray(mask, bool).astype(np.uint8) * 255, compress_level=1)
