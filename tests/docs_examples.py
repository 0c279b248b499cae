"""Read the examples out of Markdown pages and check them against the running code.

A page's fenced blocks, by info string (a language, then flags):

* ``console``: each ``$ halfcar ...`` line is run in-process (``halfcar_sym.cli.main``)
  and must exit 0, or ``N`` when the line ends in a comment ``# exit N``.  The lines
  under it, up to the next ``$``, are what it prints: lines that start with
  ``halfcar CMD:`` are matched against stderr, the others against stdout.  Output that
  starts with ``{`` is a JSON pattern (``json_matches``: a number matches a value
  that rounds or is cut to the digits shown); other text is compared as
  doctest does, with ``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``.
* ``python``: executed; a block with ``>>>`` prompts runs as a doctest.
* ``toml file=NAME``: written to ``NAME`` (a parameter file the commands below read).
* ``json file=NAME``: the file ``NAME`` that the commands above wrote, as a JSON pattern.
* ``sh`` (make targets), ``text`` (diagrams): not run.

Flags: ``no-run`` (an illustration that cannot run here, such as a cluster of
machines) skips a block; ``slow`` runs it only in the slow-marked tests.
"""

from __future__ import annotations

import contextlib
import doctest
import io
import json
import re
import shlex
from dataclasses import dataclass, field
from decimal import ROUND_DOWN, ROUND_HALF_EVEN, ROUND_HALF_UP, Decimal
from pathlib import Path

RUN_LANGUAGES = {"console", "python", "toml", "json"}
QUIET_LANGUAGES = {"sh", "text"}
FLAGS = {"no-run", "slow"}
TEXT_OPTIONS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

_FENCE = re.compile(r"^(```+)\s*(.*)$")


@dataclass
class Block:
    """One fenced block of a page."""

    page: Path
    line: int  # 1-based line of the opening fence
    language: str
    flags: set[str]
    options: dict[str, str]
    text: str

    @property
    def where(self) -> str:
        return f"{self.page.name}:{self.line}"


@dataclass
class Page:
    """A Markdown page: its blocks and the text outside them."""

    path: Path
    blocks: list[Block] = field(default_factory=list)
    prose: list[str] = field(default_factory=list)  # the page's lines, those of fenced blocks blanked


def read_page(path: Path, strict: bool = True) -> Page:
    """Split ``path`` into fenced blocks and prose; ``strict``: a fence with an unknown language or flag raises."""
    page = Page(path)
    lines = path.read_text().splitlines()
    i = 0
    while i < len(lines):
        match = _FENCE.match(lines[i])
        if not match:
            page.prose.append(lines[i])
            i += 1
            continue
        fence, info = match.groups()
        words = info.split()
        language = words[0] if words else "text"
        flags = {w for w in words[1:] if "=" not in w}
        options = dict(w.split("=", 1) for w in words[1:] if "=" in w)
        if strict and (language not in RUN_LANGUAGES | QUIET_LANGUAGES or flags - FLAGS):
            raise ValueError(f"{path.name}:{i + 1}: unknown fence {info!r}")
        if strict and language in {"toml", "json"} and "file" not in options:
            raise ValueError(f"{path.name}:{i + 1}: a {language} block names its file: {language} file=NAME")
        body = []
        j = i + 1
        while j < len(lines) and lines[j].rstrip() != fence:
            body.append(lines[j])
            j += 1
        if j == len(lines):
            raise ValueError(f"{path.name}:{i + 1}: fence not closed")
        page.blocks.append(Block(path, i + 1, language, flags, options, "\n".join(body) + "\n"))
        page.prose.extend([""] * (j + 1 - i))
        i = j + 1
    return page


# --- console blocks ------------------------------------------------------------------


@dataclass
class Command:
    """A ``$ halfcar ...`` line and what the page says it prints."""

    argv: list[str]
    exit_code: int
    stdout: str
    stderr: str
    line: str


_EXIT = re.compile(r"#\s*exit (\d+)\b")


def console_commands(block: Block) -> list[Command]:
    """The commands of a console block with their expected output."""
    commands: list[Command] = []
    lines = block.text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.startswith("$ "):
            raise ValueError(f"{block.where}: output before any command: {line!r}")
        command, _, note = line[2:].partition(" #")  # a comment runs from " #" to the end of the line
        argv = shlex.split(command)
        note = "#" + note if note else ""
        if not argv or argv[0] != "halfcar":
            raise ValueError(f"{block.where}: only halfcar commands run here: {line!r}")
        code = _EXIT.match(note)
        i += 1
        output = []
        while i < len(lines) and not lines[i].startswith("$ "):
            output.append(lines[i])
            i += 1
        prefix = f"halfcar {argv[1]}:" if len(argv) > 1 else "halfcar:"
        err = [o for o in output if o.startswith(prefix)]
        out = [o for o in output if not o.startswith(prefix)]
        commands.append(Command(argv[1:], int(code.group(1)) if code else 0, _joined(out), _joined(err), line))
    return commands


