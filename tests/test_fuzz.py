"""Property-based fuzzing of every command: bad input is one line on stderr and exit 2 or 3.

Each example takes a valid, quick invocation of one command and replaces one
or two of its arguments with a value that is wrong for that argument (not a
number, not finite, out of range, beyond a size limit, an unknown name, a
broken parameter file, an output path the command may not use).  The command
runs in-process through ``halfcar_sym.cli.main`` in a fresh working folder and
must: exit 2 or 3; print exactly one line on stderr, and no traceback; leave
every file in that folder as it was (and create none); finish within a time
bound.  Hypothesis is seeded (``derandomize``), so a run is reproducible.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from halfcar_sym.cli import main

#: Seconds one bad invocation may take (parsing and validation; the refusals of a too-large
#: request are estimates made before any work starts).
TIME_BOUND = 20.0

NOT_NUMBERS = ["abc", "", "1,5", "0x10", "1e", "--", "one", "1..2", "nan", "inf", "-inf", "1e400", "-1e400", "NaN"]
NEGATIVE = ["-1", "-0.001", "-1e-9", "-5e5"]


def number_bad() -> st.SearchStrategy[list[str]]:
    """A single value that is no finite number."""
    return st.sampled_from(NOT_NUMBERS).map(lambda v: [v])


def non_negative_bad() -> st.SearchStrategy[list[str]]:
    """A single value that is not a finite number >= 0."""
    return st.sampled_from(NOT_NUMBERS + NEGATIVE).map(lambda v: [v])


def positive_bad() -> st.SearchStrategy[list[str]]:
    """A single value that is not a finite number > 0."""
    return st.sampled_from(NOT_NUMBERS + NEGATIVE + ["0", "0.0", "-0"]).map(lambda v: [v])


def count_bad(huge: list[str]) -> st.SearchStrategy[list[str]]:
    """A single value that is not an integer >= 1, or one beyond any size limit."""
    return st.sampled_from(["0", "-1", "1.5", "x", "", "1e3", *huge]).map(lambda v: [v])


def pair_bad(single: st.SearchStrategy[list[str]], good: str) -> st.SearchStrategy[list[str]]:
    """Two values, at least one of them bad."""
    return st.one_of(
        single.map(lambda v: [good, *v]),
        single.map(lambda v: [*v, good]),
        st.tuples(single, single).map(lambda vv: [*vv[0], *vv[1]]),
    )


def window_bad(lo: str, hi: str, negative_bad: bool) -> st.SearchStrategy[list[str]]:
    """A window ``LO HI`` that is empty, reversed, not finite or (optionally) negative."""
    bad = [[hi, lo], [lo, lo], [hi, hi]]
    if negative_bad:
        bad += [["-1", hi], ["-5", "-1"]]
    return st.one_of(st.sampled_from(bad), pair_bad(number_bad(), lo))


PARAM_BAD = [
    "ke", "ke=", "=1", "zz=1", "ke=abc", "ke=nan", "ke=inf", "ke=-1", "me=0", "me=-3", "ke=1e400",
    "Lf=-0.5", "ke=1e300", "me=1e-320", "ke==1",
]  # fmt: skip
PARAMS_FILES = [
    "ke = \n",
    "ke = 'a'\n",
    "zz = 1\n",
    "ke = 120000\n[params]\nce = 900\n",
    "[params]\nzz = 1\n",
    "[params]\nke = true\n",
    "[other]\nke = 1\n",
    "ke = [1, 2]\n",
    "\x00\x01\x02 garbage",
    "ke = nan\n",
    "me = -1.0\n",
]
MODEL_BAD = ["nope", "", "../halfcar", "halfcar ", "HALFCAR!", "generated"]
FLAG_BAD = ["--no-such-flag", "-x", "--gian"]


def model_mutation() -> st.SearchStrategy[tuple[str, list[str]]]:
    """A bad ``--model``, ``--param`` or ``--params`` (the file is written by the runner)."""
    return st.one_of(
        st.sampled_from(MODEL_BAD).map(lambda v: ("--model", [v])),
        st.sampled_from(PARAM_BAD).map(lambda v: ("--param", [v])),
        st.sampled_from(range(len(PARAMS_FILES))).map(lambda i: ("--params", [f"@file{i}"])),
        st.just(("--params", ["missing.toml"])),
        st.sampled_from(FLAG_BAD).map(lambda v: (v, [])),
    )


def out_mutation() -> st.SearchStrategy[tuple[str, list[str]]]:
    """An ``--out`` the command may not write: a plain file, or a folder holding a user's file."""
    return st.sampled_from(["@plainfile", "@userdir", "@plainfile/sub"]).map(lambda v: ("--out", [v]))


