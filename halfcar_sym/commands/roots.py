"""``halfcar roots``: the rightmost characteristic roots at one gain and delay.

Pseudospectral (Chebyshev) collocation of the delay equation's generator,
each root refined by Newton's method on the determinant kernel, the size
raised until the rightmost roots agree to 1e-8.  Roots in 1/s.
"""

from __future__ import annotations

import argparse
import math

from halfcar_sym import limits
from halfcar_sym.analysis.roots import rightmost_roots
from halfcar_sym.commands.common import (
    CliError,
    add_json_option,
    add_model_options,
    check_delay,
    model_and_params,
    number,
    positive_int,
    print_json,
    table,
)
from halfcar_sym.errors import ConvergenceError


def run(args: argparse.Namespace) -> int:
    """Compute and print the rightmost roots (or JSON)."""
    model, p = model_and_params(args)
    tau = check_delay(args.delay)
    limits.roots_count(args.count, "--count")
    try:
        result = rightmost_roots(model, p, args.gain, tau, count=args.count)
    except ConvergenceError as exc:
        raise CliError(str(exc), code=3) from None
    roots = [{"re": z.real, "im": z.imag} for z in result.roots]
    if args.json:
        print_json(
            {
                "model": model.name,
                "gain": args.gain,
                "delay": tau,
                "stable": result.stable,
                "spectral_abscissa": result.spectral_abscissa,
                "rightmost": roots[0],
                "roots": roots,
                "discretisation": result.discretisation,
            }
        )
        return 0
    unit = model.kernels.GAIN_UNIT
    state = "stable" if result.stable else "UNSTABLE"
    size = f"Chebyshev size {result.discretisation}" if result.discretisation else "delay-free: eigenvalues"
    print(f"model {model.name}, g = {args.gain:g} {unit}, tau = {tau:g} s: {state}")
    print(f"spectral abscissa {result.spectral_abscissa:.10g} 1/s ({size})")
    rows = []
    for z in result.roots:
        w = abs(z.imag)
        zeta = -z.real / abs(z) if abs(z) > 0 else math.nan
        rows.append([f"{z.real:.10g}", f"{z.imag:.10g}", f"{w / (2 * math.pi):.6g}", f"{zeta:.4g}"])
    print(table(rows, ["Re s (1/s)", "Im s (rad/s)", "f (Hz)", "damping ratio"]))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``roots`` to the subcommands."""
    parser = sub.add_parser("roots", help="rightmost characteristic roots at a gain and delay")
    parser.add_argument("--gain", type=number, required=True, metavar="G", help="feedback gain g (N/m for a half-car)")
    parser.add_argument("--delay", type=number, required=True, metavar="T", help="feedback delay tau (s)")
    parser.add_argument("--count", type=positive_int, default=8, metavar="K", help="how many roots (default 8)")
    add_model_options(parser)
    add_json_option(parser)
    parser.set_defaults(run=run)
