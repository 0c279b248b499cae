"""Output files written atomically (temporary file, then rename), output folders staged whole, progress on stderr.

A failed or interrupted command never leaves a half-written file behind, and
never deletes or mixes into a folder it did not write (``output_folder``).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import secrets
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from halfcar_sym.core.errors import OutputError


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


#: The manifest of a folder a command wrote: which command, which package version, which files.
OUTPUT_MANIFEST = ".halfcar-output.json"
WRITER = "halfcar-sym"


@dataclass(frozen=True)
class StagedOutput:
    """A command's output being built: write into ``path`` (a temporary folder); it becomes ``dest``."""

    path: Path
    dest: Path

    def final(self, written: str | Path) -> Path:
        """Where a file written into ``path`` will be once the folder is in place."""
        return self.dest / Path(written).relative_to(self.path)


def _resolve(dest: Path) -> Path:
    """The real path of ``dest``; ``OutputError`` for a link, the current folder or one holding it."""
    where = f"output folder {dest}"
    if dest.is_symlink():
        raise OutputError(f"{where}: is a symbolic link; give the folder it points to, or a new one")
    full = dest.resolve()
    cwd = Path.cwd().resolve()
    if full == cwd or full in cwd.parents:
        raise OutputError(f"{where}: is the current folder or holds it; give a new folder inside it")
    if full.exists() and os.path.ismount(full):
        raise OutputError(f"{where}: is a mount point; give a new folder inside it")
    return full


def _entries(folder: Path) -> list[str]:
    """Every file and folder below ``folder``, as relative POSIX paths (links not followed)."""
    found = []
    for root, dirs, files in os.walk(folder):
        base = Path(root).relative_to(folder)
        found += [(base / name).as_posix() for name in dirs + files]
    return sorted(found)


def read_output_manifest(folder: str | Path) -> dict | None:
    """The manifest of a folder a command wrote, or ``None`` if it has none or one not of this package."""
    try:
        data = json.loads((Path(folder) / OUTPUT_MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = (
        isinstance(data, dict)
        and data.get("written_by") == WRITER
        and isinstance(data.get("command"), str)
        and isinstance(data.get("files"), list)
        and all(isinstance(f, str) for f in data["files"])
    )
    return data if ok else None


def _check_target(full: Path, dest: Path, command: str) -> None:
    """``OutputError`` unless ``full`` is new, empty, or holds exactly what ``command`` wrote there."""
    where = f"output folder {dest}"
    above = full.parent
    while not above.exists():
        above = above.parent
    if not above.is_dir():
        raise OutputError(f"{where}: {above} is a file, not a folder")
    if not full.exists():
        return
    if not full.is_dir():
        raise OutputError(f"{where}: is a file, not a folder; give a new folder")
    entries = _entries(full)
    if not entries:
        return
    manifest = read_output_manifest(full)
    if manifest is None:
        raise OutputError(f"{where}: holds files this package did not write (no valid {OUTPUT_MANIFEST}); "
                          "give a new folder")
    if manifest["command"] != command:
        raise OutputError(f"{where}: holds the output of halfcar {manifest['command']}; give another folder")
    own = {OUTPUT_MANIFEST, *manifest["files"]}
    own |= {parent.as_posix() for name in manifest["files"] for parent in PurePosixPath(name).parents}
    foreign = [e for e in entries if e not in own]
    if foreign:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise OutputError(f"{where}: holds {foreign[0]}{more}, not written by halfcar {command}; "
                          "move it away or give another folder")


def check_output_folder(dest: str | Path, command: str) -> None:
    """``OutputError`` (one line) unless ``command`` may write its folder at ``dest``; touches nothing.

    Allowed: a path that does not exist yet, an empty folder, or a folder that
    ``command`` wrote before and that holds nothing beyond its manifest.
    """
    dest = Path(dest)
    _check_target(_resolve(dest), dest, command)


def _make_parents(folder: Path, made: list[Path]) -> None:
    """Create ``folder`` and its missing parents, outermost first, appending each to ``made``."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        folder = folder.parent
    for path in reversed(missing):
        path.mkdir()
        made.append(path)


def _write_output_manifest(folder: Path, command: str) -> None:
    from halfcar_sym import __version__

    files = [e for e in _entries(folder) if not (folder / e).is_dir() or (folder / e).is_symlink()]
    data = {"written_by": WRITER, "command": command, "version": __version__, "files": files}
    write_text(folder / OUTPUT_MANIFEST, json.dumps(data, indent=1) + "\n")


def _swap_in(new: Path, dest: Path) -> None:
    """Rename ``new`` to ``dest``; an old ``dest`` is renamed aside first and removed after."""
    if not dest.exists():
        os.rename(new, dest)
        return
    aside = dest.parent / f".{dest.name}.old-{secrets.token_hex(4)}"
    os.rename(dest, aside)
    try:
        os.rename(new, dest)
    except BaseException:
        os.rename(aside, dest)
        raise
    shutil.rmtree(aside, ignore_errors=True)


@contextlib.contextmanager
def output_folder(dest: str | Path, command: str) -> Iterator[StagedOutput]:
    """Build ``command``'s output folder in a temporary sibling, then put it at ``dest`` whole.

    ``dest`` must be new, an empty folder, or a folder that ``command`` wrote
    before holding nothing beyond its manifest (else ``OutputError``, before
    anything is touched; checked again just before the swap).  Missing parent
    folders are created.  At the end the manifest ``OUTPUT_MANIFEST`` (command,
    package version, the files written; no time stamps) is added and the
    folder replaces ``dest``.  If the body raises or is interrupted, ``dest``
    is left as it was and nothing else remains (parents created are removed
    again if still empty).
    """
    shown = Path(dest)
    full = _resolve(shown)
    _check_target(full, shown, command)
    made: list[Path] = []
    staging = None
    try:
        _make_parents(full.parent, made)
        staging = Path(tempfile.mkdtemp(dir=full.parent, prefix=f".{full.name}.new-"))
        yield StagedOutput(staging, shown)
        _write_output_manifest(staging, command)
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes 0700
        _check_target(full, shown, command)  # the folder may have changed while the command ran
        _swap_in(staging, full)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for path in reversed(made):
            with contextlib.suppress(OSError):
                path.rmdir()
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
