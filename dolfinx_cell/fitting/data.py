"""Measured curves in: a CSV of ``t``, the observable and an optional ``sigma``.

Format (comma-separated, one header row; blank lines and lines starting with ``#`` are
skipped, and a comment ``# units: t=s, displacement_um=µm`` states the units)::

    # aspirated length of cell 12, 25 dyn/cm²
    # units: t=s, displacement_um=µm
    t,displacement_um,sigma
    0.5,3.12,0.05
    1.0,4.87,0.05

The observable's column is named after the scene's record column (``strain_zz``,
``strain_axis``, ``displacement_um``, …); ``sigma`` is one standard deviation of each
value (> 0). A bad file is refused before any solve, in one line naming the file, the
line and the column. Only a regular file of at most :data:`MAX_BYTES` (64 MiB) is read
(a FIFO, a device or a directory is refused before it is opened for reading, so nothing
blocks or reads without end); a UTF-8 byte-order mark is dropped.

Import-light (no dolfinx).
"""

from __future__ import annotations

import csv
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["MAX_BYTES", "Data", "DataError", "read_csv"]

#: the largest data file read (bytes): a curve of 10⁶ points is about 40 MB
MAX_BYTES = 64 * 2**20


class DataError(ValueError):
    """A data file that cannot be used (one line: file, line, column, what is wrong)."""


@dataclass(frozen=True)
class Data:
    """One measured curve."""

    t: np.ndarray  # sample times (strictly increasing)
    y: np.ndarray  # the observable at those times
    sigma: np.ndarray | None  # one standard deviation per value (None: unweighted)
    observable: str  # the column name: the scene's record column compared with y
    units: dict[str, str] = field(default_factory=dict)  # column -> unit, from "# units:"
    source: str = ""  # where it came from (file name)

    def __len__(self) -> int:
        return len(self.t)

    def check(self, t_end: float, n_free: int) -> None:
        """Refuse data the scene cannot fit: times beyond its end, or fewer points than
        free parameters (the covariance needs more)."""
        where = self.source or "data"
        if self.t[-1] > t_end * (1 + 1e-12):
            i = int(np.argmax(self.t > t_end * (1 + 1e-12)))
            raise DataError(f"{where}: t={self.t[i]:g} (point {i + 1}) is beyond the scene's "
                            f"end t_end={t_end:g}")
        if len(self) < n_free:
            raise DataError(f"{where}: {len(self)} points cannot determine {n_free} free "
                            f"parameters (need at least {n_free}; more for an uncertainty)")


def _units(comment: str) -> dict[str, str]:
    body = comment.lstrip("#").strip()
    if not body.lower().startswith("units:"):
        return {}
    out = {}
    for part in body.split(":", 1)[1].split(","):
        if "=" in part:
            k, v = part.split("=", 1)
            out[k.strip()] = v.strip()
    return out


_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _check_regular(path: Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a file")
        raise DataError(f"{path}: not a regular file ({kind}); a data file must be a CSV file")
    if st.st_size > MAX_BYTES:
        raise DataError(f"{path}: {st.st_size} bytes is more than a data file may hold "
                        f"({MAX_BYTES} bytes, 64 MiB)")


def _read_bytes(path: Path) -> bytes:
    """The file's bytes, if it is a regular file of at most :data:`MAX_BYTES` (checked
    before reading, and again on the open file: non-blocking, so a FIFO put in its place
    does not wait for a writer)."""
    try:
        _check_regular(path, os.stat(path))
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise DataError(f"{path}: cannot read: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as f:
        _check_regular(path, os.fstat(f.fileno()))
        try:
            raw = f.read(MAX_BYTES + 1)
        except OSError as exc:
            raise DataError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_BYTES:  # it grew after the check
        raise DataError(f"{path}: more than a data file may hold ({MAX_BYTES} bytes, 64 MiB)")
    return raw


def read_csv(path: str | Path, observable: str | None = None,
             choices: tuple[str, ...] = ()) -> Data:
    """Read and check one curve.

    Args:
        path: the CSV file.
        observable: the column to fit (None: the one column besides ``t`` and ``sigma``).
        choices: the observables the scene has (the column must be one of them).

    Raises:
        DataError: in one line, naming the file, line and column.
    """
    path = Path(path)
    name = path.name
    try:
        text = _read_bytes(path).decode("utf-8-sig")  # -sig: drop a byte-order mark
    except UnicodeDecodeError:
        raise DataError(f"{name}: not a text (UTF-8) file") from None
    units: dict[str, str] = {}
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            units.update(_units(s))
            continue
        rows.append((lineno, next(csv.reader([s]))))
    if not rows:
        raise DataError(f"{name}: no header row (expected t,<observable>[,sigma])")
    head_line, header = rows[0]
    header = [h.strip() for h in header]
    if "t" not in header:
        raise DataError(f"{name}: line {head_line}: no column 't' in the header {header}")
    others = [h for h in header if h not in ("t", "sigma")]
    if observable is None:
        if len(others) != 1:
            raise DataError(f"{name}: line {head_line}: expected one observable column "
                            f"besides t and sigma, got {others} (choose with --observable)")
        observable = others[0]
    if observable not in header:
        raise DataError(f"{name}: line {head_line}: no column {observable!r} in the header "
                        f"{header}")
    if choices and observable not in choices:
        raise DataError(f"{name}: column {observable!r} is not an observable of the scene; "
                        f"choose one of {choices}")
    cols = {h: i for i, h in enumerate(header)}
    t: list[float] = []
    y: list[float] = []
    sig: list[float] = []
    for lineno, cells in rows[1:]:
        vals = {}
        for col in ("t", observable) + (("sigma",) if "sigma" in cols else ()):
            i = cols[col]
            raw = cells[i].strip() if i < len(cells) else ""
            try:
                v = float(raw)
            except ValueError:
                raise DataError(f"{name}: line {lineno}, column {col!r}: not a number: "
                                f"{raw!r}") from None
            if not math.isfinite(v):
                raise DataError(f"{name}: line {lineno}, column {col!r}: {raw} is not finite")
            vals[col] = v
        if t and vals["t"] <= t[-1]:
            raise DataError(f"{name}: line {lineno}, column 't': t={vals['t']:g} does not "
                            f"increase (previous t={t[-1]:g})")
        if vals["t"] < 0:
            raise DataError(f"{name}: line {lineno}, column 't': t={vals['t']:g} is negative")
        if "sigma" in vals and not vals["sigma"] > 0:
            raise DataError(f"{name}: line {lineno}, column 'sigma': {vals['sigma']:g} must "
                            f"be > 0")
        t.append(vals["t"])
        y.append(vals[observable])
        if "sigma" in vals:
            sig.append(vals["sigma"])
    if not t:
        raise DataError(f"{name}: no data rows after the header")
    return Data(np.array(t), np.array(y), np.array(sig) if sig else None, observable,
                units, name)
