"""Uncertain-parameter specifications and their seeded quasi-random samples.

A ``--vary NAME=SPEC`` item gives one parameter a distribution:

* ``+-10%``: uniform on ``nominal * (1 - 0.10) .. nominal * (1 + 0.10)``;
* ``+-ABS``: uniform on ``nominal - ABS .. nominal + ABS`` (in the parameter's unit);
* ``LO:HI``: uniform on ``LO .. HI``;
* ``normal:MEAN:SD``: normal, truncated at ``MEAN +- 5 SD``.

Constraints.  Every value a spec can produce must satisfy the parameter's
constraint (``> 0`` for masses and inertia, ``>= 0`` for stiffness, damping and
lengths): for a uniform range both ends are checked; a normal is rejected if
``MEAN - 5 SD`` (or ``MEAN + 5 SD``) breaks it, and its samples are truncated to
``MEAN +- 5 SD`` (the standard normal quantile ``Phi^-1(u)`` is clipped to
``[-5, 5]``), which moves 5.7e-7 of the probability onto the two ends, so no
sample can break the constraint.

Sampling.  Points of the unit cube ``[0, 1)^d`` come from ``scipy.stats.qmc``:
a scrambled Sobol sequence (default; a power-of-two sample count keeps its
balance properties) or a Latin hypercube, seeded, so a seed gives the same
samples on every run.  Dimension ``k`` of the cube belongs to the ``k``-th
varied parameter in the model's parameter order (the order of the ``vary``
items does not matter).  A zero-width spec (``+-0%``, ``LO:LO``,
``normal:M:0``) gives exactly its nominal value.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri
from scipy.stats import qmc

from halfcar_sym.core.loader import Model
from halfcar_sym.core.params import ParameterError, check_constraint, parse_number

#: Sampling designs: name -> scipy.stats.qmc engine class.
DESIGNS = {"sobol": qmc.Sobol, "lhs": qmc.LatinHypercube}
#: A normal spec is truncated at MEAN +- TRUNCATE_SD standard deviations.
TRUNCATE_SD = 5.0


@dataclass(frozen=True)
class VarySpec:
    """One varied parameter: ``kind`` ``uniform`` on ``[a, b]`` or ``normal`` with mean ``a``, SD ``b``."""

    name: str
    index: int
    kind: str
    a: float
    b: float
    text: str

    @property
    def bounds(self) -> tuple[float, float]:
        """Smallest and largest value a sample can take."""
        if self.kind == "uniform":
            return self.a, self.b
        return self.a - TRUNCATE_SD * self.b, self.a + TRUNCATE_SD * self.b

    def transform(self, u: np.ndarray) -> np.ndarray:
        """Values of this parameter at unit-cube coordinates ``u`` in ``[0, 1)``."""
        u = np.asarray(u, dtype=np.float64)
        if self.kind == "uniform":
            return self.a + u * (self.b - self.a)
        return self.a + self.b * np.clip(ndtri(u), -TRUNCATE_SD, TRUNCATE_SD)

    def describe(self) -> dict:
        """A JSON-ready description."""
        if self.kind == "uniform":
            return {"name": self.name, "spec": self.text, "distribution": "uniform", "low": self.a, "high": self.b}
        return {"name": self.name, "spec": self.text, "distribution": "normal", "mean": self.a, "sd": self.b,
                "truncated_sd": TRUNCATE_SD}


def parse_spec(name: str, text: str, nominal: float) -> tuple[str, float, float]:
    """``(kind, a, b)`` of one SPEC string; ``nominal`` is the parameter's value for ``+-``."""
    what = f"vary {name}={text}"
    spec = text.strip()
    if spec.startswith(("+-", "±")):
        body = spec[2:] if spec.startswith("+-") else spec[1:]
        if body.endswith("%"):
            frac = parse_number(body[:-1].strip(), what) / 100.0
            half = abs(nominal) * frac
        else:
            half = parse_number(body.strip(), what)
        if half < 0:
            raise ParameterError(f"{what}: the half-width must be >= 0")
        return "uniform", nominal - half, nominal + half
    if spec.lower().startswith("normal:"):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ParameterError(f"{what}: expected normal:MEAN:SD")
        mean, sd = parse_number(parts[1], what), parse_number(parts[2], what)
        if sd < 0:
            raise ParameterError(f"{what}: the standard deviation must be >= 0")
        return "normal", mean, sd
    parts = spec.split(":")
    if len(parts) == 2:
        lo, hi = parse_number(parts[0], what), parse_number(parts[1], what)
        if lo > hi:
            raise ParameterError(f"{what}: LO {lo:g} is above HI {hi:g}")
        return "uniform", lo, hi
    raise ParameterError(f"{what}: expected +-P%, +-ABS, LO:HI or normal:MEAN:SD")


