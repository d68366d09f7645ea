"""The README's results table (and the per-draw table of docs/results.md), generated from the
shipped runs' measured records in ``docs/results/demo_draws.json``, never typed by hand.

    .venv/bin/python scripts/results_table.py              # the README's table
    .venv/bin/python scripts/results_table.py --per-draw   # every draw (docs/results.md)
    .venv/bin/python scripts/results_table.py --update README.md --update docs/results.md

``--update FILE`` rewrites the block between ``<!-- results-table -->`` (or
``<!-- results-table per-draw -->``) and ``<!-- /results-table -->`` in FILE; ``tests/
test_readme.py`` checks that the files hold exactly what this prints. The records are the
four-draw AR values that ``experiments/demo_draws.sh`` measured (``ncf demo --test-seed S``, then
``experiments/demo_table.py``); a rerun of it gives the numbers to put there.
"""

from __future__ import annotations

import argparse
import json
import re
from decimal import ROUND_HALF_UP, Decimal
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "docs" / "results" / "demo_draws.json"
BAR = Decimal("1.3")
"""NCF ÷ BL-full at or above our bar is shown in bold (the paper's kind of margin)."""


def _round(value: Decimal, places: str) -> str:
    return str(value.quantize(Decimal(places), rounding=ROUND_HALF_UP))


def _dec(value: float) -> Decimal:
    return Decimal(str(value))


def _mean(values: list) -> Decimal:
    return sum((_dec(v) for v in values), Decimal(0)) / len(values)


def load(path: Path = RECORDS) -> dict:
    """The records: ``seeds``, ``methods`` and per object ``rows`` of per-draw AR values."""
    return json.loads(path.read_text(encoding="utf-8"))


def means(row: dict, methods: list[str]) -> dict[str, Decimal]:
    """Each method's mean AR over the draws: the recorded one (``experiments/demo_table.py``'s,
    from the unrounded draws), checked against the rounded draws' mean; else that mean."""
    out = {}
    for method in methods:
        computed = _mean(row[method])
        recorded = row.get("mean", {}).get(method)
        if recorded is not None and abs(_dec(recorded) - computed) > Decimal("0.0005"):
            raise ValueError(f"{row['object']}, {method}: mean {recorded} is not its draws'")
        out[method] = computed if recorded is None else _dec(recorded)
    return out


def ratio(row: dict, mean: dict[str, Decimal]) -> Decimal:
    """NCF ÷ BL-full, the ratio of the means: the recorded one, checked, or computed."""
    computed = mean["NCF"] / mean["BL-full"]
    recorded = row.get("mean NCF ÷ BL-full")
    # the recorded ratio is the unrounded means', to 2 decimals: within 0.01 of the rounded ones'
    if recorded is not None and abs(_dec(recorded) - computed) > Decimal("0.01"):
        raise ValueError(f"{row['object']}: ratio {recorded} is not its means' ({computed:.3f})")
    return computed if recorded is None else _dec(recorded)


def draw_ratios(row: dict) -> list[Decimal]:
    """NCF ÷ BL-full per draw: the recorded ones, checked, or from the rounded draws."""
    computed = [_dec(a) / _dec(b) for a, b in zip(row["NCF"], row["BL-full"], strict=True)]
    recorded = row.get("NCF ÷ BL-full")
    if recorded is None:
        return computed
    for r, c in zip(recorded, computed, strict=True):
        if abs(_dec(r) - c) > Decimal("0.01"):
            raise ValueError(f"{row['object']}: draw ratio {r} is not its draws' ({c:.3f})")
    return [_dec(r) for r in recorded]


GT_BOX_RATIO = ("NCF, GT boxes", "BL-full, GT boxes")
"""The ratio at equal (perfect) detection, where the records hold both."""


def summary_table(records: dict) -> str:
    """Per object: each method's mean AR over the draws (the best of the three methods from the
    image alone in bold), the methods through GT boxes, NCF ÷ BL-full (the ratio of the means;
    in bold at or above the bar) and, where the records have BL-full through GT boxes, the same
    ratio at equal detection."""
    seeds = " / ".join(str(s) for s in records["seeds"])
    methods = records["methods"]
    equal = all(m in methods for m in GT_BOX_RATIO)
    head = ["NCF ÷ BL-full", *(["NCF ÷ BL-full, GT boxes"] if equal else [])]
    lines = [f"| object (mean AR, seeds {seeds}) | " + " | ".join([*methods, *head]) + " |",
             "|" + "---|" * (len(methods) + len(head) + 1)]  # fmt: skip
    for row in records["rows"]:
        mean = means(row, methods)
        shown = {m: _round(v, "0.001") for m, v in mean.items()}
        best = max(("NCF", "BL-full", "BL-visib"), key=lambda m: shown[m])
        cells = [f"**{shown[m]}**" if m == best else shown[m] for m in methods]
        ratios = [ratio(row, mean)]
        if equal:
            ratios.append(mean[GT_BOX_RATIO[0]] / mean[GT_BOX_RATIO[1]])
        for value in ratios:
            text = f"{_round(value, '0.01')}×"
            cells.append(f"**{text}**" if value >= BAR else text)
        lines.append(f"| {row['object']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def per_draw_table(records: dict) -> str:
    """Every method's AR on every draw and the mean, and NCF ÷ BL-full per draw."""
    seeds = " / ".join(str(s) for s in records["seeds"])
    lines = [f"| object | method | AR (seed {seeds}) | mean |", "|---|---|---|---|"]
    for row in records["rows"]:
        mean = means(row, records["methods"])
        for method in records["methods"]:
            draws = " / ".join(f"{v:.3f}" for v in row[method])
            lines.append(f"| {row['object']} | {method} | {draws} | "
                         f"{_round(mean[method], '0.001')} |")  # fmt: skip
        ratios = " / ".join(f"{_round(r, '0.01')}×" for r in draw_ratios(row))
        lines.append(f"| {row['object']} | NCF ÷ BL-full | {ratios} | "
                     f"{_round(ratio(row, mean), '0.01')}× |")  # fmt: skip
    return "\n".join(lines)


def block(kind: str) -> re.Pattern:
    """The marked block of one table kind (``""`` or ``"per-draw"``) in a Markdown file."""
    tag = "results-table" + (f" {kind}" if kind else "")
    return re.compile(rf"(<!-- {tag} -->)\n(.*?)\n?(<!-- /results-table -->)", re.S)


def marked(text: str, kind: str) -> str | None:
    """The table between the markers of ``kind`` in ``text`` (None when there are none)."""
    found = block(kind).search(text)
    return found.group(2) if found else None


def update(path: Path, records: dict) -> bool:
    """Rewrites every marked table in ``path``; True when the file changed."""
    text = path.read_text(encoding="utf-8")
    new = text
    for kind, table in (("", summary_table(records)), ("per-draw", per_draw_table(records))):
        new = block(kind).sub(lambda m, t=table: f"{m.group(1)}\n{t}\n{m.group(3)}", new)
    if new != text:
        path.write_text(new, encoding="utf-8")
    return new != text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=Path, default=RECORDS, help="the records JSON")
    parser.add_argument("--per-draw", action="store_true", help="every draw, not the means")
    parser.add_argument("--update", type=Path, action="append", default=[],
                        help="rewrite the marked tables in this Markdown file")  # fmt: skip
    args = parser.parse_args()
    records = load(args.records)
    if args.update:
        for path in args.update:
            print(f"{path}: {'updated' if update(path, records) else 'unchanged'}")
        return
    print(per_draw_table(records) if args.per_draw else summary_table(records))


if __name__ == "__main__":
    main()
