"""The valid range of a numeric setting, declared with its field (``bounded``) and read by
whoever checks a value: the CLI (:mod:`ncf.app.options`) and the run folder's test-time defaults.

A field without bounds must be finite and ≥ 0 (counts, sizes, lengths, angles, weights).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Bounds:
    """A closed or open interval of finite numbers."""

    low: float | None = 0.0
    """The least value (None: any)."""
    high: float | None = None
    """The largest value (None: any)."""
    above: bool = False
    """Values must exceed ``low`` (not equal it)."""
    below: bool = False
    """Values must stay under ``high`` (not equal it)."""

    def problem(self, value: float) -> str | None:
        """Why ``value`` is not a valid setting ("must be > 0, got -1"); None when it is."""
        if not math.isfinite(value):
            return f"must be a finite number, got {value}"
        low, high = self.low, self.high
        if self.above and self.below and low is not None and high is not None:
            return None if low < value < high else f"must lie in ({low:g}, {high:g}), got {value:g}"
        if low is not None and self.above and value <= low:
            return f"must be > {low:g}, got {value:g}"
        if low is not None and not self.above and value < low:
            return f"must be ≥ {low:g}, got {value:g}"
        if high is not None and self.below and value >= high:
            return f"must be < {high:g}, got {value:g}"
        if high is not None and not self.below and value > high:
            return f"must be ≤ {high:g}, got {value:g}"
        return None


NON_NEGATIVE = Bounds()
POSITIVE = Bounds(above=True)
SHARE = Bounds(high=1.0)
"""A share or probability, 0 to 1."""
OPEN_UNIT = Bounds(high=1.0, above=True, below=True)
"""Strictly between 0 and 1 (a probability that decides something)."""


def at_least(low: float, high: float | None = None) -> Bounds:
    return Bounds(low=low, high=high)


def bounded(default: Any, bounds: Bounds = NON_NEGATIVE, **metadata: Any) -> Any:
    """A dataclass field with ``default`` and its ``bounds`` (and other ``metadata``, e.g. the
    ``flag`` that names its command-line option when that is not ``--field-name``)."""
    return dataclasses.field(default=default, metadata={"bounds": bounds, **metadata})


def bounds_of(cls: type, name: str) -> Bounds:
    """The bounds of field ``name`` of dataclass ``cls`` (:data:`NON_NEGATIVE` when it
    declares none)."""
    (found,) = (f for f in dataclasses.fields(cls) if f.name == name)
    return found.metadata.get("bounds", NON_NEGATIVE)
