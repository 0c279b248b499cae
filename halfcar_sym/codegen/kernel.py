"""One kernel function: arguments, assignments and their common subexpressions."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import sympy as sp

from halfcar_sym.codegen.printer import KernelPrinter

INDENT = "    "
#: Longest generated line wanted (characters); a longer expression is broken before a + or -.
WIDTH = 100


@dataclass
class Kernel:
    """A function built from ``lhs = expression`` lines: ``@njit(cache=True)``, or plain Python if not ``jit``.

    ``stages`` are groups of assignments; a later stage may use the names a
    former one assigns (e.g. polynomial coefficients, then a Horner form in
    them).  Each stage is printed by SymPy after a common-subexpression
    elimination, temporaries numbered ``x0, x1, ...`` across stages.
    ``inputs`` are the reads of the parameters (``Lf = p[0]``); ``before`` and
    ``after`` are literal lines (allocations, return).
    A kernel that runs once per analysis, from Python only, is plain Python
    (``jit=False``): numba would spend a second compiling what runs in microseconds.
    """

    name: str
    args: tuple[str, ...]
    doc: str
    stages: list[list[tuple[str, sp.Expr]]] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)
    before: list[str] = field(default_factory=list)
    after: list[str] = field(default_factory=list)
    jit: bool = True

    def render(self, printer: KernelPrinter) -> str:
        """Source text of the function: its inputs, intermediate terms and outputs, each under a comment."""
        lines = ["@njit(cache=True)"] if self.jit else []
        lines += [f"def {self.name}({', '.join(self.args)}):", f'{INDENT}"""{self.doc}"""']
        if self.inputs:
            lines += [f"{INDENT}# inputs"] + [INDENT + line for line in self.inputs]
        lines += [INDENT + line for line in self.before]
        temporaries = sp.numbered_symbols("x")
        for number, stage in enumerate(self.stages, 1):
            exprs = [sp.sympify(e) for _, e in stage]
            temps, reduced = sp.cse(exprs, symbols=temporaries, order="canonical")
            if temps:
                lines.append(f"{INDENT}# intermediate terms ({len(temps)})")
            for sym, expr in temps:
                lines += wrap(f"{INDENT}{sym} = ", printer.doprint(expr))
            last = number == len(self.stages)
            lines.append(f"{INDENT}# outputs" if last else f"{INDENT}# coefficients ({len(stage)})")
            for (lhs, _), expr in zip(stage, reduced):
                text = repr(float(expr)) if expr.is_Number else printer.doprint(expr)
                lines += wrap(f"{INDENT}{lhs} = ", text)
        lines += [INDENT + line for line in self.after]
        return "\n".join(lines) + "\n"


def wrap(start: str, text: str, width: int = WIDTH) -> list[str]:
    """``start + text`` as lines of at most about ``width`` characters, broken before a `` + `` or `` - ``.

    The expression is put in parentheses and only whitespace changes, so
    Python evaluates exactly the same operations in the same order.
    """
    if len(start) + len(text) <= width:
        return [start + text]
    pieces = re.split(r" (?=[+-] )", text)
    indent = " " * (len(start) - len(start.lstrip()) + 2 * len(INDENT))
    lines, line = [start + "("], indent + pieces[0]
    for piece in pieces[1:]:
        if len(line) + 1 + len(piece) > width:
            lines.append(line)
            line = indent + piece
        else:
            line += " " + piece
    lines.append(line)
    lines.append(start[: len(start) - len(start.lstrip())] + ")")
    return lines
