"""Per-object AR of every demo method over several demo draws, and NCF's ratio to BL-full:
the numbers of the README's results table, read from the draws' evaluations.

    experiments/demo_draws.sh                       # the four draws (seeds 12, 5, 7, 9)
    .venv/bin/python experiments/demo_table.py outputs/demo outputs/demo5 outputs/demo7 \\
        outputs/demo9 [--records docs/results/demo_draws.json]

``--records FILE`` also writes the draws' values as the records that ``scripts/results_table.py``
turns into the README's table (keeping FILE's notes and texts where it exists).

Each folder is an ``ncf demo --out DIR [--test-seed S]`` folder; a method's per-object AR is
read from ``eval/<method>-own-objects/per_object.json`` (every object it has a model for), or
``eval/<method>/per_object.json`` where the two sets are the same.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

METHODS = {
    "NCF": "ncf", "BL-full": "bl-full", "BL-visib": "bl-visib", "NCF, GT boxes": "ncf-gt-boxes",
    "BL-full, GT boxes": "bl-full-gt-boxes", "BL-visib, GT boxes": "bl-visib-gt-boxes",
}
HIDDEN = 0.2
"""The visible fraction below which an instance counts as mostly hidden (the occlusion table)."""
NAMES = {"1": "pebble", "2": "box", "3": "can", "4": "ruler"}


def evaluation_rows(demo: Path, slug: str, name: str) -> list[dict] | None:
    """The rows of one method's ``name`` (per_object.json, per_visibility.json) on one draw:
    from its evaluation on its own objects where there is one, else on all (None when the
    method did not run there)."""
    for folder in (demo / "eval" / f"{slug}-own-objects", demo / "eval" / slug):
        if (folder / name).is_file():
            return json.loads((folder / name).read_text(encoding="utf-8"))
    return None


def per_object_ar(demo: Path, slug: str) -> dict[str, float]:
    """obj_id → AR of one method on one draw ({} when the method did not run there)."""
    rows = evaluation_rows(demo, slug, "per_object.json") or []
    return {str(row["obj_id"]): float(row["ar"]) for row in rows}


def visibility_ar(demo: Path, slug: str) -> tuple[dict[str, float], dict[str, int]] | None:
    """({"hidden", "seen"}: AR, {...}: instances) of one method on one draw, the per-visibility
    bins below and above :data:`HIDDEN` pooled by instances (None when it did not run)."""
    rows = evaluation_rows(demo, slug, "per_visibility.json")
    if rows is None:
        return None
    sums, counts = {"hidden": 0.0, "seen": 0.0}, {"hidden": 0, "seen": 0}
    for row in rows:
        high = float(str(row["visibility"]).split("-")[1])
        part = "hidden" if high <= HIDDEN + 1e-9 else "seen"
        sums[part] += float(row["ar"]) * int(row["instances"])
        counts[part] += int(row["instances"])
    return {k: sums[k] / counts[k] if counts[k] else float("nan") for k in sums}, counts


def occlusion_table(demos: list[Path]) -> str:
    """Each method's AR on the instances below and above :data:`HIDDEN` visible, pooled over
    the draws by instances: whether NCF's lead under occlusion holds at equal detection."""
    lines = [f"| method | AR, visible < {HIDDEN} | instances | AR, visible ≥ {HIDDEN} "
             "| instances |", "|---|---|---|---|---|"]  # fmt: skip
    for method, slug in METHODS.items():
        found = [v for v in (visibility_ar(d, slug) for d in demos) if v is not None]
        if not found:
            continue
        cells = []
        for part in ("hidden", "seen"):
            count = sum(c[part] for _, c in found)
            total = sum(a[part] * c[part] for a, c in found if c[part])
            cells += [f"{total / count:.3f}" if count else "—", str(count)]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def overall_ar(demo: Path, slug: str) -> float | None:
    """A method's AR over every target of one draw (``ncf demo``'s method table)."""
    path = demo / "eval" / slug / "scores_bop19.json"
    if not path.is_file():
        return None
    return float(json.loads(path.read_text(encoding="utf-8"))["bop19_average_recall"])


def records(demos: list[Path], seeds: list[int], old: dict) -> dict:
    """The records of scripts/results_table.py: per object (and all four) each method's AR per
    draw (3 decimals), its mean over the draws and NCF ÷ BL-full, from the unrounded values."""
    notes = {row.get("obj_id"): row for row in old.get("rows", [])}
    methods = [m for m, slug in METHODS.items() if all(per_object_ar(d, slug) for d in demos)]
    rows = []
    for obj_id, name in [*NAMES.items(), (None, None)]:
        known = notes.get(None if obj_id is None else int(obj_id), {})
        values = {m: [overall_ar(d, METHODS[m]) if obj_id is None
                      else per_object_ar(d, METHODS[m])[obj_id] for d in demos]
                  for m in methods}  # fmt: skip
        row = {"object": known.get("object", name),
               "obj_id": None if obj_id is None else int(obj_id)}
        if "note" in known:
            row["note"] = known["note"]
        row.update({m: [round(v, 3) for v in values[m]] for m in methods})
        mean = {m: sum(values[m]) / len(demos) for m in methods}
        row["mean"] = {m: round(v, 3) for m, v in mean.items()}
        if obj_id is not None:
            row["NCF ÷ BL-full"] = [round(a / b, 2) for a, b in
                                    zip(values["NCF"], values["BL-full"], strict=True)]  # fmt: skip
        row["mean NCF ÷ BL-full"] = round(mean["NCF"] / mean["BL-full"], 2)
        rows.append(row)
    return {**{k: v for k, v in old.items() if k not in ("seeds", "methods", "rows")},
            "seeds": seeds, "methods": methods, "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("demos", nargs="+", type=Path, help="ncf demo --out folders")
    parser.add_argument("--records", type=Path, help="write the records JSON here")
    parser.add_argument("--seeds", default="12,5,7,9", help="the draws' test seeds, in order")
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
    print()
    print(occlusion_table(args.demos))
    if args.records:
        old = json.loads(args.records.read_text(encoding="utf-8")) if args.records.is_file() else {}
        new = records(args.demos, [int(s) for s in args.seeds.split(",")], old)
        text = json.dumps(new, indent=2, ensure_ascii=False)
        # lists of numbers on one line, as the file is read
        text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]",
                      lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]",
                      text)  # fmt: skip
        args.records.write_text(text + "\n", encoding="utf-8")
        print(f"wrote {args.records}")


if __name__ == "__main__":
    main()
