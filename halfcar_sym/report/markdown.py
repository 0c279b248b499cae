"""Small Markdown builders for the report: tables, number formatting."""

from __future__ import annotations

import math
from collections.abc import Sequence


def num(value: float | None, digits: int = 4) -> str:
    """A number with ``digits`` significant figures (``-`` for missing), no locale, stable text."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if value == 0:
        return "0"
    magnitude = abs(value)
    if 1e-3 <= magnitude < 1e6:
        decimals = max(digits - 1 - int(math.floor(math.log10(magnitude))), 0)
        return f"{value:.{decimals}f}"
    return f"{value:.{digits - 1}e}"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|").replace("\n", " ") for c in cells) + " |"

    out = [line(header), "|" + "|".join("---" for _ in header) + "|"]
    out += [line(r) for r in rows]
    return "\n".join(out) + "\n"


def interval(lo: float | None, hi: float | None, digits: int = 6) -> str:
    """``(lo, hi)`` with infinite ends written as such."""
    left = "-inf" if lo is None else num(lo, digits)
    right = "+inf" if hi is None else num(hi, digits)
    return f"({left}, {right})"
