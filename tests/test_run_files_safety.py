"""The files of a run are safe: a user's files are never removed, a set is published
whole (also when a signal arrives while it is written), two runs never share a folder, and
an output that cannot be written or encoded, or a vanished working folder, is one line
with the right exit status (2 only if nothing was solved)."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import h5py
import pytest
from mpi4py import MPI

from dolfinx_cell import cli
from dolfinx_cell.errors import Interrupted
from dolfinx_cell.io import files as io_files
from dolfinx_cell.io.runfiles import RunFiles

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ["sphere", "--h", "0.5", "--h-surface", "none", "--degree", "1", "--order", "1"]
BLOCK = ["block", "--dt", "1", "--t-end", "3"]


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, **extra)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ------------------------------------------------------------------ item 8: user files
def test_a_complete_run_keeps_the_users_files(cli_main, tmp_path):
    """The issue's case: files named like the scene but not written by it survive."""
    mine = {"sphere.py": "x", "sphere_notes.txt": "notes", "sphere.backup.json": "{}",
            "sphere.geo": "geo"}
    for name, text in mine.items():
        (tmp_path / name).write_text(text)
    time.sleep(0.05)  # the old rule removed every sphere.* older than the run
    assert cli_main(SPHERE + ["--out", str(tmp_path)])[0] == 0
    run_set = ["sphere.csv", "sphere.h5", "sphere.json", "sphere.xdmf"]
    assert _names(tmp_path) == sorted([*mine, *run_set])  # no lock, staging or reserve left
    for name, text in mine.items():
        assert (tmp_path / name).read_text() == text
    assert json.loads((tmp_path / "sphere.json").read_text())["files"] == run_set


def _set(folder: Path, stem: str, figures: list[str], complete: bool,
         files: RunFiles | None = None) -> list[str]:
    """Publish a set of ``stem`` with the given figure suffixes (no solve)."""
    def draw(staging: Path, name: str) -> None:
        for suffix in figures:
            (staging / f"{name}{suffix}").write_text(f"{name}{suffix}")

    own = files is None
    files = RunFiles(folder, stem) if own else files
    try:
        return files.write({"stopped": None if complete else "failed"},
                           [{"t": 0.0, "x": 1.0}], complete, draw)
    finally:
        if own:
            files.close()


def test_only_the_earlier_sets_own_files_are_replaced(tmp_path):
    """A complete set replaces the names in the earlier complete set's manifest and the
    partial set; a partial set leaves the complete one untouched."""
    (tmp_path / "sphere_mine.png").write_text("mine")  # like a figure, but never written
    first = _set(tmp_path, "sphere", [".png", "_old.png"], complete=True)
    assert first == ["sphere.csv", "sphere.json", "sphere.png", "sphere_old.png"]
    before = {n: (tmp_path / n).read_bytes() for n in first}
    partial = _set(tmp_path, "sphere", [".png"], complete=False)
    assert partial == ["sphere.partial.csv", "sphere.partial.json", "sphere.partial.png"]
    assert {n: (tmp_path / n).read_bytes() for n in first} == before  # untouched
    (tmp_path / "sphere.partial.h5").write_text("an older partial pair")  # a fixed name
    second = _set(tmp_path, "sphere", [".png"], complete=True)
    assert _names(tmp_path) == sorted(second + ["sphere_mine.png"])
    assert (tmp_path / "sphere_mine.png").read_text() == "mine"


def test_a_manifest_cannot_name_files_outside_the_scene(tmp_path):
    """A hand-edited manifest naming other files or paths removes none of them."""
    (tmp_path / "data.csv").write_text("keep")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "sphere.csv").write_text("keep")
    (tmp_path / "sphere.json").write_text(json.dumps(
        {"files": ["data.csv", "../x", "sub/sphere.csv", "sphere_x/..", ".sphere.lock"]}))
    _set(tmp_path, "sphere", [], complete=True)
    assert (tmp_path / "data.csv").read_text() == "keep"
    assert (tmp_path / "sub" / "sphere.csv").read_text() == "keep"


# ------------------------------------------------------- item 9: a set is published whole
def _block(tmp_path: Path, **kw):
    from dolfinx_cell import runner
    from dolfinx_cell.scenes.block import BlockParams, BlockStrains, block_scene

    p = BlockParams(dt=1.0, t_end=3.0)
    extra = kw.pop("observers", [])
    return runner.run(block_scene(p), [BlockStrains(p), *extra], tmp_path, **kw)


def _figure(name: str, then=None):
    def finish(rec, folder: Path, stem: str) -> None:
        if MPI.COMM_WORLD.rank == 0:
            (folder / f"{stem}{name}").write_text(f"{stem}{name}")
        if then is not None:
            then()
    return finish


