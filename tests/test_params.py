"""Parameter input: TOML files (nothing ignored silently), ``--param`` lists, and the float64 range check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from halfcar_sym.core.errors import ParameterError
from halfcar_sym.core.params import load_toml, parse_assignments
from halfcar_sym.core.ranges import coefficient_problem, square_magnitude
from tests.cli_helpers import run_inline

NAMES = ("ke", "ce", "me")


def _toml(tmp_path, text: str):
    path = tmp_path / "car.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "text",
    ["ke = 120000\nce = 900.5\n", "[params]\nke = 120000\nce = 900.5\n"],
    ids=["top-level", "params-table"],
)
def test_toml_either_layout_loads(tmp_path, text):
    assert load_toml(_toml(tmp_path, text), NAMES) == {"ke": 120000.0, "ce": 900.5}


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("ke = 120000\n[params]\nce = 900\n", ["'ke'", "outside the [params] table"]),
        ("bogus = 3\n", ["unknown parameter bogus"]),
        ("[params]\nbogus = 3\n", ["unknown parameter params.bogus"]),
        ("[other]\nke = 1\n", ["other is a table"]),
        ("[params.sub]\nke = 1\n", ["params.sub is a table"]),
        ("ke = {value = 1}\n", ["ke is a table"]),
        ("params = 3\n", ["params must be a table"]),
        ("ke = true\n", ["ke = true is not a number"]),
        ("ke = '1e5'\n", ["ke = '1e5' is not a number"]),
        ("ke = [1, 2]\n", ["ke = [1, 2] is not a number"]),
        ("ke = 1979-05-27\n", ["ke = 1979-05-27 is not a number"]),
        ("ke = inf\n", ["ke = inf is not finite"]),
        ("ke = nan\n", ["ke = nan is not finite"]),
        ("ke = 1" + "0" * 400 + "\n", ["401 digits", "beyond the float range"]),
        ("ke = = 3\n", ["not valid TOML"]),
    ],
)
def test_toml_refusals_name_file_and_key(tmp_path, text, needles):
    path = _toml(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_toml(path, NAMES)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for needle in needles:
        assert needle in message, message


def test_toml_not_utf8(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfeke = 1\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_toml(path, NAMES)


def test_toml_folder_or_missing(tmp_path):
    with pytest.raises(ParameterError, match="Is a directory|Permission denied"):
        load_toml(tmp_path, NAMES)
    with pytest.raises(ParameterError, match="No such file"):
        load_toml(tmp_path / "missing.toml", NAMES)


def test_param_given_twice():
    assert parse_assignments(["ke=1e5", "ce=3"]) == {"ke": 1e5, "ce": 3.0}
    with pytest.raises(ParameterError, match="ke given twice"):
        parse_assignments(["ke=1e5", "ke=2e5"])


def test_cli_mixed_toml_is_refused(tmp_path):
    """The issue's file: top-level ke beside [params] ce once gave ke = 150000 silently."""
    path = _toml(tmp_path, "ke = 120000\n[params]\nce = 900\n")
    res = run_inline("coefficients", "--json", "--params", str(path))
    assert res.returncode == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "ke" in lines[0] and str(path) in lines[0]


def test_square_magnitude_is_modulus_on_the_axis():
    rng = np.random.default_rng(4)
    for n in range(5):
        c = rng.normal(size=n + 1)
        for w in (0.3, 1.7):
            assert np.polyval(square_magnitude(c), w * w) == pytest.approx(abs(np.polyval(c, 1j * w)) ** 2, rel=1e-12)


def test_coefficient_problem_bounds():
    assert coefficient_problem(np.array([1.0, 2.0, 3.0]), np.array([1.0])) is None
    assert "overflows" in coefficient_problem(np.array([1.0, math.inf]), np.array([1.0]))
    assert "|P(i w)|^2" in coefficient_problem(np.array([1.0, 1e200]), np.array([1.0]))
    assert "underflows" in coefficient_problem(np.array([1e-320, 1.0]), np.array([1.0]))
    assert "underflows" in coefficient_problem(np.array([1e-160, 1.0]), np.array([1.0]))


