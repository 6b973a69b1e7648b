"""Quiet output for every entry point: the CLI, the demos and the benchmarks.

On a cold JIT cache each compile makes the C compiler (cffi through distutils) log its
command lines on the root logger at INFO level, and FFCx 0.5 makes them visible
(``logging.basicConfig()`` on import): hundreds of ``INFO:root`` lines. FFCx 0.9 hides
those, but its own and UFL's INFO records would show with any root handler. :func:`quiet`
keeps records below warning level out and prints each warning as one line; the CLI calls
it (``--verbose`` keeps everything), and so does every demo and benchmark through
:func:`dolfinx_cell.demo_support.quiet`. ``DOLFINX_CELL_VERBOSE=1`` keeps everything
everywhere.

Only the standard library is imported here (mpi4py when a warning is printed).
"""

from __future__ import annotations

import logging
import os
import sys
import warnings
from typing import Any

__all__ = ["LIBRARY_LOGGERS", "VERBOSE_ENV", "quiet", "verbose_requested"]

#: Environment switch: any value but "" or "0" keeps compiler and library logging.
VERBOSE_ENV = "DOLFINX_CELL_VERBOSE"
#: Loggers the JIT chain logs on ("" is the root logger, where distutils logs gcc).
LIBRARY_LOGGERS = ("", "ffcx", "UFL", "dolfinx")


class _BelowWarning(logging.Filter):
    """Drops records below WARNING."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING


_FILTER = _BelowWarning()


def verbose_requested(flag: bool = False) -> bool:
    """Whether logging stays verbose: ``flag`` (``--verbose``) or ``DOLFINX_CELL_VERBOSE``.

    Args:
        flag: the command line's ``--verbose``.

    Returns:
        True when ``flag`` is set or the variable holds anything other than ``""``/``"0"``.
    """
    return bool(flag) or os.environ.get(VERBOSE_ENV, "") not in ("", "0")


def _rank() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def _one_line(message: Any, category: Any, *args: Any, **kwargs: Any) -> None:
    """``warnings.showwarning`` as one line on stderr, rank 0 only."""
    if _rank() == 0:
        text = " ".join(f"warning: {category.__name__}: {message}".split())
        print(f"dolfinx_cell: {text}", file=sys.stderr, flush=True)


def quiet(verbose: bool = False) -> bool:
    """Keep the JIT's compiler lines and library INFO/DEBUG records out; warnings in one line.

    A filter on each logger of :data:`LIBRARY_LOGGERS` (for the records made on it,
    whatever handlers appear later) and on each handler the root logger has now (for
    records that propagate to it) drops records below WARNING. FFCx's routing of warnings
    into logging is undone and each warning is printed as one line on rank 0
    (``dolfinx_cell: warning: Category: message``). Calling it again does not stack.

    Args:
        verbose: ``--verbose``; it, or ``DOLFINX_CELL_VERBOSE``, removes the filters
            again and leaves warnings alone.

    Returns:
        Whether the output is now quiet.
    """
    targets: list[Any] = [logging.getLogger(n) if n else logging.getLogger()
                          for n in LIBRARY_LOGGERS]
    targets += list(logging.getLogger().handlers)
    if verbose_requested(verbose):
        for t in targets:
            t.removeFilter(_FILTER)
        return False
    for t in targets:
        t.addFilter(_FILTER)
    logging.captureWarnings(False)
    warnings.showwarning = _one_line
    return True
