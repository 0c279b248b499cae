"""The sweep folder: its ``sweep.json`` marker, what a sweep writes there, and what a rerun may find.

A sweep keeps its own rule instead of ``core.io.output_folder`` (which stages
a whole folder and renames it into place): chunk files land one by one as
they finish, so that a stopped sweep can resume.  ``DIR/sweep.json`` marks the
folder and records the arguments; a rerun with the same arguments resumes,
anything else is refused.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
from collections.abc import Iterator
from pathlib import Path

from halfcar_sym.core.errors import OutputError
from halfcar_sym.core.io import write_text
from halfcar_sym.core.params import ParameterError
from halfcar_sym.sweep.config import HISTOGRAMS
from halfcar_sym.sweep.files import chunk_name

MANIFEST = "sweep.json"
SUMMARY = "summary.json"


def own_names(manifest: dict) -> set[str]:
    """The names a sweep with ``manifest`` writes into its folder."""
    n_chunks = -(-int(manifest["samples"]) // int(manifest["chunk"]))
    names = {MANIFEST, SUMMARY, *(chunk_name(i, manifest["format"]) for i in range(n_chunks))}
    return names | {f"hist_{column}.png" for column in HISTOGRAMS[manifest["analysis"]]}


def _leftover(name: str, own: set[str]) -> bool:
    """Whether ``name`` is the temporary file of an atomic write of ``own`` that a killed run left behind."""
    return name.startswith(".") and name.endswith(".tmp") and name[1:].rsplit(".", 2)[0] in own


def prepare_folder(folder: Path, manifest: dict, create: bool = True) -> None:
    """Create ``folder`` with its manifest, or check that the folder holds this sweep and nothing else.

    ``OutputError`` or ``ParameterError`` unless ``folder`` is new, empty, or
    holds this very sweep.  With ``create``, temporary files that a killed run
    left behind are removed.
    """
    path = folder / MANIFEST
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"out {folder} is not a folder")
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"out {folder}: unreadable {MANIFEST} ({exc})") from None
        if old != manifest:
            diff = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
            raise ParameterError(
                f"out {folder} holds a different sweep ({', '.join(diff)} differ); use another out folder or remove it"
            )
        own = own_names(manifest)
        names = sorted(p.name for p in folder.iterdir())
        foreign = [n for n in names if n not in own and not _leftover(n, own)]
        if foreign:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise OutputError(f"out {folder} holds {foreign[0]}{more}, which this sweep did not write; "
                              "move it away or use another out folder")
        if create:
            remove_leftovers(folder, manifest)
        return
    if folder.exists() and any(folder.iterdir()):
        raise OutputError(f"out {folder} exists, is not empty and holds no {MANIFEST}; use another folder")
    if create:
        write_text(path, json.dumps(manifest, indent=2) + "\n")


def remove_leftovers(folder: Path, manifest: dict) -> None:
    """Remove the temporary files of atomic writes that a killed run (or a killed worker) left in ``folder``."""
    own = own_names(manifest)
    for path in folder.iterdir():
        if _leftover(path.name, own):
            path.unlink(missing_ok=True)


@contextlib.contextmanager
def sweep_folder(out: str | Path | None) -> Iterator[Path]:
    """``out``, or (``None``) a temporary folder removed on exit."""
    if out is not None:
        yield Path(out)
        return
    with tempfile.TemporaryDirectory(prefix="halfcar-sweep-") as tmp:
        yield Path(tmp)


__all__ = ["MANIFEST", "SUMMARY", "own_names", "prepare_folder", "remove_leftovers", "sweep_folder"]
