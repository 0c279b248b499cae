"""``halfcar models``: every model, its coordinates, outputs and parameters."""

from __future__ import annotations

import argparse

from halfcar_sym.cli.common import add_json_option, print_json, table
from halfcar_sym.core.loader import load_model, model_names


def describe(name: str) -> dict:
    """A model's metadata as a plain dict."""
    k = load_model(name).kernels
    return {
        "name": k.MODEL_NAME,
        "description": k.DESCRIPTION,
        "coordinates": [{"name": n, "unit": u} for n, u in zip(k.COORDINATES, k.COORDINATE_UNITS)],
        "outputs": [
            {"name": n, "unit": u, "derivative_order": o, "description": d}
            for n, u, o, d in zip(k.OUTPUT_NAMES, k.OUTPUT_UNITS, k.OUTPUT_ORDERS, k.OUTPUT_DESCRIPTIONS)
        ],
        "parameters": [
            {"name": n, "unit": u, "default": v, "constraint": c, "description": d}
            for n, u, v, c, d in zip(
                k.PARAM_NAMES, k.PARAM_UNITS, k.PARAM_DEFAULTS, k.PARAM_CONSTRAINTS, k.PARAM_DESCRIPTIONS
            )
        ],
        "excitation": {"name": k.EXCITATION, "unit": k.EXCITATION_UNIT},
        "feedback": {"description": k.FEEDBACK, "gain_unit": k.GAIN_UNIT},
        "degree": {"P": k.DEGREE_P, "Q": k.DEGREE_Q},
    }


def run(args: argparse.Namespace) -> int:
    """Print every model (or JSON)."""
    models = [describe(n) for n in model_names()]
    if args.json:
        print_json({"models": models})
        return 0
    for m in models:
        print(f"{m['name']}: {m['description']}")
        print("  coordinates: " + ", ".join(f"{c['name']} [{c['unit']}]" for c in m["coordinates"]))
        print("  outputs: " + ", ".join(f"{o['name']} [{o['unit']}]" for o in m["outputs"]))
        print(f"  feedback: {m['feedback']['description']} (g in {m['feedback']['gain_unit']}, tau in s)")
        print(f"  characteristic: P degree {m['degree']['P']}, Q degree {m['degree']['Q']}")
        rows = [[p["name"], p["unit"], f"{p['default']:g}", p["constraint"], p["description"]] for p in m["parameters"]]
        print("  " + table(rows, ["parameter", "unit", "default", "constraint", "description"]).replace("\n", "\n  "))
        print()
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``models`` to the subcommands."""
    parser = sub.add_parser("models", help="list the models, their coordinates, outputs and parameters")
    add_json_option(parser)
    parser.set_defaults(run=run)
