"""One kernel function: arguments, assignments and their common subexpressions."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from halfcar_sym.codegen.printer import KernelPrinter

INDENT = "    "


@dataclass
class Kernel:
    """A function built from ``lhs = expression`` lines: ``@njit(cache=True)``, or plain Python if not ``jit``.

    ``stages`` are groups of assignments; a later stage may use the names a
    former one assigns (e.g. polynomial coefficients, then a Horner form in
    them).  Each stage is printed by SymPy after a common-subexpression
    elimination, temporaries numbered ``x0, x1, ...`` across stages.
    ``before`` and ``after`` are literal lines (allocations, return).
    A kernel that runs once per analysis, from Python only, is plain Python
    (``jit=False``): numba would spend a second compiling what runs in microseconds.
    """

    name: str
    args: tuple[str, ...]
    doc: str
    stages: list[list[tuple[str, sp.Expr]]] = field(default_factory=list)
    before: list[str] = field(default_factory=list)
    after: list[str] = field(default_factory=list)
    jit: bool = True

    def render(self, printer: KernelPrinter) -> str:
        """Source text of the function."""
        lines = ["@njit(cache=True)"] if self.jit else []
        lines += [f"def {self.name}({', '.join(self.args)}):", f'{INDENT}"""{self.doc}"""']
        lines += [INDENT + line for line in self.before]
        temporaries = sp.numbered_symbols("x")
        for stage in self.stages:
            exprs = [sp.sympify(e) for _, e in stage]
            temps, reduced = sp.cse(exprs, symbols=temporaries, order="canonical")
            for sym, expr in temps:
                lines.append(f"{INDENT}{sym} = {printer.doprint(expr)}")
            for (lhs, _), expr in zip(stage, reduced):
                text = repr(float(expr)) if expr.is_Number else printer.doprint(expr)
                lines.append(f"{INDENT}{lhs} = {text}")
        lines += [INDENT + line for line in self.after]
        return "\n".join(lines) + "\n"