def _terminate() -> None:
    os.kill(os.getpid(), signal.SIGTERM)


@pytest.fixture
def cli_signals():
    """The handlers the command line installs around a run (a signal raises)."""
    old = {s: signal.signal(s, cli.raise_interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in old.items():
        signal.signal(s, h)


def test_a_signal_while_the_set_is_written_waits_for_the_whole_set(tmp_path, cli_signals):
    """SIGTERM in the middle of the final write: the new set is published whole (the
    earlier run's figure, not part of it, is gone), then the interrupt says so."""
    _block(tmp_path, finish=_figure("_old.png"))
    with pytest.raises(Interrupted, match="after the run completed; its files in .* are "
                                          "complete") as info:
        _block(tmp_path, finish=_figure(".png", then=_terminate))
    assert info.value.exit_status == 143
    names = ["block.csv", "block.h5", "block.json", "block.png", "block.xdmf"]
    assert _names(tmp_path) == names
    summary = json.loads((tmp_path / "block.json").read_text())
    assert summary["stopped"] is None and summary["files"] == names
    with h5py.File(tmp_path / "block.h5", "r") as h5:
        assert len(h5["/Function/displacement"]) == len(set(summary["t"]))


def test_a_signal_during_the_run_says_where_the_partial_files_are(tmp_path, cli_signals):
    def observer(sim):
        if float(sim.t) >= 1.0:
            _terminate()
        return {}

    with pytest.raises(Interrupted, match=r"interrupted by SIGTERM at t=1; the steps "
                                          r"computed so far are in '.*block\.partial\.\*'"):
        _block(tmp_path, observers=[observer])
    assert _names(tmp_path) == ["block.partial.csv", "block.partial.h5",
                                "block.partial.json", "block.partial.xdmf"]
    data = json.loads((tmp_path / "block.partial.json").read_text())
    assert data["stopped"].startswith("interrupted by SIGTERM at t=1")


def test_a_failed_final_write_keeps_the_earlier_set_and_the_fields(tmp_path, monkeypatch):
    """The complete set cannot be published (a full disk): nothing of it appears, the
    earlier complete set stays, and the fields go back to the partial pair."""
    _block(tmp_path)
    before = {n: (tmp_path / n).read_bytes() for n in _names(tmp_path)}
    replace = os.replace

    def full(src, dst):  # moving a complete-set file out of the staging folder fails
        src, dst = Path(src), Path(dst)
        if dst.parent == tmp_path and src.parent != tmp_path and ".partial" not in dst.name:
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        return replace(src, dst)

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OSError, match="No space left on device"):
        _block(tmp_path, finish=_figure(".png"))
    partial = ["block.partial.csv", "block.partial.h5", "block.partial.json",
               "block.partial.png", "block.partial.xdmf"]
    assert _names(tmp_path) == sorted([*before, *partial])
    assert {n: (tmp_path / n).read_bytes() for n in before} == before
    data = json.loads((tmp_path / "block.partial.json").read_text())
    assert data["stopped"].startswith("failed writing its files: ") and data["files"] == partial
    with h5py.File(tmp_path / "block.partial.h5", "r") as h5:  # every frame of the run
        assert len(h5["/Function/displacement"]) == len(set(data["t"]))


# ----------------------------------------------------------- item 15: one run per folder
def test_a_second_run_into_a_folder_in_use_is_refused(cli_main, tmp_path):
    with RunFiles(tmp_path, "block"):  # what a run holds from its start to its end
        held = _names(tmp_path)
        status, out, err = cli_main(BLOCK + ["--out", str(tmp_path)])
        assert status == 2 and out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("dolfinx_cell: error: "), err
        assert f"is in use by another run of 'block' (process {os.getpid()})" in lines[0]
        assert _names(tmp_path) == held  # nothing built, nothing written
        with RunFiles(tmp_path, "sphere"):  # another scene may use the folder
            pass
    assert _names(tmp_path) == []  # the lock is gone with its run


def test_a_stale_lock_does_not_block(tmp_path):
    """A run that was killed leaves its lock file, but no lock: the next run goes on."""
    (tmp_path / ".block.lock").write_text("999999999\n")
    with RunFiles(tmp_path, "block"):
        with pytest.raises(ValueError, match="in use by another run"):
            RunFiles(tmp_path, "block")
    assert not (tmp_path / ".block.lock").exists()


# ---------------------------------------------------------- item 13: encodings, exit 2
def test_output_never_fails_on_encoding(tmp_path):
    """An ASCII terminal gets escapes for ε, Δ, ... and the run's exit status 0."""
    r = subprocess.run([sys.executable, "-m", "dolfinx_cell", *BLOCK], cwd=tmp_path,
                       env=_env(PYTHONIOENCODING="ascii"), capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr.decode("ascii", "replace")
    assert r.stderr == b"" and b"\\u03b5" in r.stdout and b"\\u0394t" in r.stdout


def test_an_error_after_the_solve_is_not_bad_input(cli_main, monkeypatch):
    """Exit 2 means that nothing was solved; an error once a solve ran is exit 1."""
    from dolfinx_cell.io import report

    def unprintable(*args, **kwargs):
        raise UnicodeEncodeError("ascii", "µ", 0, 1, "ordinal not in range(128)")

    with monkeypatch.context() as patch:
        patch.setattr(report, "table", unprintable)
        status, _, err = cli_main(BLOCK)
    assert status == 1 and err.startswith("dolfinx_cell: run failed: "), err
    assert len(err.strip().splitlines()) == 1
    assert cli_main(["block", "--dt", "-1"])[0] == 2  # and bad input is still exit 2


# ------------------------------------------------------ item 14: environment faults
def test_a_deleted_working_folder_is_one_line(tmp_path):
    gone = tmp_path / "gone"
    gone.mkdir()
    r = subprocess.run(["sh", "-c", 'cd "$1" && rmdir "$1" && exec "$2" -m dolfinx_cell "$3" '
                        '--dt 1 --t-end 3', "sh", str(gone), sys.executable, "block"],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == ("dolfinx_cell: error: the current folder no longer exists "
                                "(it was deleted); cd to an existing one")


def test_a_nearly_full_disk_is_refused_before_the_solve(tmp_path, monkeypatch):
    free = 12 * 1024
    monkeypatch.setattr(io_files.os, "statvfs",
                        lambda path: SimpleNamespace(f_bavail=free // 512, f_frsize=512))
    with pytest.raises(ValueError, match=r"not writable \(its file system is full: 12 KiB"):
        io_files.check_writable(tmp_path / "out")


def test_a_write_that_fails_on_rank_0_raises_on_every_rank(tmp_path):
    """(Here one rank.) The old file stays, and no temporary file is left."""
    io_files.write_text(tmp_path / "a.txt", "old")
    (tmp_path / "sub").mkdir()
    with pytest.raises(io_files.OutputError, match="cannot write"):
        io_files.write_text(tmp_path / "sub" / "missing" / "a.txt", "new")
    assert (tmp_path / "a.txt").read_text() == "old" and _names(tmp_path) == ["a.txt", "sub"]


def _mount_tmpfs(path: Path, size: str) -> bool:
    if os.geteuid() != 0:
        return False
    path.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True).returncode == 0


def _fill(folder: Path) -> None:
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        while os.write(fd, bytes(4096)) > 0:
            pass
    except OSError:  # ENOSPC: the disk is full
        pass
    finally:
        os.close(fd)


def test_a_disk_that_fills_up_during_the_run(tmp_path):
    """A real full disk (a small tmpfs, root only): one line, exit 1, the earlier complete
    set untouched, the partial JSON, CSV and HDF5 readable."""
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "2500k"):
        pytest.skip("needs root and tmpfs to make a full disk")
    try:
        out = disk / "out"
        cmd = [sys.executable, "-m", "dolfinx_cell", "block", "--out", str(out)]
        first = subprocess.run(cmd + ["--dt", "1", "--t-end", "3"], env=_env(),
                               capture_output=True, timeout=300)
        assert first.returncode == 0, first.stderr
        before = {n: (out / n).read_bytes() for n in _names(out)}
        proc = subprocess.Popen(cmd + ["--dt", "0.01", "--t-end", "100"],
                                env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        t0 = time.monotonic()
        while not (out / "block.partial.h5").exists():
            assert time.monotonic() - t0 < 300 and proc.poll() is None
            time.sleep(0.1)
        time.sleep(0.5)
        _fill(disk)
        _, err = proc.communicate(timeout=300)
        (disk / "filler").unlink()
        assert proc.returncode == 1, err[-3000:]
        assert err.count("\n") == 1 and err.startswith(
            "dolfinx_cell: run failed: cannot write "), err[-3000:]
        assert "block.partial.h5': its file system is full" in err
        assert {n: (out / n).read_bytes() for n in before} == before
        data = json.loads((out / "block.partial.json").read_text())
        assert data["stopped"].startswith("failed at t=")
        rows = (out / "block.partial.csv").read_text().strip().splitlines()
        assert len(rows) == len(data["t"]) + 1 > 2
        with h5py.File(out / "block.partial.h5", "r") as h5:  # as of the last good flush
            assert 1 <= len(h5["/Function/displacement"]) <= len(data["t"])
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)
