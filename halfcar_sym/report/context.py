"""What every report section shares: one model's state, its summary rows, its figures."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from halfcar_sym.core.io import save_figure
from halfcar_sym.core.loader import Model
from halfcar_sym.report.claims import Claim, Source
from halfcar_sym.response.optimise import OptimumResult


def cli_number(value: float) -> str:
    """A float as a command-line argument that parses back to the same value."""
    return repr(float(value))


@dataclass
class Context:
    """One model's report state: where figures go, the summary rows so far, the optima found."""

    model: Model
    p: np.ndarray
    folder: Path
    claims: list[Claim] = field(default_factory=list)
    optima: dict[str, OptimumResult] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.model.name

    def argv(self, command: str, *args: str) -> tuple[str, ...]:
        """The ``halfcar`` arguments of a command on this model, with ``--json``."""
        return (command, "--model", self.name, *args, "--json")

    def claim(self, claim: str, paper_text: str, ours: str, reproduced: bool, why: str, sources: list[Source]) -> None:
        verdict = "reproduced" if reproduced else "differs"
        self.claims.append(Claim(self.name, claim, paper_text, ours, verdict, why, sources))

    def save(self, fig: object, stem: str) -> str:
        """Save a figure as ``<model>-<stem>.png`` in the report folder; its file name."""
        name = f"{self.name}-{stem}.png"
        save_figure(fig, self.folder / name)
        return name
