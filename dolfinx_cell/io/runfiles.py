"""The files of one run: one consistent set per scene and folder.

A run of scene ``<stem>`` writes ``<stem>.xdmf``/``.h5`` (fields), ``<stem>.json`` (the
summary), ``<stem>.csv`` (one row per observation) and the scene's figures
(``<stem>.png``, ``<stem>_<what>.png``). The rules:

* **Final names appear only on success** (a normal end, or a validity stop, which is a
  complete record up to the stop). While the run goes on, the fields are written to
  ``<stem>.partial.xdmf``/``.h5``, readable at any moment.
* **The set is published as a whole.** Every file of a set is first written into a
  hidden staging folder beside the results (``.<stem>.staging-*``), then all are moved to
  their names, the JSON last; the runner defers SIGINT/SIGTERM through the publication.
  A write that fails (a full disk) publishes nothing of the set.
* **A manifest**: the JSON's ``files`` lists the names of its set. When a set is
  published, the files of the scene's earlier set of the same kind (the names in its
  manifest, and the fixed partial names ``<stem>.partial.{json,csv,xdmf,h5,png}``) that
  the new set does not replace are removed; nothing else in the folder is touched, so a
  user's ``<stem>.py`` or ``<stem>_notes.txt`` stays.
* **A failed or interrupted run** keeps what it computed under the partial names:
  ``<stem>.partial.xdmf``/``.h5`` (closed, readable), ``<stem>.partial.json`` (with
  ``stopped`` saying why) and ``<stem>.partial.csv``. A complete result of an earlier run
  in the same folder is left untouched; a complete run removes the partial set.
* **One run at a time per folder and scene**: rank 0 holds an exclusive lock
  (``fcntl.flock``) on ``.<stem>.lock`` for the whole run, so a second run into the same
  folder is refused in one line before it builds anything. The lock dies with its
  process, so a run that was killed leaves nothing that blocks the next one.
* **Room for the last files**: the run keeps :data:`~.files.MIN_FREE` bytes in
  ``.<stem>.reserve`` and frees them just before it writes its set, so that a disk that
  fills up during the run still takes the summary and the rows of the partial set.

Every target name is checked before anything is built: a directory in the way is refused
in one line.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mpi4py import MPI

__all__ = ["RunFiles"]

SUFFIXES = (".json", ".csv", ".xdmf", ".h5", ".png")
#: the key of ``<stem>.json`` that lists the files of its set
MANIFEST_KEY = "files"


class RunFiles:
    """The output files of one run of scene ``stem`` in ``folder``; holds the folder's
    lock for the scene until :meth:`close` (also a context manager).

    Args:
        folder: the output folder (already checked writable).
        stem: the scene's name.
        comm: the communicator of the run (rank 0 writes, removes and locks).

    Raises:
        ValueError: a target name is taken by a directory, or another run of the scene
            is writing into the folder.
    """

    def __init__(self, folder: Path, stem: str, comm: MPI.Comm = MPI.COMM_WORLD):
        self.folder, self.stem, self.comm = Path(folder), stem, comm
        self.lock_path = self.folder / f".{stem}.lock"
        self.reserve_path = self.folder / f".{stem}.reserve"
        for name in [f"{stem}{s}" for s in SUFFIXES] + [f"{stem}.partial{s}" for s in SUFFIXES]:
            if (self.folder / name).is_dir():
                raise ValueError(f"output file '{self.folder / name}' is a directory; "
                                 "choose another --out")
        self._xdmf: Any = None
        self._lock = -1
        self.figures_failed = ""  # why the partial set has no figures ("" if it has)
        busy: str | OSError = ""
        if comm.rank == 0:
            try:
                self._lock, busy = _acquire(self.lock_path)
            except OSError as exc:  # the other ranks must not wait for a lost rank 0
                busy = exc
            if not busy:
                for stale in self.folder.glob(f".{stem}.staging-*"):  # of a killed run
                    shutil.rmtree(stale, ignore_errors=True)
                _reserve(self.reserve_path)
        busy = comm.bcast(busy, root=0) if comm.size > 1 else busy
        if isinstance(busy, OSError):
            raise busy
        if busy:
            raise ValueError(f"output folder '{self.folder}' is in use by another run of "
                             f"'{stem}' ({busy}); wait for it to end or choose another --out")

    def close(self) -> None:
        """Release the folder's lock (and remove the lock file). Idempotent."""
        self._free_reserve()
        if self._lock >= 0:
            _release(self.lock_path, self._lock)
            self._lock = -1

    def __enter__(self) -> RunFiles:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def xdmf(self, mesh: Any) -> Any:
        """The XDMF writer of the run (``<stem>.partial.xdmf`` until it is published).

        Opening it overwrites ``<stem>.partial.h5``, so the rest of the earlier partial
        set is removed first (it would describe fields that are gone).
        """
        from . import XDMFWriter

        self._remove(self._replaced(partial=True, keep=()))
        self._xdmf = XDMFWriter(self.folder / f"{self.stem}.xdmf", mesh)
        return self._xdmf

    def write(self, summary: dict[str, Any], rows: Sequence[dict[str, Any]], complete: bool,
              figures: Callable[[Path, str], None] | None = None) -> list[str]:
        """Write the set (summary, rows, figures and the XDMF pair) and publish it; then
        remove the files of the earlier set of the same kind that it does not replace.
        Collective.

        A complete set is published as a whole. A partial set is published in two whole
        steps, its record (JSON, CSV, the XDMF pair) first and then its figures with the
        JSON again, since a signal's sender may kill the run soon (Open MPI's ``mpiexec``
        one second after it forwards SIGTERM) and drawing takes longer.

        Args:
            summary: the JSON summary (its ``files`` key is set to the set's names).
            rows: the observations; their scalar columns go to the CSV.
            complete: final names (True; the XDMF writer is closed and published) or
                partial ones (False; the XDMF writer, closed before, stays where it is).
            figures: ``figures(folder, stem)`` writes the scene's PNGs named from ``stem``
                into ``folder`` (a staging folder). If that fails for a partial set, the
                set goes without figures and :attr:`figures_failed` says why.

        Returns:
            The names of the published set.

        Raises:
            OSError: a file could not be written; nothing of that step was published.
            ValueError: the summary cannot be written as standard JSON (NaN).
        """
        from . import to_json

        stem = self.stem if complete else f"{self.stem}.partial"
        to_json(summary)  # refuse a NaN before anything is written
        self._free_reserve()
        pair = [f"{stem}.xdmf", f"{stem}.h5"]
        if complete:
            xw = self._xdmf if self._xdmf is not None and not self._xdmf.closed else None
            return self._step(stem, summary, rows, figures, pair if xw else [], xw, True)
        known = pair if self._xdmf is not None and self._exists(pair) else []
        names = self._step(stem, summary, rows, None, known, None, False)
        if figures is None:
            return names
        try:
            return self._step(stem, summary, (), figures, names, None, False)
        except Exception as exc:  # the record is out; the failure on its way matters more
            self.figures_failed = " ".join(str(exc).split()) or type(exc).__name__
            return names

    def _step(self, stem: str, summary: dict[str, Any], rows: Sequence[dict[str, Any]],
              figures: Callable[[Path, str], None] | None, known: list[str], xw: Any,
              complete: bool) -> list[str]:
        """Stage the rows, the figures and the JSON (listing them with ``known``), close
        the XDMF writer ``xw`` into the staging folder, and publish."""
        from . import write_csv, write_json

        staging = self._staging()
        try:
            if rows:
                keys = [k for k, v in rows[0].items() if _is_scalar(v)]
                write_csv(staging / f"{stem}.csv", keys, [[r[k] for k in keys] for r in rows],
                          self.comm)
            if figures is not None:
                figures(staging, stem)
            names = sorted(set(self._listing(staging) + known + [f"{stem}.json"]))
            write_json(staging / f"{stem}.json", {**summary, MANIFEST_KEY: names}, self.comm)
            if xw is not None:
                xw.finish(staging)  # closes the HDF5 file: the last step that can fail
            self._publish(staging, names, f"{stem}.json", complete)
        except BaseException:
            h5 = staging / f"{stem}.h5"
            if xw is not None and self.comm.rank == 0 and h5.exists():  # keep the fields
                os.replace(h5, self.folder / f"{self.stem}.partial.h5")
            raise
        finally:
            if self.comm.rank == 0:
                shutil.rmtree(staging, ignore_errors=True)
            self.comm.barrier()
        return names

    # ----------------------------------------------------------------- rank-0 helpers
    def _free_reserve(self) -> None:
        if self._lock >= 0:  # rank 0, while it holds the folder
            _unlink(self.reserve_path)

    def _staging(self) -> Path:
        path = ""
        if self.comm.rank == 0:
            path = tempfile.mkdtemp(prefix=f".{self.stem}.staging-", dir=self.folder)
        path = self.comm.bcast(path, root=0) if self.comm.size > 1 else path
        return Path(path)

    def _listing(self, staging: Path) -> list[str]:
        names = sorted(os.listdir(staging)) if self.comm.rank == 0 else []
        return self.comm.bcast(names, root=0) if self.comm.size > 1 else names

    def _exists(self, names: Sequence[str]) -> bool:
        ok = self.comm.rank == 0 and all((self.folder / n).is_file() for n in names)
        return self.comm.bcast(ok, root=0) if self.comm.size > 1 else ok

    def _publish(self, staging: Path, names: list[str], manifest: str,
                 complete: bool) -> None:
        """Move the staged files to their names (the manifest last), then remove what the
        earlier sets leave over."""
        err: BaseException | None = None
        if self.comm.rank == 0:
            try:
                old = self._replaced(partial=not complete, keep=names)
                stale = self._replaced(partial=True, keep=names) if complete else []
                for name in sorted(names, key=lambda n: n == manifest):
                    if (staging / name).exists():
                        os.replace(staging / name, self.folder / name)
                for name in old + stale:
                    _unlink(self.folder / name)
            except OSError as exc:
                err = exc
        err = self.comm.bcast(err, root=0) if self.comm.size > 1 else err
        if err is not None:
            raise err

    def _replaced(self, partial: bool, keep: Sequence[str]) -> list[str]:
        """The names of the earlier set of one kind that a new set ``keep`` leaves over:
        those in its manifest, plus the fixed partial names; only the scene's own."""
        stem = f"{self.stem}.partial" if partial else self.stem
        names = set(_manifest(self.folder / f"{stem}.json"))
        if partial:
            names |= {f"{stem}{s}" for s in SUFFIXES}
        ours = {n for n in names if _is_ours(n, self.stem)}
        return sorted(ours - set(keep))

    def _remove(self, names: Sequence[str]) -> None:
        if self.comm.rank == 0:
            for name in names:
                _unlink(self.folder / name)
        self.comm.barrier()


