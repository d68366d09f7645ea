"""Per-object AR of every demo method over several demo draws, and NCF's ratio to BL-full:
the numbers of the README's results table, read from the draws' evaluations.

    experiments/demo_draws.sh                       # the four draws (seeds 12, 5, 7, 9)
    .venv/bin/python experiments/demo_table.py outputs/demo outputs/demo5 outputs/demo7 \\
        outputs/demo9

Each folder is an ``ncf demo --out DIR [--test-seed S]`` folder; a method's per-object AR is
read from ``eval/<method>-own-objects/per_object.json`` (every object it has a model for), or
``eval/<method>/per_object.json`` where the two sets are the same.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

METHODS = {
    "NCF": "ncf", "BL-full": "bl-full", "BL-visib": "bl-visib", "NCF, GT boxes": "ncf-gt-boxes",
}
NAMES = {"1": "pebble", "2": "box", "3": "can", "4": "ruler"}


def per_object_ar(demo: Path, slug: str) -> dict[str, float]:
    """obj_id → AR of one method on one draw ({} when the method did not run there)."""
    for folder in (demo / "eval" / f"{slug}-own-objects", demo / "eval" / slug):
        if (folder / "per_object.json").is_file():
            rows = json.loads((folder / "per_object.json").read_text(encoding="utf-8"))
            return {str(row["obj_id"]): float(row["ar"]) for row in rows}
    return {}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", nargs="+", type=Path, help="ncf demo --out folders")
    args = parser.parse_args()
    table = {m: [per_object_ar(d, slug) for d in args.demos] for m, slug in METHODS.items()}
    draws = " / ".join(d.name for d in args.demos)
    print(f"| object | method | AR ({draws}) | mean |")
    print("|---|---|---|---|")
    for obj_id, name in NAMES.items():
        for method, draws_ar in table.items():
            values = [ar.get(obj_id) for ar in draws_ar]
            if all(v is None for v in values):
                continue
            shown = " / ".join("—" if v is None else f"{v:.3f}" for v in values)
            known = [v for v in values if v is not None]
            print(f"| {name} | {method} | {shown} | {sum(known) / len(known):.3f} |")
        both = zip(table["NCF"], table["BL-full"], strict=True)
        pairs = [(ncf[obj_id], full[obj_id]) for ncf, full in both
                 if obj_id in ncf and obj_id in full]  # fmt: skip
        if pairs and sum(b for _, b in pairs) > 0:
            ratios = " / ".join(f"{a / b:.2f}×" if b else "—" for a, b in pairs)
            mean = sum(a for a, _ in pairs) / sum(b for _, b in pairs)
            print(f"| {name} | NCF / BL-full (draws with both) | {ratios} | {mean:.2f}× |")


if __name__ == "__main__":
    main()
