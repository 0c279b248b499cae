"""Run every benchmark module ``bench/bench_*.py`` (each has ``main()``), in name order.

Each module runs in a fresh interpreter, so one benchmark's imports (for
example a baseline library that configures logging) cannot disturb another,
and in an empty temporary working directory, so nothing a benchmark or a
baseline does depends on (or writes into) the folder ``make bench`` ran in:
jitcdde, for one, builds its C module with setuptools, which reads any
``pyproject.toml`` in the working directory.
``python -m bench [NAME ...]`` runs only the modules whose names contain one of NAME.
"""

from __future__ import annotations

import os
import pkgutil
import subprocess
import sys
import tempfile
from pathlib import Path


def run_module(name: str, root: Path) -> int:
    """Run ``bench.<name>.main()`` from the project at ``root`` in a fresh interpreter and empty folder; exit code."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(root), os.environ.get("PYTHONPATH")))))
    code = f"import bench.{name} as b; b.main()"
    with tempfile.TemporaryDirectory(prefix="halfcar-bench-") as cwd:
        return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env).returncode


def main(argv: list[str]) -> int:
    """Run the selected benchmark modules; non-zero if one of them failed."""
    here = Path(__file__).parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    failed = []
    for name in names:
        print(f"== {name}", flush=True)
        if run_module(name, here.parent) != 0:
            failed.append(name)
        print(flush=True)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
