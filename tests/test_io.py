"""Atomic output files: ordinary permissions, nothing left behind on failure."""

from __future__ import annotations

import os
import stat

import pytest

from halfcar_sym.core.io import output_folder, write_text


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_written_files_have_ordinary_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        path = write_text(tmp_path / "a" / "out.txt", "x\n")
        assert path.read_text() == "x\n"
        assert _mode(path) == 0o644
        with output_folder(tmp_path / "report", "reproduce") as staged:
            write_text(staged.path / "README.md", "r\n")
        assert _mode(tmp_path / "report") == 0o755
        assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "report"]
    finally:
        os.umask(mask)


def test_failed_write_leaves_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = write_text(tmp_path / "out.txt", "old\n")

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_text(path, "new\n")
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]
