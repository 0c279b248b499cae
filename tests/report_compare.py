"""Compare two reproduction reports: Markdown text identical, every number of ``summary.json`` equal to ``rtol``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def _walk(a: Any, b: Any, where: str, rtol: float, found: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                found.append(f"{where}.{key}: only in {'the first' if key in a else 'the second'}")
            else:
                _walk(a[key], b[key], f"{where}.{key}", rtol, found)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            found.append(f"{where}: {len(a)} entries against {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _walk(x, y, f"{where}[{i}]", rtol, found)
    elif any(isinstance(x, bool | str) or x is None for x in (a, b)):
        if a != b:
            found.append(f"{where}: {a!r} against {b!r}")
    elif isinstance(a, int | float) and isinstance(b, int | float):
        if not (a == b or math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)):
            found.append(f"{where}: {a!r} against {b!r}")
    elif a != b:
        found.append(f"{where}: {a!r} against {b!r}")


def report_differences(first: str | Path, second: str | Path, rtol: float = 1e-12) -> list[str]:
    """What differs between two report folders: the README text line by line, and summary.json's values."""
    first, second = Path(first), Path(second)
    found: list[str] = []
    text_a = (first / "README.md").read_text().splitlines()
    text_b = (second / "README.md").read_text().splitlines()
    if len(text_a) != len(text_b):
        found.append(f"README.md: {len(text_a)} lines against {len(text_b)}")
    found += [f"README.md line {i + 1}: {x!r} against {y!r}" for i, (x, y) in enumerate(zip(text_a, text_b)) if x != y]
    summary_a = json.loads((first / "summary.json").read_text())
    summary_b = json.loads((second / "summary.json").read_text())
    _walk(summary_a, summary_b, "summary", rtol, found)
    names_a = sorted(p.name for p in first.iterdir())
    names_b = sorted(p.name for p in second.iterdir())
    if names_a != names_b:
        found.append(f"files: {names_a} against {names_b}")
    return found
