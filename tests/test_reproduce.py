"""``halfcar reproduce``: sections, numbers equal to the commands' JSON, determinism, no partial report."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from halfcar_sym.cli import main
from halfcar_sym.core.io import OUTPUT_MANIFEST, output_folder, read_output_manifest
from halfcar_sym.report import reproduce as reproduce_module
from halfcar_sym.report.claims import lookup
from halfcar_sym.report.reproduce import reproduce
from halfcar_sym.report.response_sections import below_split_share

SECTION_TITLES = (
    "## Summary",
    "### Characteristic polynomial",
    "### Routh-Hurwitz at tau = 0",
    "### Stability chart (Fig. 2)",
    "### Optimum (eq. 7)",
    "### Frequency response (Fig. 3)",
    "### Time histories and RMS (Figs. 4-8, Table 2)",
)


@pytest.fixture(scope="module")
def report_run(tmp_path_factory):
    """One full report (both models) by the command, as ``make demo`` writes it: its folder and JSON."""
    folder = tmp_path_factory.mktemp("report")
    buffer = io.StringIO()
    with contextlib.chdir(folder), contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(io.StringIO()):
        assert main(["reproduce", "--out", "rep", "--json"]) == 0
    return folder / "rep", json.loads(buffer.getvalue())


@pytest.fixture(scope="module")
def report(report_run):
    return report_run[0]


def _run_json(argv: list[str], cwd) -> dict:
    buffer = io.StringIO()
    with contextlib.chdir(cwd), contextlib.redirect_stdout(buffer):
        assert main(argv) == 0
    return json.loads(buffer.getvalue())


def test_every_section_and_figure_present(report):
    text = (report / "README.md").read_text()
    for title in SECTION_TITLES:
        assert title in text
    for name in (line.split("(")[1].rstrip(")") for line in text.splitlines() if line.startswith("![")):
        assert (report / name).is_file() and (report / name).stat().st_size > 1000
    assert "/work" not in text


def test_summary_numbers_equal_command_json(report, tmp_path):
    summary = json.loads((report / "summary.json").read_text())
    claims = summary["claims"]
    assert len(claims) >= 10
    text = (report / "README.md").read_text()
    seen = {}
    for claim in claims:
        assert claim["verdict"] in ("reproduced", "differs")
        if claim["model"] != "halfcar":
            continue  # the paper's matrix runs the same commands: one model's are checked
        assert claim["ours"].replace("|", "\\|") in text
        for source in claim["sources"]:
            argv = source["command"][1:]
            key = json.dumps(argv)
            if key not in seen:
                seen[key] = _run_json(argv, tmp_path)
            got = lookup(seen[key], tuple(source["path"]))
            if source["value"] is None and isinstance(got, list):
                continue  # arrays: checked through the derived number below
            assert got == source["value"], (claim["claim"], source)
    fig3 = [c for c in claims if c["claim"].startswith("Fig. 3")][0]
    data = seen[json.dumps(fig3["sources"][0]["command"][1:])]
    share = below_split_share(np.array(data["frequency_hz"]), np.array(data["passive"]["objective"]),
                              np.array(data["objective"]))
    assert fig3["ours"].startswith(f"{100 * share:.0f} % ")


def _model_part(text: str, name: str) -> str:
    """The ``## Model `name``` part of a report's README.md, up to the next level-2 heading."""
    start = text.index(f"## Model `{name}`")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def test_a_second_run_gives_the_same_bytes(report, tmp_path):
    """A second run (the paper's matrix alone, the quick case; every run is seeded), in this process and
    without a helper, gives the full report's bytes for all they share: figures, claims, the model's part."""
    again = tmp_path / "again"
    reproduce(again, "halfcar-paper", quiet=True)
    figures = sorted(p.name for p in again.iterdir() if p.suffix == ".png")
    assert len(figures) == 5 and all(name.startswith("halfcar-paper-") for name in figures)
    for name in figures:
        assert (again / name).read_bytes() == (report / name).read_bytes(), name
    text, full = (again / "README.md").read_text(), (report / "README.md").read_text()
    assert _model_part(text, "halfcar-paper") == _model_part(full, "halfcar-paper")
    claims = json.loads((report / "summary.json").read_text())["claims"]
    assert json.loads((again / "summary.json").read_text())["claims"] == \
        [c for c in claims if c["model"] == "halfcar-paper"]


@pytest.mark.slow
def test_two_runs_identical(report, tmp_path):
    """The whole report, design sections included, twice: the same bytes."""
    again = tmp_path / "again"
    reproduce(again, "both", quiet=True)
    for path in sorted(report.iterdir()):
        assert (again / path.name).read_bytes() == path.read_bytes(), path.name


def test_both_models_and_cli(report_run):
    folder, data = report_run
    assert {c["model"] for c in data["claims"]} == {"halfcar", "halfcar-paper"}
    text = (folder / "README.md").read_text()
    assert "## Model `halfcar`" in text and "## Model `halfcar-paper`" in text


def test_interrupted_run_leaves_no_report(tmp_path, monkeypatch):
    def broken(ctx):
        raise KeyboardInterrupt

    sections = list(reproduce_module.SECTIONS)
    sections[3] = ("optimum", broken)
    monkeypatch.setattr(reproduce_module, "SECTIONS", tuple(sections))
    out = tmp_path / "report"
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, "halfcar", quiet=True)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
    # An earlier complete report survives an interrupted rebuild untouched.
    with output_folder(out, "reproduce") as staged:
        (staged.path / "README.md").write_text("old report")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, "halfcar", quiet=True)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_report_folder_lists_what_it_holds(report):
    manifest = read_output_manifest(report)
    assert manifest["command"] == "reproduce"
    assert manifest["files"] == sorted(p.name for p in report.iterdir() if p.name != OUTPUT_MANIFEST)


def test_report_equals_the_committed_one(report):
    """The committed ``report/`` is what ``halfcar reproduce`` writes: same text, summary numbers to 1e-12."""
    from pathlib import Path

    from tests.report_compare import report_differences

    committed = Path(__file__).resolve().parents[1] / "report"
    assert report_differences(committed, report) == []