#: Per command: a valid, quick invocation (flag -> values) and the bad values of each flag.
COMMANDS: dict[str, tuple[dict[str, list[str]], dict[str, st.SearchStrategy[list[str]]]]] = {
    "coefficients": ({}, {}),
    "routh": ({}, {}),
    "roots": (
        {"--gain": ["-1e5"], "--delay": ["0.02"], "--count": ["4"]},
        {
            "--gain": number_bad(),
            "--delay": st.one_of(non_negative_bad(), st.sampled_from([["1e300"], ["1e12"]])),
            "--count": count_bad(["1000000000", "99999999999999"]),
        },
    ),
    "scan": (
        {"--gain": ["-2e5", "2e5"], "--delay": ["0", "0.1"], "--grid": ["5", "5"], "--out": ["scanout"]},
        {
            "--gain": window_bad("-2e5", "2e5", negative_bad=False),
            "--delay": st.one_of(window_bad("0", "0.1", negative_bad=True), st.just(["0", "1e300"])),
            "--grid": pair_bad(count_bad(["1000000000", "99999999999"]), "5"),
            "--margin": st.one_of(non_negative_bad(), st.sampled_from([["1e6"], ["1e300"]])),
        },
    ),
    "frf": (
        {"--gain": ["-1e5"], "--delay": ["0.02"], "--points": ["11"], "--out": ["frfout"]},
        {
            "--gain": number_bad(),
            "--delay": non_negative_bad(),
            "--points": count_bad(["1000000000000", "100000000000"]),
            "--band": window_bad("0", "10", negative_bad=True),
            "--weights": pair_bad(number_bad(), "0.5"),
        },
    ),
    "optimise": (
        {"--points": ["21"], "--margin": ["0.5"]},
        {
            "--points": count_bad(["1000000000000"]),
            "--band": window_bad("0", "10", negative_bad=True),
            "--gain-bounds": window_bad("-3e5", "3e5", negative_bad=False),
            "--delay-bounds": window_bad("0", "0.2", negative_bad=True),
            "--margin": st.one_of(non_negative_bad(), st.sampled_from([["1e6"], ["1e300"]])),
            "--omega": st.one_of(non_negative_bad(), st.just(["0"])),
            "--seed": st.sampled_from([["-1"], ["x"], ["1.5"]]),
        },
    ),
    "simulate": (
        {"--gain": ["-1e5"], "--delay": ["0.02"], "--t-end": ["0.2"], "--no-passive": [], "--out": ["simout"]},
        {
            "--gain": number_bad(),
            "--delay": non_negative_bad(),
            "--t-end": st.one_of(positive_bad(), st.sampled_from([["1e12"], ["1e300"]])),
            "--rate": st.one_of(positive_bad(), st.sampled_from([["1e12"], ["1e300"]])),
            "--force": number_bad(),
            "--omega": number_bad(),
            "--bound": positive_bad(),
        },
    ),
    "sweep": (
        {"--vary": ["ke=+-10%"], "--samples": ["8"], "--gain": ["-1e5"], "--delay": ["0.02"], "--workers": ["1"]},
        {
            "--vary": st.sampled_from(
                [["ke"], ["ke="], ["ke=+-"], ["zz=+-10%"], ["ke=+-200%"], ["ke=5:1"], ["ke=normal:1:-1"],
                 ["ke=abc"], ["me=-1:1"], ["ke=nan:1"], ["ke=normal:150000:1e6"]]
            ),
            "--samples": count_bad(["1000000000000", "99999999999999"]),
            "--chunk": count_bad([]),
            "--gain": number_bad(),
            "--delay": non_negative_bad(),
            "--delay-max": positive_bad(),
            "--connect-timeout": positive_bad(),
            "--design": st.just(["grid"]),
            "--format": st.just(["xls"]),
        },
    ),
    "reproduce": (
        {"--out": ["reportout"]},
        {"--model": st.sampled_from([["nope"], [""], ["oscillator"]]),
         "--workers": st.sampled_from([["0"], ["3"], ["two"], ["-1"], ["1.5"]])},
    ),
}
#: Commands whose invocation takes model options, and those that write an output folder.
TAKES_MODEL = {"coefficients", "routh", "roots", "scan", "frf", "optimise", "simulate", "sweep"}
WRITES_OUT = {"scan", "frf", "simulate", "reproduce"}


