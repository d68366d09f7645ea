"""A run's training records: log.csv and val.csv, a header and then one row per logged step."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def rows_up_to(text: str, step: int) -> str:
    """The text of a log.csv / val.csv without its rows past ``step`` (the header kept)."""
    lines = text.splitlines()
    kept = lines[:1] + [line for line in lines[1:] if float(line.split(",")[0]) <= step]
    return "\n".join(kept) + "\n" if kept else ""


def append_csv(path: Path, row: dict[str, Any]) -> None:
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as f:
        if new:
            f.write(",".join(row) + "\n")
        f.write(
            ",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row.values()) + "\n"
        )


def read_csv(path: Path) -> list[dict[str, float]]:
    """The rows of a log.csv / val.csv as numbers ([] when absent)."""
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8").strip().splitlines()
    if len(lines) < 2:
        return []
    keys = lines[0].split(",")
    return [dict(zip(keys, (float(v) for v in line.split(",")), strict=True)) for line in lines[1:]]
