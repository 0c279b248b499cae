"""``halfcar roots``: the rightmost characteristic roots at one point of the controls.

Pseudospectral (Chebyshev) collocation of the delay equation's generator,
sized from the delays and a bound on the roots' moduli, each root refined by
Newton's method on the determinant; the number found with ``Re s >= 0`` is
checked against a second count (exit 3 if no size reconciles them): the exact
crossing count for single-loop models (``stability.roots``), an
argument-principle count for any other (``stability.spectrum``, several
delays, delayed matrices of any rank, neutral systems with their difference
operator).  Roots in 1/s.
"""

from __future__ import annotations

import argparse
import math

from halfcar_sym.cli.common import (
    add_json_option,
    add_model_options,
    add_point_options,
    model_and_params,
    positive_int,
    print_json,
    table,
)
from halfcar_sym.cli.controls import gain_and_delay, point_controls, point_json
from halfcar_sym.core import limits
from halfcar_sym.stability import spectrum
from halfcar_sym.stability.roots import RootsResult, rightmost_roots


def _general(args: argparse.Namespace, model, p, c) -> int:
    """Roots of any model by the general collocation, checked by the argument principle."""
    verdict = spectrum.stability_verdict(model.system(p, c), count=args.count)
    found = verdict.roots
    roots = [] if found is None else [{"re": z.real, "im": z.imag} for z in found.roots]
    if args.json:
        print_json({
            "model": model.name, **point_json(model, c), "stable": verdict.stable,
            "spectral_abscissa": verdict.abscissa, "rightmost": roots[0] if roots else None, "roots": roots,
            "discretisation": None if found is None else found.n_cheb,
            "method": "difference operator" if found is None else found.method,
            "unstable_count": None if found is None else found.counted,
            "rest_below": None if found is None else found.rest_below,
            "neutral": verdict.neutral, "difference_abscissa": verdict.difference_abscissa, "reason": verdict.reason,
        })
        return 0
    point = ", ".join(f"{n} = {v:g}" for n, v in zip(model.control_names, c))
    print(f"model {model.name}, {point}: {'stable' if verdict.stable else 'UNSTABLE'}")
    print(f"spectral abscissa {verdict.abscissa:.10g} 1/s ({verdict.reason})")
    if found is not None:
        print(f"method: {found.method}" + (f", Chebyshev size {found.n_cheb}" if found.n_cheb else "")
              + f"; {found.counted} roots with Re s >= 0 by the argument principle")
        _print_roots(found.roots)
    return 0


def _print_roots(values) -> None:
    rows = []
    for z in values:
        w = abs(z.imag)
        zeta = -z.real / abs(z) if abs(z) > 0 else math.nan
        rows.append([f"{z.real:.10g}", f"{z.imag:.10g}", f"{w / (2 * math.pi):.6g}", f"{zeta:.4g}"])
    print(table(rows, ["Re s (1/s)", "Im s (rad/s)", "f (Hz)", "damping ratio"]))


def run(args: argparse.Namespace) -> int:
    """Compute and print the rightmost roots (or JSON)."""
    model, p = model_and_params(args, general=True)
    c = point_controls(args, model)
    limits.roots_count(args.count, "--count")
    if not model.single_loop:
        return _general(args, model, p, c)
    g, tau = gain_and_delay(model, c)
    result = rightmost_roots(model, p, g, tau, count=args.count, compiled=False)
    roots = [{"re": z.real, "im": z.imag} for z in result.roots]
    if args.json:
        print_json(
            {
                "model": model.name,
                **point_json(model, c),
                "stable": result.stable,
                "spectral_abscissa": result.spectral_abscissa,
                "rightmost": roots[0],
                "roots": roots,
                "discretisation": result.discretisation,
                "method": result.method,
                "unstable_count": result.counted,
                "rest_below": result.rest_below,
            }
        )
        return 0
    unit = model.kernels.GAIN_UNIT
    state = "stable" if result.stable else "UNSTABLE"
    print(f"model {model.name}, g = {g:g} {unit}, tau = {tau:g} s: {state}")
    print(f"spectral abscissa {result.spectral_abscissa:.10g} 1/s ({_how(result)})")
    _print_roots(result.roots)
    return 0


def _how(result: RootsResult) -> str:
    """How the roots were had, and what the list leaves out."""
    counted = f"{result.counted} roots with Re s >= 0, as the crossing count says"
    if result.method == "collocation":
        return f"Chebyshev size {result.discretisation}; {counted}"
    if result.method == "small-delay limit":
        return (
            f"delay below what the collocation resolves: the roots of the delay-free limit, refined at tau; "
            f"every root not listed has Re s <= {result.rest_below:.3g} 1/s; {counted}"
        )
    return f"delay-free: eigenvalues; {counted}"


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``roots`` to the subcommands."""
    parser = sub.add_parser("roots", help="rightmost characteristic roots at a point of the controls")
    add_point_options(parser)
    parser.add_argument("--count", type=positive_int, default=8, metavar="K", help="how many roots (default 8)")
    add_model_options(parser)
    add_json_option(parser)
    parser.set_defaults(run=run)