@st.composite
def bad_invocation(draw: Callable, command: str) -> list[str]:
    """One invocation of ``command`` with one or two of its arguments made wrong."""
    base, bad = COMMANDS[command]
    kinds: list[st.SearchStrategy[tuple[str, list[str]]]] = []
    if bad:
        kinds.append(st.sampled_from(sorted(bad)).flatmap(lambda f: bad[f].map(lambda v, f=f: (f, v))))
    if command in TAKES_MODEL:
        kinds.append(model_mutation())
    if command in WRITES_OUT:
        kinds.append(out_mutation())
    mutations = draw(st.lists(st.one_of(kinds), min_size=1, max_size=2, unique_by=lambda m: m[0]))
    args = dict(base)
    for flag, values in mutations:
        args[flag] = values
    argv = [command]
    for flag, values in args.items():
        argv += [flag, *values] if not (len(values) == 1 and values[0].startswith("-") and values[0] != "-") else [
            f"{flag}={values[0]}"
        ]
    return argv


def _prepare(argv: list[str], folder: Path) -> list[str]:
    """Write the files the ``@`` placeholders name into ``folder``; the argv with real paths."""
    (folder / "notes.txt").write_text("a user's file\n")
    out = []
    for arg in argv:
        head, eq, value = arg.partition("=") if arg.startswith("--") else ("", "", arg)
        token = value if eq else arg
        if token.startswith("@file"):
            path = folder / f"params{token[5:]}.toml"
            path.write_bytes(PARAMS_FILES[int(token[5:])].encode("utf-8", "surrogateescape"))
            token = str(path)
        elif token == "@plainfile":
            token = str(folder / "notes.txt")
        elif token == "@plainfile/sub":
            token = str(folder / "notes.txt" / "sub")
        elif token == "@userdir":
            (folder / "mine").mkdir(exist_ok=True)
            (folder / "mine" / "keep.txt").write_text("keep me\n")
            token = str(folder / "mine")
        out.append(f"{head}={token}" if eq else token)
    return out


def _snapshot(folder: Path) -> dict[str, tuple[int, int, bytes]]:
    """Every file and folder below ``folder``: mode, size and content."""
    shot = {}
    for path in sorted(folder.rglob("*")):
        stat = path.lstat()
        shot[str(path.relative_to(folder))] = (stat.st_mode, stat.st_size, path.read_bytes() if path.is_file() else b"")
    return shot


class _Timeout(Exception):
    pass


def _run(argv: list[str]) -> tuple[int, str, float]:
    """Run ``halfcar ARGV`` in-process; exit code, stderr and seconds (``_Timeout`` past the bound)."""
    import time

    def alarm(signum: int, frame: object) -> None:
        raise _Timeout(f"halfcar {' '.join(argv)} took over {TIME_BOUND} s")

    err = io.StringIO()
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_BOUND)
    start = time.perf_counter()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's own errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return int(code), err.getvalue(), time.perf_counter() - start


def check_bad_invocation(argv: list[str]) -> None:
    """The fuzz property for one invocation (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        real = _prepare(argv, folder)
        before = _snapshot(folder)
        cwd = os.getcwd()
        os.chdir(folder)
        try:
            code, err, _ = _run(real)
        finally:
            os.chdir(cwd)
        shown = " ".join(argv)
        assert code in (2, 3), f"halfcar {shown}: exit {code}, stderr {err!r}"
        assert "Traceback" not in err, f"halfcar {shown}: traceback\n{err}"
        lines = err.strip().splitlines()
        assert len(lines) == 1, f"halfcar {shown}: {len(lines)} lines on stderr:\n{err}"
        assert "error" in lines[0], f"halfcar {shown}: {lines[0]!r}"
        assert _snapshot(folder) == before, f"halfcar {shown}: files in the working folder changed"


def fuzz_settings(examples: int) -> settings:
    """Seeded, no example database, no per-example deadline (the time bound is ``TIME_BOUND``)."""
    return settings(
        max_examples=examples,
        derandomize=True,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_bad_input_is_one_line_and_exit_2_or_3(command: str) -> None:
    """A few dozen bad invocations of each command (about 400 in all)."""
    examples = 25 if command in {"coefficients", "routh", "reproduce"} else 50

    @fuzz_settings(examples)
    @given(bad_invocation(command))
    def property_holds(argv: list[str]) -> None:
        check_bad_invocation(argv)

    property_holds()