def _joined(lines: list[str]) -> str:
    text = "\n".join(lines).strip("\n")
    return text + "\n" if text else ""


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``halfcar ARGV`` in this process: (exit code, stdout, stderr)."""
    from halfcar_sym.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help, usage errors
            code = exc.code if isinstance(exc.code, int) else 1
    return code, out.getvalue(), err.getvalue()


def check_command(command: Command, where: str) -> None:
    """Run one command; its exit code and output must be what the page says."""
    code, out, err = run_cli(command.argv)
    context = f"{where}: {command.line}\nstdout:\n{out[:1500]}\nstderr:\n{err[:1500]}"
    assert code == command.exit_code, f"exit {code}, the page says {command.exit_code}\n{context}"
    if command.stdout.startswith("{"):
        json_matches(command.stdout, json.loads(out), context)
    elif command.stdout:
        text_matches(command.stdout, out, context)
    if command.stderr:
        text_matches(command.stderr, err, context)


def text_matches(want: str, got: str, context: str) -> None:
    """doctest's comparison, with ``...`` for any text and runs of blanks as one."""
    checker = doctest.OutputChecker()
    if not checker.check_output(want, got, TEXT_OPTIONS):
        raise AssertionError(f"{context}\n{checker.output_difference(doctest.Example('', want), got, TEXT_OPTIONS)}")


# --- JSON patterns ---------------------------------------------------------------------


@dataclass
class Number:
    """A number as printed: it matches a value that rounds, or is cut, to it."""

    text: str

    def matches(self, value: float) -> bool:
        shown = Decimal(self.text)
        step = Decimal(1).scaleb(shown.as_tuple().exponent)
        exact = Decimal(repr(float(value)))
        return any(exact.quantize(step, rounding=r) == shown for r in (ROUND_HALF_EVEN, ROUND_HALF_UP, ROUND_DOWN))


@dataclass
class Obj:
    members: dict
    open: bool  # ``...`` among the members: other keys may be there


@dataclass
class Arr:
    head: list
    tail: list
    open: bool  # ``...`` among the elements: ``head``, anything, ``tail``


ANY = object()  # ``...`` or ``"..."`` as a value

_TOKEN = re.compile(
    r'\s*(?:(?P<string>"(?:[^"\\]|\\.)*")|(?P<number>-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)'
    r"|(?P<word>true|false|null)|(?P<dots>\.\.\.)|(?P<punct>[{}\[\]:,]))"
)


def parse_pattern(text: str):
    """Parse JSON in which ``...`` stands for left-out members, elements or a value."""
    tokens = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if not match:
            raise ValueError(f"JSON pattern: cannot read {text[pos:pos + 40]!r}")
        kind = match.lastgroup
        tokens.append((kind, match.group(kind)))
        pos = match.end()
    value, end = _value(tokens, 0)
    if end != len(tokens):
        raise ValueError(f"JSON pattern: text after the value: {tokens[end:][:5]}")
    return value


def _value(tokens: list, i: int):
    kind, text = tokens[i]
    if kind == "dots":
        return ANY, i + 1
    if kind == "string":
        return (ANY if text == '"..."' else json.loads(text)), i + 1
    if kind == "number":
        return Number(text), i + 1
    if kind == "word":
        return json.loads(text), i + 1
    if text == "{":
        return _object(tokens, i + 1)
    if text == "[":
        return _array(tokens, i + 1)
    raise ValueError(f"JSON pattern: unexpected {text!r}")


def _object(tokens: list, i: int):
    members, is_open = {}, False
    while tokens[i][1] != "}":
        if tokens[i][0] == "dots":
            is_open, i = True, i + 1
        else:
            key = json.loads(tokens[i][1])
            if tokens[i + 1][1] != ":":
                raise ValueError(f"JSON pattern: ':' expected after {key!r}")
            members[key], i = _value(tokens, i + 2)
        if tokens[i][1] == ",":
            i += 1
    return Obj(members, is_open), i + 1


def _array(tokens: list, i: int):
    head, tail, is_open = [], [], False
    while tokens[i][1] != "]":
        if tokens[i][0] == "dots" and tokens[i + 1][1] in ",]":
            is_open, i = True, i + 1
        else:
            value, i = _value(tokens, i)
            (tail if is_open else head).append(value)
        if tokens[i][1] == ",":
            i += 1
    return Arr(head, tail, is_open), i + 1


