"""``halfcar routh``: Routh-Hurwitz at ``tau = 0`` on ``P(s) + g Q(s)`` with ``g`` symbolic.

Prints the Routh array (each entry a rational function of ``g``), the
stability conditions and the exact interval(s) of stable ``g`` with the
condition that bounds each end.  JSON: ``{"intervals": [[lo, hi], ...], ...}``
with ``null`` for an unbounded end.
"""

from __future__ import annotations

import argparse

from halfcar_sym.cli.common import add_json_option, add_model_options, model_and_params, print_json
from halfcar_sym.stability.routh import IntervalEnd, format_polynomial, routh_analysis


def _describe_end(end: IntervalEnd, unit: str) -> str:
    where = f" (w = {end.frequency:.6g} rad/s)" if end.frequency is not None else ""
    return f"g = {end.gain:.10g} {unit}: {', '.join(end.conditions)} = 0, {end.meaning}{where}"


def run(args: argparse.Namespace) -> int:
    """Print the Routh array, the conditions and the stable intervals (or JSON)."""
    model, p = model_and_params(args)
    result = routh_analysis(model, p)
    if args.json:
        print_json({"model": model.name, "gain_unit": model.kernels.GAIN_UNIT, **result.as_json()})
        return 0
    unit = model.kernels.GAIN_UNIT
    n = result.degree
    print(f"model {model.name}: Routh array of P(s) + g Q(s) at tau = 0, g in {unit}")
    print("entry r_k[j] = N_k[j](g) / D_{k-1}(g); first-column numerators D_k are the Hurwitz determinants")
    for k, row in enumerate(result.numerators):
        den = format_polynomial(result.denominators[k])
        cells = [format_polynomial(c) for c in row]
        while len(cells) > 1 and cells[-1] == "0":
            cells.pop()
        suffix = "" if den == "1" else f"   all over ({den})"
        print(f"  s^{n - k}: " + " | ".join(f"({c})" for c in cells) + suffix)
    print("stability conditions (each > 0):")
    for c in result.conditions:
        print(f"  {c.name} = {format_polynomial(c.coefficients)}   [{c.meaning}]")
    if result.degenerate:
        print(f"{result.degenerate} vanishes for every g: no gain gives asymptotic stability at tau = 0")
    if not result.intervals:
        print("stable for no g")
    for (lo, hi), (lo_end, hi_end) in zip(result.intervals, result.ends):
        left = "-inf" if lo is None else f"{lo:.10g}"
        right = "+inf" if hi is None else f"{hi:.10g}"
        print(f"stable for {left} < g < {right} {unit}")
        for end, side in ((lo_end, "lower"), (hi_end, "upper")):
            print(f"  {side} end: " + ("none (unbounded)" if end is None else _describe_end(end, unit)))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``routh`` to the subcommands."""
    parser = sub.add_parser("routh", help="Routh-Hurwitz at tau = 0 with the gain symbolic: stable intervals of g")
    add_model_options(parser)
    add_json_option(parser)
    parser.set_defaults(run=run)
