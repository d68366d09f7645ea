"""Photographs and surface textures for ``ncf synth`` from Debian's packages, fetched into ncf's
cache (``ncf photos``, ``make photos``); never committed, never needed by the tests or the demo.

Each package is downloaded with ``apt-get download`` (no installation, no root), unpacked with
``dpkg-deb``, and its images (JPEG, PNG, WebP, TGA, also inside Quake-style ``.pk3`` archives)
are written as JPEG files, at most :data:`MAX_SIDE` pixels on their longer side, into
``DEST/PACKAGE/``, beside the package's ``copyright`` file: its licence terms travel with the
images. ``ncf synth --backgrounds DEST`` then draws background crops and textures from them.
"""

from __future__ import annotations

import io
import shutil
import subprocess
import tempfile
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ncf.bop.files import atomic_path
from ncf.cache import cache_folder
from ncf.errors import DataError


@dataclass(frozen=True)
class PhotoPackage:
    name: str
    kind: str
    """photographs (wallpapers) or textures (surfaces)."""
    licence: str
    """As its Debian copyright file states it (the file is copied beside the images)."""


PACKAGES = (
    PhotoPackage("mate-backgrounds", "photographs", "GPL-2+ and CC BY-SA 3.0, per image"),
    PhotoPackage("gnome-backgrounds", "photographs", "CC BY-SA 2.0 / 3.0 and CC BY 2.0, per image"),
    PhotoPackage("openarena-081-textures", "textures", "GPL-2+"),
)
MAX_SIDE = 1024
MIN_SIDE = 64
"""Smaller images (icons, thumbnails) are left out."""
SUFFIXES = {".jpg", ".jpeg", ".png", ".webp", ".tga"}


def photos_folder() -> Path:
    """The default destination: ``photos`` in ncf's cache folder."""
    return cache_folder() / "photos"


def fetch(dest: Path, packages: tuple[PhotoPackage, ...] = PACKAGES,
          say: Callable[[str], None] = lambda line: None) -> dict[str, int]:  # fmt: skip
    """Downloads and unpacks ``packages`` and writes their images into ``dest``; returns the
    number of images per package. A package already in ``dest`` (its copyright file written
    last) is kept. DataError when apt-get or dpkg-deb is missing or a download fails."""
    for tool in ("apt-get", "dpkg-deb"):
        if shutil.which(tool) is None:
            raise DataError(tool, None, "not found: the photo packages come from Debian's apt")
    counts = {}
    for package in packages:
        folder = Path(dest) / package.name
        if (folder / "copyright").is_file():
            counts[package.name] = sum(1 for _ in folder.glob("*.jpg"))
            continue
        say(f"{package.name}: downloading ({package.kind}, {package.licence})")
        with tempfile.TemporaryDirectory() as tmp:
            done = subprocess.run(["apt-get", "download", package.name], cwd=tmp,
                                  capture_output=True, text=True)  # fmt: skip
            debs = sorted(Path(tmp).glob("*.deb"))
            if done.returncode != 0 or not debs:
                why = (done.stderr.strip().splitlines() or ["no .deb written"])[-1]
                raise DataError(f"apt-get download {package.name}", None, why)
            tree = Path(tmp) / "tree"
            subprocess.run(["dpkg-deb", "-x", str(debs[0]), str(tree)], check=True)
            counts[package.name] = collect_images(tree, folder)
            copyright_file = tree / "usr" / "share" / "doc" / package.name / "copyright"
            with atomic_path(folder / "copyright") as out:
                shutil.copyfile(copyright_file, out)
        say(f"{package.name}: {counts[package.name]} images in {folder}")
    return counts


def collect_images(tree: Path, dest: Path) -> int:
    """Writes every image under ``tree`` (and in its .pk3 archives) of at least
    :data:`MIN_SIDE` pixels as ``dest/NAME.jpg``, scaled to at most :data:`MAX_SIDE`; returns
    how many."""
    dest.mkdir(parents=True, exist_ok=True)
    count = 0
    for path in sorted(p for p in tree.rglob("*") if p.is_file()):
        if path.suffix.lower() in SUFFIXES:
            count += _write(path.read_bytes(), path.suffix, dest, path.relative_to(tree))
        elif path.suffix.lower() == ".pk3":
            with zipfile.ZipFile(path) as archive:
                for member in sorted(archive.namelist()):
                    if Path(member).suffix.lower() in SUFFIXES:
                        name = path.relative_to(tree) / member
                        count += _write(archive.read(member), Path(member).suffix, dest, name)
    return count


def _write(data: bytes, suffix: str, dest: Path, name: Path) -> int:
    image = _decode(data, suffix)
    if image is None or min(image.shape[:2]) < MIN_SIDE:
        return 0
    scale = MAX_SIDE / max(image.shape[:2])
    if scale < 1:
        size = (round(image.shape[1] * scale), round(image.shape[0] * scale))
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    target = dest / ("_".join(name.with_suffix("").parts) + ".jpg")
    ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 92])
    if not ok:
        return 0
    with atomic_path(target) as out:
        out.write_bytes(encoded.tobytes())
    return 1


def _decode(data: bytes, suffix: str) -> np.ndarray | None:
    """BGR uint8, or None for an image neither OpenCV nor Pillow (TGA) reads."""
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None and suffix.lower() == ".tga":
        from PIL import Image

        try:
            rgb = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
        except OSError:
            return None
        image = np.ascontiguousarray(rgb[..., ::-1])
    return image