def json_matches(pattern_text: str, actual, context: str) -> None:
    """``actual`` (parsed JSON) must match the pattern; numbers to the digits shown."""
    _match(parse_pattern(pattern_text), actual, "$", context)


def _match(pattern, actual, path: str, context: str) -> None:
    def fail(why: str) -> None:
        raise AssertionError(f"{path}: {why}\n{context}")

    if pattern is ANY:
        return
    if isinstance(pattern, Number):
        if isinstance(actual, bool) or not isinstance(actual, int | float):
            fail(f"expected a number {pattern.text}, got {actual!r}")
        if not pattern.matches(actual):
            fail(f"{actual!r} does not round to {pattern.text}")
    elif isinstance(pattern, Obj):
        if not isinstance(actual, dict):
            fail(f"expected an object, got {actual!r}")
        missing = set(pattern.members) - set(actual)
        extra = set(actual) - set(pattern.members)
        if missing:
            fail(f"keys not in the output: {sorted(missing)}")
        if extra and not pattern.open:
            fail(f"keys the page does not show (add them, or '...'): {sorted(extra)}")
        for key, sub in pattern.members.items():
            _match(sub, actual[key], f"{path}.{key}", context)
    elif isinstance(pattern, Arr):
        if not isinstance(actual, list):
            fail(f"expected a list, got {actual!r}")
        shown = len(pattern.head) + len(pattern.tail)
        if len(actual) < shown or (not pattern.open and len(actual) != shown):
            fail(f"{len(actual)} elements, the page shows {shown}{' and more' if pattern.open else ''}")
        for k, sub in enumerate(pattern.head):
            _match(sub, actual[k], f"{path}[{k}]", context)
        for k, sub in enumerate(pattern.tail):
            index = len(actual) - len(pattern.tail) + k
            _match(sub, actual[index], f"{path}[{index}]", context)
    elif pattern != actual or type(pattern) is not type(actual):
        fail(f"expected {pattern!r}, got {actual!r}")


# --- running a page ----------------------------------------------------------------------


def run_python(block: Block, namespace: dict) -> None:
    """Execute a python block in the page's namespace; with ``>>>`` prompts, as a doctest."""
    if ">>>" in block.text:
        test = doctest.DocTestParser().get_doctest(block.text, namespace, block.where, str(block.page), block.line)
        report = io.StringIO()
        runner = doctest.DocTestRunner(optionflags=TEXT_OPTIONS)
        runner.run(test, out=report.write, clear_globs=False)
        namespace.update(test.globs)  # DocTest works on a copy
        assert runner.failures == 0, f"{block.where}: doctest failed\n{report.getvalue()}"
    else:
        exec(compile(block.text, block.where, "exec"), namespace)  # the docs' own example code


def run_page(page: Page, folder: Path, slow: bool) -> int:
    """Run the page's blocks in order with ``folder`` as the working directory; return how many ran.

    The python blocks share one namespace, as the page's reader's session would.
    """
    namespace: dict = {"__name__": "__docs__"}
    ran = 0
    for block in page.blocks:
        if not runnable(block, slow):
            continue
        if block.language == "console":
            for command in console_commands(block):
                check_command(command, block.where)
        elif block.language == "python":
            run_python(block, namespace)
        elif block.language == "toml":
            (folder / block.options["file"]).write_text(block.text)
        elif block.language == "json":
            name = block.options["file"]
            json_matches(block.text, json.loads((folder / name).read_text()), f"{block.where}: {name}")
        ran += 1
    return ran


def runnable(block: Block, slow: bool) -> bool:
    """Whether the block runs in this pass (``slow``: the slow-marked pass, which runs all)."""
    if block.language not in RUN_LANGUAGES or "no-run" in block.flags:
        return False
    return slow or "slow" not in block.flags


# --- links --------------------------------------------------------------------------------

_LINK = re.compile(r"\[([^\]]*)\]\(([^)\s]+)\)")
_CODE_SPAN = re.compile(r"`[^`]*`")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, blanks to hyphens."""
    text = _LINK.sub(r"\1", heading).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Page) -> set[str]:
    """Every heading anchor of a page (repeats get ``-1``, ``-2``, as on GitHub)."""
    seen: dict[str, int] = {}
    out = set()
    for line in page.prose:
        match = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if match:
            base = slug(match.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(page: Page) -> list[tuple[int, str]]:
    """Relative link targets outside code: (line number, target)."""
    found = []
    for k, line in enumerate(page.prose, start=1):
        for match in _LINK.finditer(_CODE_SPAN.sub("", line)):
            target = match.group(2)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", target):
                found.append((k, target))
    return found
