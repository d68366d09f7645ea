"""AR of one object against its visible fraction, NCF beside both baselines, pooled over draws:
whether a method's lead (or deficit) on an object comes from occluded instances or from all.

    .venv/bin/python experiments/object_visibility.py 2 outputs/demo outputs/demo5 \\
        outputs/demo7 outputs/demo9

Each folder is an ``ncf demo --out DIR [--test-seed S]`` folder (its data/ and results/). The
object's targets of each draw are evaluated alone (``ncf evaluate`` with a targets file of that
object) and the per-visibility rows pooled into three bands, weighted by their instance counts
(a recall over the band's instances, exactly).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from ncf.bop import load_targets
from ncf.bop.targets import save_targets
from ncf.errors import DataError
from ncf.eval.evaluate import evaluate

BANDS = (("visible < 0.5", 0.0, 0.5), ("0.5–0.9", 0.5, 0.9), ("≥ 0.9", 0.9, 1.01))
METHODS = {"NCF": "ncf", "BL-full": "blfull", "BL-visib": "blvisib"}


def draw_rows(demo: Path, obj_id: int, results_stem: str) -> list[dict]:
    """Per-visibility rows of the object on one demo draw, from RESULTS_STEM_demo-SPLIT.csv."""
    found = sorted((demo / "results").glob(f"{results_stem}_demo-*.csv"))
    if not found:
        raise DataError(demo / "results", None, f"no {results_stem}_demo-*.csv")
    results = found[0]
    split = results.stem.split("_demo-", 1)[1]
    targets = [
        t for t in load_targets(demo / "data" / f"{split}_targets_bop19.json") if t.obj_id == obj_id
    ]
    if not targets:
        raise DataError(demo / "data" / f"{split}_targets_bop19.json", None, f"no obj {obj_id}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "targets.json"
        save_targets(path, targets)
        return evaluate(demo / "data", split, results, path).per_visibility


def pooled(rows: list[dict], lo: float, hi: float) -> tuple[int, float]:
    """(instances, AR) of the visibility bins whose lower edge lies in [lo, hi)."""
    chosen = [r for r in rows if lo <= float(r["visibility"].split("-")[0]) < hi]
    count = sum(r["instances"] for r in chosen)
    return count, sum(r["instances"] * r["ar"] for r in chosen) / max(count, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("obj_id", type=int)
    parser.add_argument("demos", type=Path, nargs="+", help="ncf demo --out folders")
    args = parser.parse_args()
    rows = {name: [] for name in METHODS}
    try:
        for demo in args.demos:
            for name, stem in METHODS.items():
                rows[name] += draw_rows(demo, args.obj_id, stem)
    except DataError as error:
        parser.exit(2, f"error: {error}\n")
    print(f"obj {args.obj_id}, {len(args.demos)} draws: AR (instances)")
    print("| band | " + " | ".join(METHODS) + " |")
    print("|---|" + "---|" * len(METHODS))
    for band, lo, hi in (*BANDS, ("all", 0.0, 1.01)):
        cells = [pooled(rows[name], lo, hi) for name in METHODS]
        print(f"| {band} | " + " | ".join(f"{ar:.3f} ({n})" for n, ar in cells) + " |")


if __name__ == "__main__":
    main()