def _manifest(path: Path) -> list[str]:
    """The ``files`` of an earlier set's JSON (none if it is missing or unreadable)."""
    try:
        with open(path, encoding="utf-8") as f:
            names = json.load(f).get(MANIFEST_KEY, [])
    except (OSError, ValueError, AttributeError):
        return []
    return [n for n in names if isinstance(n, str)] if isinstance(names, list) else []


def _is_ours(name: str, stem: str) -> bool:
    """A plain name of the kind this module writes: ``<stem>.*`` or ``<stem>_*``."""
    return (os.sep not in name and name not in (".", "..")
            and (name.startswith(stem + ".") or name.startswith(stem + "_")))


def _unlink(path: Path) -> None:
    if path.is_file() or path.is_symlink():
        path.unlink()


def _acquire(path: Path) -> tuple[int, str]:
    """Lock ``path`` (created if missing): (descriptor, "") or (-1, who holds it).

    A lock whose file was removed by its holder between our open and our lock is not
    ours (another run may create a new one), so the inode is checked and the step
    repeated. A file system without ``flock`` gives no lock (the run goes on).
    """
    for _ in range(20):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 64).decode("ascii", "replace").strip()
            os.close(fd)
            return -1, f"process {holder}" if holder.isdigit() else "lock file " + path.name
        except OSError:
            return fd, ""
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            except OSError:
                pass  # a full disk: the lock holds without the process number
            return fd, ""
        os.close(fd)
    raise OSError(f"cannot lock '{path}': it keeps being replaced")


def _reserve(path: Path) -> None:
    """Set :data:`~.files.MIN_FREE` bytes aside in ``path`` (best effort)."""
    from .files import MIN_FREE

    try:
        with open(path, "wb") as f:
            try:
                os.posix_fallocate(f.fileno(), 0, MIN_FREE)
            except (OSError, AttributeError):  # no fallocate here: write the bytes
                f.write(bytes(MIN_FREE))
    except OSError:
        _unlink(path)


def _release(path: Path, fd: int) -> None:
    try:
        if os.path.samestat(os.fstat(fd), os.stat(path)):
            os.unlink(path)
    except OSError:
        pass
    os.close(fd)


def _is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str)) or hasattr(v, "dtype")
