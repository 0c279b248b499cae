"""``python -m bench`` runs each benchmark outside the project folder (issue 15: jitcdde read our pyproject.toml)."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

from bench.__main__ import run_module

PROBE = textwrap.dedent(
    """
    import json
    import os


    def main():
        with open(os.environ["BENCH_PROBE_OUT"], "w") as handle:
            json.dump({"cwd": os.getcwd(), "files": os.listdir(".")}, handle)
    """
)


def test_benchmark_runs_in_an_empty_folder_outside_the_project(tmp_path: Path, monkeypatch) -> None:
    """The probe benchmark sees an empty working directory, not the project root (whose pyproject.toml
    setuptools would read), and still imports the project's ``bench`` package."""
    import json

    root = tmp_path / "project"
    (root / "bench").mkdir(parents=True)
    (root / "bench" / "__init__.py").write_text("")
    (root / "bench" / "bench_probe.py").write_text(PROBE)
    (root / "pyproject.toml").write_text('[project]\nname = "x"\nlicense = "MIT"\n')
    out = tmp_path / "probe.json"
    monkeypatch.setenv("BENCH_PROBE_OUT", str(out))
    monkeypatch.chdir(root)
    assert run_module("bench_probe", root) == 0
    seen = json.loads(out.read_text())
    assert Path(seen["cwd"]).resolve() != root.resolve()
    assert seen["files"] == []
    assert not os.path.exists(seen["cwd"])  # removed afterwards


def test_a_failing_benchmark_gives_its_exit_code(tmp_path: Path) -> None:
    root = tmp_path / "project"
    (root / "bench").mkdir(parents=True)
    (root / "bench" / "__init__.py").write_text("")
    (root / "bench" / "bench_fails.py").write_text("def main():\n    raise SystemExit(3)\n")
    assert run_module("bench_fails", root) == 3
