"""Output files written atomically (temporary file, then rename), and progress on stderr.

A failed or interrupted command never leaves a half-written file behind.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _replace_into(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    path = Path(path)
    _replace_into(path, text.encode("utf-8"))
    return path


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    _replace_into(path, data)
    return path


def write_csv(path: str | Path, header: Sequence[str], columns: Sequence[np.ndarray], fmt: str = "%.10g") -> Path:
    """Columns of equal length as CSV with a header row, atomically."""
    data = np.column_stack([np.asarray(c, dtype=float) for c in columns]) if columns else np.empty((0, 0))
    buffer = io.StringIO()
    np.savetxt(buffer, data, delimiter=",", header=",".join(header), comments="", fmt=fmt)
    return write_text(path, buffer.getvalue())


def write_npz(path: str | Path, **arrays: np.ndarray) -> Path:
    """``numpy.savez_compressed`` atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return write_bytes(path, buffer.getvalue())


def save_figure(fig: object, path: str | Path, dpi: int = 120) -> Path:
    """Save a matplotlib figure as PNG atomically, with no timestamp metadata (reproducible bytes)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})  # type: ignore[attr-defined]
    return write_bytes(path, buffer.getvalue())


@contextlib.contextmanager
def staged_directory(dest: str | Path) -> Iterator[Path]:
    """Build a folder in a temporary sibling, then rename it over ``dest`` (old one replaced).

    If the body raises (or is interrupted) the temporary folder is removed and
    ``dest`` is left as it was.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}."))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
        if dest.exists():
            old = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".{dest.name}.old."))
            os.replace(dest, old / dest.name)
            os.replace(tmp, dest)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


class Progress:
    """A progress bar on stderr that appears only once the work has run ``after`` seconds.

    Use ``update(done)`` as work advances and ``close()`` at the end; it is
    silent when ``enabled`` is false (e.g. under ``--json`` piping nothing to a terminal).
    """

    def __init__(self, total: int, label: str, after: float = 2.0, enabled: bool = True) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.after = after
        self.enabled = enabled
        self.start = time.perf_counter()
        self.shown = False

    def update(self, done: int) -> None:
        """Report ``done`` of ``total`` units."""
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        if elapsed < self.after and not self.shown:
            return
        self.shown = True
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}% {elapsed:6.1f} s")
        sys.stderr.flush()

    def close(self) -> None:
        """Finish the bar's line if it was shown."""
        if self.shown:
            self.update(self.total)
            sys.stderr.write("\n")
            sys.stderr.flush()
