"""Output folders: a command writes a new folder or one it wrote before, whole; nothing a user owns is touched.

The reference in every test is the file tree itself: a byte-for-byte snapshot
of the folder (and its parent) before the command, compared with the tree after.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from halfcar_sym import __version__
from halfcar_sym.cli import main
from halfcar_sym.core.errors import OutputError
from halfcar_sym.core.io import OUTPUT_MANIFEST, check_output_folder, output_folder, read_output_manifest, write_text

ROOT = Path(__file__).resolve().parents[1]
FRF = ["frf", "--gain", "-1e5", "--delay", "0.02", "--points", "11"]
SCAN = ["scan", "--gain", "-2e5", "2e5", "--delay", "0", "0.1"]
SIMULATE = ["simulate", "--gain", "-1e5", "--delay", "0.02", "--t-end", "0.2", "--rate", "50"]


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry below ``folder`` (hidden ones included): file bytes, ``None`` for a folder."""
    tree: dict[str, bytes | None] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs:
            tree[os.path.relpath(os.path.join(root, name), folder)] = None
        for name in files:
            tree[os.path.relpath(os.path.join(root, name), folder)] = Path(root, name).read_bytes()
    return tree


def cli(argv: list[str], capsys) -> tuple[int, str]:
    """``halfcar ARGV`` in this process: (exit code, stderr)."""
    code = main(argv)
    return code, capsys.readouterr().err


def write_files(dest: Path, command: str, files: dict[str, str]) -> None:
    with output_folder(dest, command) as staged:
        for name, text in files.items():
            write_text(staged.path / name, text)


# ---------------------------------------------------------------------------------------------- the helper


def test_new_folder_holds_the_files_and_a_manifest_of_them(tmp_path):
    dest = tmp_path / "a" / "b" / "out"  # missing parents are created
    write_files(dest, "scan", {"x.csv": "1\n", "sub/y.txt": "2\n"})
    assert snapshot(tmp_path / "a") == {
        "b": None, "b/out": None, "b/out/sub": None,
        f"b/out/{OUTPUT_MANIFEST}": (dest / OUTPUT_MANIFEST).read_bytes(),
        "b/out/x.csv": b"1\n", "b/out/sub/y.txt": b"2\n",
    }
    manifest = json.loads((dest / OUTPUT_MANIFEST).read_text())
    assert manifest == {"written_by": "halfcar-sym", "command": "scan", "version": __version__,
                        "files": ["sub/y.txt", "x.csv"]}


def test_rerun_replaces_exactly_the_set_it_wrote(tmp_path):
    dest = tmp_path / "out"
    write_files(dest, "frf", {"a.txt": "old a\n", "b.txt": "old b\n"})
    write_files(dest, "frf", {"b.txt": "new b\n", "c.txt": "new c\n"})
    tree = snapshot(dest)
    assert {k: v for k, v in tree.items() if k != OUTPUT_MANIFEST} == {"b.txt": b"new b\n", "c.txt": b"new c\n"}
    assert read_output_manifest(dest)["files"] == ["b.txt", "c.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing set aside is left


def test_an_empty_folder_is_used(tmp_path):
    (tmp_path / "out").mkdir()
    write_files(tmp_path / "out", "frf", {"a.txt": "a\n"})
    assert (tmp_path / "out" / "a.txt").read_text() == "a\n"


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: (d.mkdir(), (d / "keep.txt").write_text("k\n")), "did not write"),
        (lambda d: d.write_text("my notes\n"), "is a file"),
        (lambda d: d.symlink_to(d.parent), "symbolic link"),
    ],
    ids=["foreign-folder", "file", "symlink"],
)
def test_what_the_package_did_not_write_is_refused_untouched(tmp_path, make, message):
    dest = tmp_path / "out"
    make(dest)
    before = snapshot(tmp_path)
    ran = []
    with pytest.raises(OutputError, match=message):
        with output_folder(dest, "frf"):
            ran.append(True)
    with pytest.raises(OutputError, match=message):
        check_output_folder(dest, "frf")
    assert ran == [] and snapshot(tmp_path) == before
    assert os.path.islink(dest) == (message == "symbolic link")


@pytest.mark.parametrize("extra", ["notes.txt", "sub"], ids=["file", "empty-folder"])
def test_a_foreign_entry_in_its_own_folder_is_refused(tmp_path, extra):
    dest = tmp_path / "out"
    write_files(dest, "frf", {"a.txt": "a\n"})
    (dest / "notes.txt").write_text("mine\n") if extra == "notes.txt" else (dest / "sub").mkdir()
    before = snapshot(tmp_path)
    with pytest.raises(OutputError, match=f"holds {extra}, not written by halfcar frf"):
        write_files(dest, "frf", {"a.txt": "new\n"})
    assert snapshot(tmp_path) == before


def test_another_commands_folder_is_refused(tmp_path):
    dest = tmp_path / "out"
    write_files(dest, "scan", {"chart.csv": "1\n"})
    before = snapshot(tmp_path)
    with pytest.raises(OutputError, match="holds the output of halfcar scan"):
        write_files(dest, "frf", {"frf.csv": "2\n"})
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("dest", [".", "", "..", "sub/..", "sub/../.."], ids=["dot", "empty", "up", "sub-up", "up2"])
def test_the_current_folder_and_its_parents_are_refused_without_litter(tmp_path, monkeypatch, dest):
    work = tmp_path / "work"
    (work / "sub").mkdir(parents=True)
    monkeypatch.chdir(work)
    before = snapshot(tmp_path)
    with pytest.raises(OutputError, match="is the current folder or holds it"):
        write_files(Path(dest), "frf", {"a.txt": "a\n"})
    assert snapshot(tmp_path) == before


