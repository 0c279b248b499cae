"""What the summary table is made of: a claim, the paper's word, ours, a verdict, and where ours comes from.

Every number in "ours" is a value some ``halfcar ... --json`` command prints;
``Source`` names the command and the path into its JSON, so the report can be
checked against the commands themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Source:
    """A number quoted in the summary: the command (argv after ``halfcar``), the JSON path, the value."""

    argv: tuple[str, ...]
    path: tuple[str | int, ...]
    value: float | int | bool | None

    def as_json(self) -> dict[str, Any]:
        return {"command": ["halfcar", *self.argv], "path": list(self.path), "value": self.value}


@dataclass
class Claim:
    """One row of the summary table."""

    model: str
    claim: str
    paper: str
    ours: str
    verdict: str  # "reproduced" or "differs"
    why: str
    sources: list[Source] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "claim": self.claim,
            "paper": self.paper,
            "ours": self.ours,
            "verdict": self.verdict,
            "why": self.why,
            "sources": [s.as_json() for s in self.sources],
        }


def lookup(data: Any, path: tuple[str | int, ...]) -> Any:
    """Follow ``path`` (keys and indices) into parsed JSON."""
    for key in path:
        data = data[key]
    return data
