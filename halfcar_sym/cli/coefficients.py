"""``halfcar coefficients``: the characteristic polynomial coefficients of ``P`` and ``Q``.

``det A(s) = P(s) + g e^{-s tau} Q(s)``; the paper computed these in Maple
and did not print them.  Numeric values come from the generated kernel; the
symbolic forms were stored by the generator (no SymPy at run time).
"""

from __future__ import annotations

import argparse

from halfcar_sym.cli.common import add_json_option, add_model_options, model_and_params, print_json
from halfcar_sym.stability.coefficients import coefficients


def _print_poly(name: str, values: list[float], symbolic: tuple[str, ...] | None, power_name: str = "s") -> None:
    n = len(values) - 1
    print(f"{name}(s) coefficients, highest degree first:")
    for i, value in enumerate(values):
        print(f"  {power_name}^{n - i}: {value: .10e}")
        if symbolic is not None:
            print("      " + symbolic[i].replace("\n", "\n      "))


def run(args: argparse.Namespace) -> int:
    """Print the coefficients (or JSON)."""
    model, p = model_and_params(args)
    k = model.kernels
    result = coefficients(model, p).as_json()
    if args.json:
        if args.symbolic:
            result["symbolic"] = {
                "P": list(k.P_SYMBOLIC),
                "Q": list(k.Q_SYMBOLIC),
                "P_latex": list(k.P_LATEX),
                "Q_latex": list(k.Q_LATEX),
            }
        print_json(result)
        return 0
    print(f"model {model.name}: det A(s) = P(s) + g e^(-s tau) Q(s); g in {k.GAIN_UNIT}")
    print(f"degree of P: {k.DEGREE_P}, degree of Q: {k.DEGREE_Q}")
    _print_poly("P", result["P"], k.P_PRETTY if args.symbolic else None)
    _print_poly("Q", result["Q"], k.Q_PRETTY if args.symbolic else None)
    if args.symbolic:
        print("LaTeX:")
        for name, latex in (("P", k.P_LATEX), ("Q", k.Q_LATEX)):
            n = len(latex) - 1
            for i, text in enumerate(latex):
                print(f"  {name}_{{{n - i}}} = {text}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``coefficients`` to the subcommands."""
    parser = sub.add_parser("coefficients", help="characteristic polynomial coefficients of P and Q")
    add_model_options(parser)
    parser.add_argument("--symbolic", action="store_true", help="also print each coefficient symbolically (and LaTeX)")
    add_json_option(parser)
    parser.set_defaults(run=run)