def test_an_interrupted_run_leaves_the_old_folder_byte_identical(tmp_path):
    dest = tmp_path / "out"
    write_files(dest, "scan", {"chart.csv": "old\n", "scan.png": "old png\n"})
    before = snapshot(tmp_path)
    with pytest.raises(KeyboardInterrupt), output_folder(dest, "scan") as staged:
        write_text(staged.path / "chart.csv", "new, 2000 x 2000\n")
        raise KeyboardInterrupt
    assert snapshot(tmp_path) == before


def test_a_failed_run_removes_the_parents_it_made(tmp_path):
    with pytest.raises(RuntimeError), output_folder(tmp_path / "a" / "b" / "out", "frf") as staged:
        write_text(staged.path / "frf.csv", "x\n")
        raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []


def test_a_file_added_while_the_command_ran_is_kept(tmp_path):
    dest = tmp_path / "out"
    write_files(dest, "frf", {"frf.csv": "old\n"})
    with pytest.raises(OutputError, match="holds late.txt"), output_folder(dest, "frf") as staged:
        write_text(staged.path / "frf.csv", "new\n")
        (dest / "late.txt").write_text("the user's\n")
    assert snapshot(dest) == {"frf.csv": b"old\n", "late.txt": b"the user's\n",
                              OUTPUT_MANIFEST: (dest / OUTPUT_MANIFEST).read_bytes()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failed_swap_puts_the_old_folder_back(tmp_path, monkeypatch):
    dest = tmp_path / "out"
    write_files(dest, "frf", {"frf.csv": "old\n"})
    before = snapshot(tmp_path)
    real_rename = os.rename
    calls = []

    def second_fails(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:  # old folder aside (1), new folder in (2): fail the second
            raise OSError(28, "No space left on device")
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", second_fails)
    with pytest.raises(OSError, match="No space"):
        write_files(dest, "frf", {"frf.csv": "new\n"})
    assert len(calls) == 3 and snapshot(tmp_path) == before


def test_the_committed_report_is_the_report_commands_own_folder():
    """``make demo`` (= ``halfcar reproduce --out report``) on a fresh clone may refresh the committed report."""
    check_output_folder(ROOT / "report", "reproduce")
    manifest = read_output_manifest(ROOT / "report")
    committed = sorted(p.name for p in (ROOT / "report").iterdir() if p.name != OUTPUT_MANIFEST)
    assert manifest["command"] == "reproduce" and manifest["files"] == committed


# ---------------------------------------------------------------------------------------------- the commands


@pytest.mark.parametrize(
    "argv", [FRF, [*SCAN, "--grid", "3", "3"], SIMULATE, ["reproduce", "--model", "halfcar"]],
    ids=["frf", "scan", "simulate", "reproduce"],
)
def test_commands_keep_a_users_folder_and_exit_2(tmp_path, capsys, argv):
    d = tmp_path / "d"
    d.mkdir()
    (d / "keep.txt").write_text("k\n")
    code, err = cli([*argv, "--out", str(d)], capsys)
    assert code == 2 and err.count("\n") == 1 and "did not write" in err and str(d) in err
    assert snapshot(tmp_path) == {"d": None, "d/keep.txt": b"k\n"}


@pytest.mark.parametrize("out", ["notes.txt", "."], ids=["file", "dot"])
def test_frf_refuses_a_file_and_the_current_folder(tmp_path, monkeypatch, capsys, out):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("n\n")
    code, err = cli([*FRF, "--out", out], capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("halfcar frf: error: output folder")
    assert snapshot(tmp_path) == {"notes.txt": b"n\n"}


def test_scan_rerun_replaces_its_folder_and_an_interrupted_one_leaves_it(tmp_path, capsys, monkeypatch):
    out = tmp_path / "scan"
    assert cli([*SCAN, "--grid", "3", "3", "--out", str(out)], capsys)[0] == 0
    assert cli([*SCAN, "--grid", "4", "3", "--out", str(out)], capsys)[0] == 0
    rows = np.loadtxt(out / "chart.csv", delimiter=",", skiprows=1)
    assert rows.shape == (12, 3)  # the second run's 4 x 3 cells, not the first's
    assert read_output_manifest(out)["files"] == sorted(
        ["chart.csv", "chart.npz", "intervals.csv", "crossings.csv", "scan.png"])
    before = snapshot(tmp_path)

    def interrupted(fig, path, dpi=120):  # scan.png comes last: chart.csv and the rest are written by then
        raise KeyboardInterrupt

    monkeypatch.setattr("halfcar_sym.cli.scan.save_figure", interrupted)
    code, err = cli([*SCAN, "--grid", "6", "5", "--out", str(out)], capsys)
    assert code == 130 and "interrupted" in err
    assert snapshot(tmp_path) == before


def test_simulate_interrupted_after_its_first_figure_leaves_the_old_run(tmp_path, capsys, monkeypatch):
    out = tmp_path / "simulation"
    assert cli([*SIMULATE, "--out", str(out)], capsys)[0] == 0
    before = snapshot(tmp_path)
    assert len([k for k in before if k.endswith(".png")]) == 5
    from halfcar_sym.cli import simulate

    real = simulate.save_figure
    saved = []

    def once_then_interrupt(fig, path, dpi=120):
        if saved:
            raise KeyboardInterrupt
        saved.append(real(fig, path, dpi))
        return saved[-1]

    monkeypatch.setattr(simulate, "save_figure", once_then_interrupt)
    code, err = cli([*SIMULATE, "--rate", "20", "--out", str(out)], capsys)
    assert code == 130 and len(saved) == 1
    assert snapshot(tmp_path) == before