@pytest.mark.parametrize(
    ("values", "named", "reason"),
    [
        ({"ke": 1e300}, ["ke = 1e+300"], "overflows"),
        ({"ke": 1e300, "ce": 900.0}, ["ke = 1e+300"], "overflows"),  # only the one responsible
        ({"ce": 1e200}, ["ce = 1e+200"], "overflow"),
        ({"me": 1e-300}, ["me = 1e-300"], "underflows"),
        ({"me": 1e-300, "mc": 1e-300, "Ic": 1e-300}, ["mc = 1e-300", "Ic = 1e-300", "me = 1e-300"], "underflows"),
    ],
)
def test_out_of_range_parameters_are_refused_by_name(halfcar, values, named, reason):
    with pytest.raises(ParameterError) as info:
        halfcar.parameters(values)
    message = str(info.value)
    for text in named:
        assert text in message, message
    assert "ce = 900" not in message and reason in message


def test_range_limit_matches_closed_form(halfcar):
    """P(0) = ke ksf ksr (Lf + Lr)^2, so |P(i w)|^2 holds P(0)^2: ke is refused just where that overflows."""
    p = halfcar.defaults
    Lf, Lr, ksf, ksr = (p[halfcar.param_names.index(n)] for n in ("Lf", "Lr", "ksf", "ksr"))
    limit = math.sqrt(np.finfo(float).max) / (ksf * ksr * (Lf + Lr) ** 2)
    halfcar.parameters(ke=0.5 * limit)
    with pytest.raises(ParameterError, match="ke"):
        halfcar.parameters(ke=2.0 * limit)


def test_tiny_stiffness_is_in_range(halfcar):
    """ke -> 0 is a physical limit, not a degenerate model."""
    p = halfcar.parameters(ke=1e-300)
    P, _ = halfcar.kernels.char_coeffs(p)
    assert P[-1] == pytest.approx(1e-300 * 17000 * 22000 * 2.8**2, rel=1e-12)


SCAN = ["scan", "--gain", "-2e5", "2e5", "--delay", "0", "0.1", "--grid", "5", "5", "--out", "o"]


@pytest.mark.parametrize("command", [["routh"], SCAN], ids=["routh", "scan"])
def test_issue_overflow_commands_exit_2(command, tmp_path):
    """``routh/scan --param ke=1e300`` once gave a 28-line IndexError and '|g| < nan' with exit 0."""
    res = run_inline(*command, "--param", "ke=1e300", cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "ke = 1e+300" in lines[0] and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


def test_oscillator_range(oscillator):
    """P = s^2 + 2 zeta wn s + wn^2: wn^4 in |P(i w)|^2 overflows past wn = 1e77."""
    oscillator.parameters(wn=1e76)
    with pytest.raises(ParameterError, match="wn = 1e\\+78"):
        oscillator.parameters(wn=1e78)


@pytest.mark.parametrize(
    ("text", "message"),
    [("abc", "'abc' is not a number"), ("inf", "'inf' is not finite"), ("1e400", "'1e400' is not finite")],
)
def test_one_number_reader_for_parameters_and_options(text, message):
    """``--param`` values and numeric options go through one reader: the same refusal, with or without a prefix."""
    import argparse

    from halfcar_sym.cli.common import number
    from halfcar_sym.core.params import parse_number

    with pytest.raises(ParameterError) as bare:
        parse_number(text)
    assert str(bare.value) == message
    with pytest.raises(ParameterError) as named:
        parse_number(text, "parameter ke")
    assert str(named.value) == f"parameter ke: {message}"
    with pytest.raises(argparse.ArgumentTypeError) as option:
        number(text)
    assert str(option.value) == message
    assert number(" -1.5e5 ") == parse_number(" -1.5e5 ") == -150000.0
