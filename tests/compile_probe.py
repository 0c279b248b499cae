"""Run Python code in a fresh interpreter with an empty numba cache and list every function numba compiles.

The list comes from numba's ``numba:compile`` event (a dispatcher's qualified name per compilation).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_PRELUDE = r"""
import json, sys
from numba.core import event

compiled = []


class Listener(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        compiled.append(f"{f.__module__}.{f.__qualname__}")

    def on_end(self, ev):
        pass


event.register("numba:compile", Listener())
"""


def compiled_by(code: str, folder: Path) -> tuple[list[str], object]:
    """``(functions compiled, the JSON value code printed as its last line)`` of ``code`` run in ``folder``
    with an empty numba cache there; ``code`` sets ``result`` (any JSON value) for the second."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(folder / "numba-cache"))
    script = _PRELUDE + code + "\njson.dump({'compiled': compiled, 'result': result}, sys.stdout)\n"
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=folder,
                         check=True)
    out = json.loads(res.stdout)
    return out["compiled"], out["result"]