def parse_vary(items: Sequence[str], model: Model, p: np.ndarray) -> tuple[VarySpec, ...]:
    """``["ke=+-10%", "me=50:70", ...]`` to specs in the model's parameter order, constraints checked.

    ``p`` is the nominal parameter array (``+-`` specs are relative to it).
    """
    if not items:
        raise ParameterError("vary: give at least one NAME=SPEC")
    k = model.kernels
    specs: dict[str, VarySpec] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise ParameterError(f"vary {item!r}: expected NAME=SPEC")
        if name not in k.PARAM_NAMES:
            raise ParameterError(f"vary {item}: unknown parameter {name!r} (known: {', '.join(k.PARAM_NAMES)})")
        if name in specs:
            raise ParameterError(f"vary {name} given twice")
        index = k.PARAM_NAMES.index(name)
        kind, a, b = parse_spec(name, text, float(p[index]))
        spec = VarySpec(name, index, kind, a, b, text.strip())
        constraint, unit = k.PARAM_CONSTRAINTS[index], k.PARAM_UNITS[index]
        for end in spec.bounds:
            try:
                check_constraint(name, end, constraint, unit)
            except ParameterError:
                lo, hi = spec.bounds
                rule = " (a normal is checked at MEAN +- 5 SD)" if kind == "normal" else ""
                raise ParameterError(
                    f"vary {item}: the range {lo:g} .. {hi:g} {unit} breaks the constraint {name} {constraint}{rule}"
                ) from None
        specs[name] = spec
    return tuple(sorted(specs.values(), key=lambda s: s.index))


def _engine_kwargs(cls: type, seed: int) -> dict:
    # scipy >= 1.15 names the seed ``rng``; older releases call it ``seed``.
    return {"rng": seed} if "rng" in inspect.signature(cls).parameters else {"seed": seed}


def unit_samples(n: int, d: int, seed: int = 0, design: str = "sobol") -> np.ndarray:
    """``n`` points of the unit cube ``[0, 1)^d`` (shape ``(n, d)``), scrambled and seeded."""
    if design not in DESIGNS:
        raise ParameterError(f"unknown design {design!r} (known: {', '.join(DESIGNS)})")
    if n < 1 or d < 1:
        raise ParameterError(f"need at least one sample and one dimension, got n={n}, d={d}")
    cls = DESIGNS[design]
    engine = cls(d, scramble=True, **_engine_kwargs(cls, seed))
    with warnings.catch_warnings():
        # Sobol warns when n is not a power of two (balance properties); the points are still valid.
        warnings.simplefilter("ignore", UserWarning)
        return np.asarray(engine.random(n), dtype=np.float64)


def draw_samples(specs: Sequence[VarySpec], n: int, seed: int = 0, design: str = "sobol") -> np.ndarray:
    """Sampled values, shape ``(n, len(specs))``, column ``k`` for ``specs[k]``."""
    return _values(specs, unit_samples(n, len(specs), seed, design))


def _values(specs: Sequence[VarySpec], u: np.ndarray) -> np.ndarray:
    return np.column_stack([spec.transform(u[:, k]) for k, spec in enumerate(specs)])


def draw_range(specs: Sequence[VarySpec], n: int, start: int, stop: int, seed: int = 0) -> np.ndarray:
    """Rows ``start .. stop - 1`` of ``draw_samples(specs, n, seed, "sobol")``, bit for bit, without the others.

    The Sobol engine is fast-forwarded to ``start`` (its points are a fixed
    sequence, whatever ``n``), so a worker can draw its own chunk.  A Latin
    hypercube depends on ``n`` as a whole and has no such shortcut.
    """
    if not 0 <= start < stop <= n:
        raise ParameterError(f"need 0 <= start < stop <= n, got {start}, {stop}, {n}")
    engine = qmc.Sobol(len(specs), scramble=True, **_engine_kwargs(qmc.Sobol, seed))
    if start:  # scipy's fast_forward(0) of a fresh engine fails
        engine.fast_forward(start)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        u = np.asarray(engine.random(stop - start), dtype=np.float64)
    return _values(specs, u)


def parameter_rows(p: np.ndarray, indices: Sequence[int], values: np.ndarray) -> np.ndarray:
    """Full parameter arrays, shape ``(n, len(p))``: ``p`` with columns ``indices`` set to ``values``."""
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    rows = np.repeat(np.asarray(p, dtype=np.float64)[None, :], values.shape[0], axis=0)
    rows[:, list(indices)] = values
    return rows


__all__ = [
    "DESIGNS",
    "TRUNCATE_SD",
    "VarySpec",
    "draw_range",
    "draw_samples",
    "parameter_rows",
    "parse_spec",
    "parse_vary",
    "unit_samples",
]
