"""The real-image gap as tables, from the folders ``ncf evaluate`` wrote: for each row (a method
through a box source), AR on the real images and on held-out renders of its training
distribution, their ratio, and on the real images AR per object and per visible fraction;
``--ratio A B`` adds row A's AR over row B's (e.g. NCF over BL-full at equal detection).

    .venv/bin/python experiments/gap_report.py \\
        --row "NCF, detector" EVAL/ncf_lmo-test EVAL/ncf_lmosynth-test-synth \\
        --row "NCF, GT boxes" EVAL/ncfgt_lmo-test EVAL/ncfgt_lmosynth-test-synth \\
        [--ratio "NCF, detector" "BL-full, detector"] [--out gap.md]

A renders folder may be ``-`` (none). ``experiments/lmo_gap.sh`` runs the estimates and
evaluations and then this.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

LMO_NAMES = {1: "ape", 5: "can", 6: "cat", 8: "driller", 9: "duck", 10: "egg box", 11: "glue",
             12: "hole punch"}  # fmt: skip
"""LM-O's object names (BOP's ``lm`` models), for the per-object table."""


def read(folder: Path) -> dict:
    """scores_bop19.json, per_object.json and per_visibility.json of an ``ncf evaluate``
    folder."""
    names = ("scores_bop19", "per_object", "per_visibility")
    out = {}
    for name in names:
        path = folder / f"{name}.json"
        if not path.is_file():
            raise SystemExit(f"error: {path}: not found (an ncf evaluate folder?)")
        out[name] = json.loads(path.read_text())
    return out


def ar(scores: dict) -> float:
    """The BOP'19 AR of an evaluation: with VSD its mean of three, else MSSD's and MSPD's."""
    return scores.get("bop19_average_recall", scores["average_recall_mssd_mspd"])


def overall(rows: list[tuple[str, dict, dict | None]]) -> str:
    lines = ["| method, boxes | AR real (MSSD / MSPD) | AR renders (MSSD / MSPD) "
             "| renders / real |", "|---|---|---|---|"]  # fmt: skip
    for label, real, synth in rows:
        r = real["scores_bop19"]
        cells = [f"{ar(r):.3f} ({r['bop19_average_recall_mssd']:.3f} / "
                 f"{r['bop19_average_recall_mspd']:.3f})"]  # fmt: skip
        if synth is None:
            cells += ["—", "—"]
        else:
            s = synth["scores_bop19"]
            cells.append(f"{ar(s):.3f} ({s['bop19_average_recall_mssd']:.3f} / "
                         f"{s['bop19_average_recall_mspd']:.3f})")  # fmt: skip
            cells.append(f"{ar(s) / ar(r):.1f}×" if ar(r) > 0 else "∞")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def breakdown(rows: list[tuple[str, dict, dict | None]], part: str, key: str,
              name=lambda value: value) -> str:  # fmt: skip
    """AR on the real images per ``key`` of ``part`` (per_object or per_visibility), one column
    per row."""
    first = rows[0][1][part]
    head = f"| {key} | instances | " + " | ".join(label for label, _, _ in rows) + " |"
    lines = [head, "|" + "---|" * (len(rows) + 2)]
    for i, entry in enumerate(first):
        cells = [f"{real[part][i]['ar']:.3f}" for _, real, _ in rows]
        lines.append(f"| {name(entry[key])} | {entry['instances']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--row", nargs=3, action="append", required=True,
                        metavar=("LABEL", "REAL_EVAL", "RENDERS_EVAL"))  # fmt: skip
    parser.add_argument("--ratio", nargs=2, action="append", default=[],
                        metavar=("LABEL_A", "LABEL_B"))  # fmt: skip
    parser.add_argument("--out", type=Path, help="markdown file (default: print)")
    args = parser.parse_args()
    rows = [(label, read(Path(real)), None if synth == "-" else read(Path(synth)))
            for label, real, synth in args.row]  # fmt: skip
    by_label = {label: real for label, real, _ in rows}

    def object_name(obj_id) -> str:
        return f"{obj_id} {LMO_NAMES.get(int(obj_id), '')}".strip() if obj_id != "all" else "all"

    parts = ["## AR, real and rendered\n", overall(rows)]
    for a, b in args.ratio:
        missing = [label for label in (a, b) if label not in by_label]
        if missing:
            raise SystemExit(f"error: --ratio: no row {missing[0]!r}")
        num, den = ar(by_label[a]["scores_bop19"]), ar(by_label[b]["scores_bop19"])
        parts.append(f"\n{a} / {b} on the real images: "
                     + (f"{num / den:.2f}×\n" if den > 0 else "∞ (the second is 0)\n"))
    parts += ["\n## AR per object, real images\n",
              breakdown(rows, "per_object", "obj_id", object_name),
              "\n## AR per visible fraction, real images\n",
              breakdown(rows, "per_visibility", "visibility")]  # fmt: skip
    text = "".join(parts)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
        print(f"wrote {args.out}")
    else:
        print(text, end="")


if __name__ == "__main__":
    main()
