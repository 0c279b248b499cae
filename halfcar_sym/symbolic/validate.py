"""Checks of model definitions before derivation: each mistake the generator can see, as one line.

``validate(model)`` runs every check on one definition and raises ``ModelError``
naming the model, the item and the problem; ``validate_all(definitions)`` adds
the checks across definitions (two definitions of one name, two names that
would write the same module file).  Nothing here is needed at run time.
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Iterable, Sequence

import sympy as sp

from halfcar_sym.codegen.module import module_name
from halfcar_sym.core.errors import ModelError
from halfcar_sym.definitions.base import Coordinate, LagrangianModel, MatrixModel, ModelDefinition, Output, Parameter

#: A model name: letters, digits, ``-`` and ``_``, starting with a letter.
MODEL_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
#: A parameter, coordinate or output name: a Python identifier without a leading underscore.
ITEM_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
#: Names the derivation or the kernels use for themselves (the Laplace variable, the
#: delayed gain, gain, delay, frequency, ``w^2``, the excitation), and the TOML table.
RESERVED = frozenset({"s", "E", "g", "tau", "w", "z", "u", "params"})


def _error(model: ModelDefinition, item: str, problem: str) -> ModelError:
    return ModelError(f"model {model.name!r}: {item}: {problem}")


def _check_name(model: ModelDefinition) -> None:
    name = model.name
    if not isinstance(name, str) or not MODEL_NAME.fullmatch(name):
        raise ModelError(
            f"model name {name!r}: use letters, digits, '-' and '_', starting with a letter (no spaces)"
        )
    if keyword.iskeyword(module_name(name)):
        raise ModelError(f"model name {name!r}: its module name {module_name(name)!r} is a Python keyword")


def _check_item_name(model: ModelDefinition, kind: str, name: object, seen: dict[str, str],
                     reserved: bool = True) -> str:
    if not isinstance(name, str) or not ITEM_NAME.fullmatch(name) or keyword.iskeyword(name):
        raise _error(model, f"{kind} {name!r}", "the name must be an identifier (letters, digits, '_'; no spaces)")
    if reserved and name in RESERVED:
        raise _error(model, f"{kind} {name}", f"the name is reserved ({', '.join(sorted(RESERVED))})")
    if name in seen:
        raise _error(model, f"{kind} {name}", f"the name is already used by a {seen[name]}")
    seen[name] = kind
    return name


def _check_parameters(model: ModelDefinition, seen: dict[str, str]) -> None:
    for par in model.parameters:
        if not isinstance(par, Parameter) or not isinstance(par.symbol, sp.Symbol):
            raise _error(model, "parameters", f"{par!r} is not a Parameter with a SymPy symbol")
        name = _check_item_name(model, "parameter", par.symbol.name, seen)
        if par.symbol.is_real is not True:
            raise _error(model, f"parameter {name}", "its symbol must be real (make it with parameter(...))")
        # constraint and default: checked when the Parameter is made (models.base)


def _check_coordinates(model: ModelDefinition, seen: dict[str, str]) -> None:
    if not model.coordinates:
        raise _error(model, "coordinates", "there must be at least one")
    for coord in model.coordinates:
        if not isinstance(coord, Coordinate):
            raise _error(model, "coordinates", f"{coord!r} is not a Coordinate (make it with coordinate(...))")
        for sym, kind in ((coord.symbol, "coordinate"), (coord.velocity, "velocity")):
            if not isinstance(sym, sp.Symbol) or sym.is_real is not True:
                raise _error(model, f"{kind} {sym}", "must be a real SymPy symbol (make it with coordinate(...))")
            _check_item_name(model, kind, sym.name, seen)


def _expression(model: ModelDefinition, item: str, expr: object) -> sp.Expr:
    try:
        return sp.sympify(expr)
    except (sp.SympifyError, TypeError, ValueError):
        raise _error(model, item, f"{expr!r} is not a SymPy expression") from None


def _symbols(model: ModelDefinition) -> tuple[set, tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    params = {par.symbol for par in model.parameters}
    q = tuple(c.symbol for c in model.coordinates)
    qd = tuple(c.velocity for c in model.coordinates)
    return params, q, qd


def _only_known_symbols(model: ModelDefinition, item: str, expr: sp.Expr, allowed: set) -> None:
    unknown = sorted(str(sym) for sym in expr.free_symbols - allowed)
    if unknown:
        raise _error(model, item, f"uses {', '.join(unknown)}, which is neither a parameter nor a coordinate")


def _linear_in_coordinates(model: ModelDefinition, item: str, expr: object, velocity_hint: str) -> sp.Expr:
    """``expr``: a non-zero linear form in the coordinates with parameter coefficients."""
    params, q, qd = _symbols(model)
    expr = _expression(model, item, expr)
    _only_known_symbols(model, item, expr, params | set(q) | set(qd))
    velocities = sorted(str(v) for v in expr.free_symbols & set(qd))
    if velocities:
        raise _error(model, item, f"{expr} uses the velocity {', '.join(velocities)}: {velocity_hint}")
    grad = [sp.expand(sp.diff(expr, v)) for v in q]
    if all(gk == 0 for gk in grad):
        raise _error(model, item, f"{expr} does not involve any coordinate ({', '.join(map(str, q))})")
    rest = sp.expand(expr - sum(gk * v for gk, v in zip(grad, q)))
    if rest != 0 or any(gk.has(*q) for gk in grad):
        raise _error(model, item, f"{expr} is not a linear expression in the coordinates {', '.join(map(str, q))}")
    return expr


def _quadratic_form(model: ModelDefinition, item: str, expr: object, variables: tuple[sp.Symbol, ...], of: str) -> None:
    """``expr``: a quadratic form in ``variables`` (no linear or constant part), parameters as coefficients."""
    params, q, qd = _symbols(model)
    expr = sp.expand(_expression(model, item, expr))
    _only_known_symbols(model, item, expr, params | set(q) | set(qd))
    others = sorted(str(v) for v in expr.free_symbols & (set(q) | set(qd)) - set(variables))
    if others:
        raise _error(model, item, f"depends on {', '.join(others)}; it must depend on the {of} only")
    hess = sp.hessian(expr, variables)
    form = sp.expand(sp.Rational(1, 2) * (sp.Matrix(variables).T * hess * sp.Matrix(variables))[0])
    if any(h.has(*variables) for h in hess) or sp.expand(expr - form) != 0:
        raise _error(
            model, item, f"is not a quadratic form in the {of} (a linear model about equilibrium has no other terms)"
        )


def _check_outputs(model: ModelDefinition, seen: dict[str, str]) -> None:
    outputs: Sequence[Output] = model.outputs
    if not outputs:
        raise _error(model, "outputs", "there must be at least one")
    names: dict[str, str] = {}
    for out in outputs:
        if not isinstance(out, Output):
            raise _error(model, "outputs", f"{out!r} is not an Output")
        name = _check_item_name(model, "output", out.name, names, reserved=False)
        if isinstance(out.order, bool) or out.order not in (0, 1, 2):
            raise _error(model, f"output {name}", f"the order {out.order!r} must be 0, 1 or 2")
        _linear_in_coordinates(
            model, f"output {name}", out.expression, "write the coordinate expression and order 1 or 2"
        )


def _check_lagrangian(model: LagrangianModel) -> None:
    _, q, qd = _symbols(model)
    _quadratic_form(model, "kinetic energy", model.kinetic, qd, "velocities")
    _quadratic_form(model, "potential energy", model.potential, q, "coordinates")
    _quadratic_form(model, "dissipation", model.dissipation, qd, "velocities")


def _check_matrix(model: MatrixModel) -> None:
    params, q, qd = _symbols(model)
    n = len(model.coordinates)
    for sym, item in ((model.s, "s"), (model.delayed_gain, "delayed_gain")):
        if not isinstance(sym, sp.Symbol):
            raise _error(model, item, f"{sym!r} is not a SymPy symbol")
        if sym in params | set(q) | set(qd):
            raise _error(model, item, f"{sym} is also a parameter or coordinate")
    if model.s == model.delayed_gain:
        raise _error(model, "delayed_gain", "must differ from s")
    if not isinstance(model.matrix, sp.MatrixBase) or model.matrix.shape != (n, n):
        shape = getattr(model.matrix, "shape", None)
        raise _error(model, "matrix", f"must be a {n} x {n} SymPy Matrix (one row per coordinate), got {shape}")
    allowed = params | {model.s, model.delayed_gain}
    for i in range(n):
        for j in range(n):
            _only_known_symbols(model, f"matrix entry ({i + 1}, {j + 1})", sp.sympify(model.matrix[i, j]), allowed)
    b = model.input_vector
    if not isinstance(b, sp.MatrixBase) or b.shape != (n, 1):
        raise _error(model, "input_vector", f"must be a {n} x 1 SymPy Matrix, got {getattr(b, 'shape', None)}")
    for entry in b:
        _only_known_symbols(model, "input_vector", sp.sympify(entry), params)
    if all(sp.sympify(entry) == 0 for entry in b):
        raise _error(model, "input_vector", "is zero: the excitation would enter no equation")


def _at_defaults(model: ModelDefinition, mat: sp.Matrix) -> sp.Matrix:
    """``mat`` with every parameter at its default, as exact rationals."""
    return mat.subs({par.symbol: sp.Rational(par.default) for par in model.parameters})


def _check_system(model: ModelDefinition) -> None:
    """Checks on the derived matrices: inertia for every coordinate, feedback and excitation that enter."""
    from halfcar_sym.symbolic.matrices import linear_system

    try:
        system = linear_system(model)
    except ModelError as exc:
        raise ModelError(f"model {model.name!r}: {exc}") from None
    names = [str(c.symbol) for c in model.coordinates]
    M = system.M
    for i, coord in enumerate(model.coordinates):
        if all(M[j, i] == 0 for j in range(M.rows)):
            where = (
                f"the kinetic energy does not involve {coord.velocity}"
                if isinstance(model, LagrangianModel)
                else f"column {i + 1} of the matrix has no s^2 term"
            )
            raise _error(model, f"coordinate {coord.symbol}", f"has no mass: {where} (M is singular)")
        if all(M[i, j] == 0 for j in range(M.cols)):
            raise _error(model, f"matrix row {i + 1}", "has no s^2 term (M is singular)")
    for label, mat in (("", M), (" at the default parameters", _at_defaults(model, M))):
        if sp.expand(mat.det(method="berkowitz")) == 0:
            null = mat.nullspace()
            involved = [names[k] for k in range(len(names)) if null and null[0][k] != 0]
            raise _error(
                model,
                "mass matrix",
                f"M is singular{label}: no inertia for a motion of {', '.join(involved) or 'the coordinates'}",
            )
    if all(entry == 0 for entry in system.Kd):
        raise _error(model, "feedback", "does not enter the equations (Kd = 0)")
    s = sp.Symbol("s")
    E = sp.Symbol("E")
    A = _at_defaults(model, system.M * s**2 + system.C * s + system.K + E * system.Kd)
    q_part = sp.expand(A.det(method="berkowitz")).coeff(E, 1)
    if sp.expand(q_part) == 0:
        raise _error(model, "feedback", "does not enter det A at the default parameters (Q = 0): g would do nothing")


def validate(model: ModelDefinition) -> None:
    """``ModelError`` naming the model, the item and the problem if the generator cannot handle ``model``."""
    if not isinstance(model, LagrangianModel | MatrixModel):
        raise ModelError(f"not a model definition: {type(model).__name__} (build() must return a LagrangianModel "
                         "or a MatrixModel)")
    _check_name(model)
    seen: dict[str, str] = {}
    _check_parameters(model, seen)
    _check_coordinates(model, seen)
    _check_outputs(model, seen)
    signal_hint = (
        "velocity feedback is not supported yet; the signal must be a linear expression in the coordinates"
    )
    _linear_in_coordinates(model, "feedback signal", model.feedback.signal, signal_hint)
    _linear_in_coordinates(model, "feedback acts_along", model.feedback.acts_along, "forces act along coordinates")
    _linear_in_coordinates(model, "excitation acts_along", model.excitation.acts_along, "forces act along coordinates")
    if isinstance(model, LagrangianModel):
        _check_lagrangian(model)
    else:
        _check_matrix(model)
    _check_system(model)


def validate_all(definitions: Iterable[tuple[str, ModelDefinition]]) -> None:
    """``validate`` each ``(source, model)``, then refuse two definitions of one name or of one module file."""
    by_name: dict[str, str] = {}
    by_file: dict[str, tuple[str, str]] = {}
    for source, model in definitions:
        try:
            validate(model)
        except ModelError as exc:
            raise ModelError(f"{source}: {exc}") from None
        except Exception as exc:  # a field of the wrong kind (e.g. feedback=None): one line, not a traceback
            name = getattr(model, "name", "?")
            raise ModelError(f"{source}: model {name!r}: malformed definition ({type(exc).__name__}: {exc})") from None
        if model.name in by_name:
            raise ModelError(f"model {model.name!r} is defined twice: in {by_name[model.name]} and in {source}")
        by_name[model.name] = source
        stem = module_name(model.name).lower()  # case-insensitive file systems
        if stem in by_file:
            other, other_source = by_file[stem]
            raise ModelError(
                f"models {other!r} ({other_source}) and {model.name!r} ({source}) would both be written to "
                f"{module_name(model.name)}.py: rename one"
            )
        by_file[stem] = (model.name, source)
