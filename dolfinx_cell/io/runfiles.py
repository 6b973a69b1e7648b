"""The files of one run: one consistent set per scene and folder.

A run of scene ``<stem>`` writes ``<stem>.xdmf``/``.h5`` (fields), ``<stem>.json`` (the
summary), ``<stem>.csv`` (one row per observation) and the scene's figures
(``<stem>.png``, ``<stem>_<what>.png``). The rules:

* **Final names appear only on success** (a normal end, or a validity stop, which is a
  complete record up to the stop). While the run goes on, the fields are written to
  ``<stem>.partial.xdmf``/``.h5``, readable at any moment.
* **A failed or interrupted run** keeps what it computed under the partial names:
  ``<stem>.partial.xdmf``/``.h5`` (closed, readable), ``<stem>.partial.json`` (with
  ``stopped`` saying why) and ``<stem>.partial.csv``. A complete result of an earlier run
  in the same folder is left untouched.
* **One run per folder and scene**: when a run completes, the files of the scene's
  earlier runs there (same stem, older than this run, partial ones included) are
  removed, so the folder holds exactly one complete set; when a run fails, only the
  earlier partial files are replaced.

Every target name is checked before anything is built: a directory in the way is refused
in one line.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from mpi4py import MPI

__all__ = ["RunFiles"]

SUFFIXES = (".json", ".csv", ".xdmf", ".h5", ".png")


class RunFiles:
    """The output files of one run of scene ``stem`` in ``folder``.

    Args:
        folder: the output folder (already checked writable).
        stem: the scene's name.
        comm: the communicator of the run (rank 0 writes and removes).

    Raises:
        ValueError: a target name is taken by a directory.
    """

    def __init__(self, folder: Path, stem: str, comm: MPI.Comm = MPI.COMM_WORLD):
        self.folder, self.stem, self.comm = Path(folder), stem, comm
        self.started = time.time()
        for name in [f"{stem}{s}" for s in SUFFIXES] + [f"{stem}.partial{s}" for s in SUFFIXES]:
            if (self.folder / name).is_dir():
                raise ValueError(f"output file '{self.folder / name}' is a directory; "
                                 "choose another --out")

    def xdmf(self, mesh: Any) -> Any:
        """The XDMF writer of the run (``<stem>.partial.xdmf`` until it is closed)."""
        from . import XDMFWriter

        return XDMFWriter(self.folder / f"{self.stem}.xdmf", mesh)

    def write(self, summary: dict[str, Any], rows: Sequence[dict[str, Any]], complete: bool,
              figures: Callable[[Path, str], None] | None = None) -> None:
        """Write the summary, the rows and the figures; settle the earlier runs' files.

        Args:
            summary: the JSON summary.
            rows: the observations; their scalar columns go to the CSV.
            complete: final names (True) or partial ones (False).
            figures: ``figures(folder, stem)`` writes the scene's PNGs named from ``stem``.
        """
        from .. import io

        stem = self.stem if complete else f"{self.stem}.partial"
        io.write_json(self.folder / f"{stem}.json", summary, self.comm)
        if rows:
            keys = [k for k, v in rows[0].items() if _is_scalar(v)]
            io.write_csv(self.folder / f"{stem}.csv", keys,
                         [[r[k] for k in keys] for r in rows], self.comm)
        if figures is not None:
            figures(self.folder, stem)
        self._remove_earlier(partial_only=not complete)

    def _remove_earlier(self, partial_only: bool) -> None:
        """Remove the scene's files that are older than this run (rank 0)."""
        if self.comm.rank == 0:
            prefix = f"{self.stem}.partial" if partial_only else self.stem
            for path in self.folder.iterdir():
                name = path.name
                ours = name.startswith(prefix + ".") or name.startswith(prefix + "_")
                if ours and path.is_file() and path.stat().st_mtime < self.started:
                    os.unlink(path)
        self.comm.barrier()


def _is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str)) or hasattr(v, "dtype")
