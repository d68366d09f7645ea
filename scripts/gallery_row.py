"""One row of the demo report's gallery as a single PNG (the README's picture).

    .venv/bin/python scripts/gallery_row.py outputs/demo/gallery/000000_000002_01 \
        docs/demo_gallery.png

Puts side by side, at one height: the input, NCF's pose overlay, its correspondences, the
reconstructed surface from the camera and turned, and the baselines' overlays (those present).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

ORDER = ("input.png", "overlay.png", "correspondences.png", "mesh_camera.png", "mesh_novel.png",
         "overlay_bl-full.png", "overlay_bl-visib.png")  # fmt: skip


def gallery_row(folder: Path, height: int = 240, gap: int = 4) -> Image.Image:
    """The row's pictures scaled to ``height`` pixels, ``gap`` white pixels apart."""
    pictures = [Image.open(folder / name).convert("RGB") for name in ORDER
                if (folder / name).is_file()]  # fmt: skip
    if not pictures:
        raise SystemExit(f"error: {folder}: no gallery pictures")
    scaled = [p.resize((round(p.width * height / p.height), height)) for p in pictures]
    width = sum(p.width for p in scaled) + gap * (len(scaled) - 1)
    row = Image.fromarray(np.full((height, width, 3), 255, np.uint8))
    x = 0
    for picture in scaled:
        row.paste(picture, (x, 0))
        x += picture.width + gap
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="a gallery folder of report.html")
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--height", type=int, default=240)
    args = parser.parse_args()
    gallery_row(args.folder, args.height).save(args.out, optimize=True)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
