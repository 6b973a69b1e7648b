"""Output: atomic JSON/CSV/text files, figures, and the check of an output folder.

The atomic rule
---------------
No run may leave a half-written file under a name where a good file was (or will be).
:func:`write_json` and :func:`write_csv` write on rank 0 into a temporary file in the
target folder and move it into place with :func:`os.replace` (atomic on POSIX within one
file system), so a reader sees either the old file or the complete new one. The XDMF/HDF5
pair follows the same rule (:mod:`.xdmf`).

Failures
--------
A file that cannot be written (a full disk, a removed folder) raises :class:`OutputError`
(an ``OSError``) on every rank with one line that names the file and the reason, never a
deadlock of the ranks that wait for rank 0. :func:`check_writable` refuses, before any
solve, a folder that cannot be created or written or whose file system has less than
:data:`MIN_FREE` bytes free.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

__all__ = [
    "MIN_FREE", "OutputError", "check_writable", "save_figure", "to_json", "write_csv",
    "write_json", "write_text",
]


#: the free space an output folder needs before a run starts (bytes)
MIN_FREE = 1 << 20


class OutputError(OSError):
    """A file could not be written (the message names it and says why)."""


def check_writable(folder: str | os.PathLike, comm: MPI.Comm = MPI.COMM_WORLD) -> Path:
    """Create ``folder`` if needed and check that files can be created in it and that its
    file system has at least :data:`MIN_FREE` bytes free.

    Called before any solve, so a bad output folder costs nothing.

    Raises:
        ValueError: ``output folder '<folder>' is not writable (<reason>)``.
    """
    path = Path(folder)
    err = ""
    if comm.rank == 0:
        try:
            path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".probe-", dir=path)
            os.close(fd)
            os.unlink(probe)
            free = _free_bytes(path)
            if free is not None and free < MIN_FREE:
                err = f"its file system is full: {free // 1024} KiB free"
        except OSError as exc:
            err = exc.strerror or type(exc).__name__
    err = comm.bcast(err, root=0)
    if err:
        raise ValueError(f"output folder '{folder}' is not writable ({err})")
    return path


def _free_bytes(folder: Path) -> int | None:
    """The bytes an unprivileged user may still write on ``folder``'s file system."""
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return None
    return st.f_bavail * st.f_frsize


def output_error(path: Path, exc: BaseException) -> OutputError:
    """An :class:`OutputError` for ``path`` from a library's failure ``exc`` (whose
    message rarely says why): a full file system or a missing folder if that is so."""
    free = _free_bytes(path.parent)
    if not path.parent.is_dir():
        reason = f"its folder '{path.parent}' no longer exists"
    elif free is not None and free < MIN_FREE:
        reason = f"its file system is full ({free // 1024} KiB free)"
    else:
        reason = " ".join(str(exc).split()) or type(exc).__name__
    return OutputError(f"cannot write '{path}': {reason}")


def write_text(path: str | os.PathLike, text: str, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Write ``text`` to ``path`` atomically (rank 0 writes; every rank waits).

    Raises:
        OutputError: on every rank, if rank 0 could not write the file (the old file, if
            any, is untouched).
    """
    err: OutputError | None = None
    if comm.rank == 0:
        try:
            write_atomic(Path(path), text)
        except OSError as exc:
            err = OutputError(f"cannot write '{path}': {exc.strerror or exc}")
    err = comm.bcast(err, root=0) if comm.size > 1 else err
    if err is not None:
        raise err


def write_atomic(target: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def to_json(obj: Any, indent: int | None = None) -> str:
    """``obj`` as standard JSON text (sorted keys; numpy values allowed).

    Raises:
        ValueError: ``obj`` holds a NaN or an infinity.
    """
    try:
        return json.dumps(obj, indent=indent, sort_keys=True, default=_jsonable,
                          allow_nan=False)
    except ValueError:
        raise ValueError("a result is not finite (NaN or infinity), which standard JSON "
                         "cannot hold") from None


def write_json(path: str | os.PathLike, obj: Any, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Write ``obj`` as indented, standard JSON to ``path`` atomically (numpy scalars and
    arrays allowed; NaN and infinities are refused, since standard JSON has none).

    The object is serialised completely before the file is touched, so an object that
    cannot be serialised leaves no file behind.
    """
    text = to_json(obj, indent=2) + "\n"
    write_text(path, text, comm)


def write_csv(
    path: str | os.PathLike,
    header: Sequence[str],
    rows: Iterable[Sequence[Any]],
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> None:
    """Write a CSV table with a header line to ``path`` atomically."""
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(header))
    for row in rows:
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"CSV row has {len(row)} entries, header has {len(header)}")
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    write_text(path, buf.getvalue(), comm)


def save_figure(fig: Any, path: str | os.PathLike, tight: bool = True, dpi: int = 120) -> None:
    """Save a matplotlib figure atomically (temporary name, then rename) and close it.

    Call it on the rank that plots (rank 0); ``tight`` applies ``tight_layout`` first.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    if tight:
        fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
