"""SIGINT and SIGTERM during a run: finish the step, then stop on every rank together.

A signal that arrives in the middle of a step must not end one rank while the others sit
in a collective call (a deadlock), nor cut an HDF5 write in half (an unreadable file).
:class:`DeferredSignals` therefore only records the signal; :meth:`DeferredSignals.check`,
called by the runner between steps, agrees on it across ranks (one ``allreduce``) and
raises :class:`~dolfinx_cell.errors.Interrupted` on all of them at once. The runner then
closes the XDMF/HDF5 pair and writes the steps computed so far, and the command line ends
with status 130 (SIGINT) or 143 (SIGTERM). Under ``mpirun``, Ctrl-C reaches the ranks as
SIGTERM.

The runner keeps the handlers installed while it writes the run's files, so a signal
that arrives then cannot cut the publication of the set in half; once the set is out,
:meth:`DeferredSignals.raise_pending` ends the run with a message that says so.

Handlers are installed only in the main thread and restored on exit; a second signal of
the same kind while the first is pending ends the process at once (the usual escape).
"""

from __future__ import annotations

import signal
import threading
from types import FrameType
from typing import Any

from mpi4py import MPI

from ..errors import Interrupted

__all__ = ["DeferredSignals"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class DeferredSignals:
    """Context manager: record SIGINT/SIGTERM, raise them between steps on every rank.

    Args:
        comm: the communicator of the run.
    """

    def __init__(self, comm: MPI.Comm = MPI.COMM_WORLD):
        self.comm = comm
        self.pending = 0  # the signal received on this rank (0: none)
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        if self.pending == signum:  # the second one: do not wait any longer
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)
        self.pending = signum

    def __enter__(self) -> DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._old[s] = signal.signal(s, self._handler)
        return self

    def __exit__(self, *exc: Any) -> None:
        for s, old in self._old.items():
            signal.signal(s, old)
        self._old.clear()

    def check(self, t: float) -> None:
        """Raise :class:`Interrupted` on every rank if any rank received a signal.

        Args:
            t: the time of the last completed step (for the message).
        """
        signum = self.comm.allreduce(self.pending, op=MPI.MAX)
        if signum:
            name = signal.Signals(signum).name
            raise Interrupted(signum, f"interrupted by {name} at t={t:.6g}")

    def raise_pending(self, when: str) -> None:
        """Raise :class:`Interrupted` on every rank if any rank received a signal, with
        the message ``interrupted by <SIGNAL> <when>``.

        Args:
            when: what had happened (e.g. ``after the run completed; its files are
                complete``).
        """
        signum = self.comm.allreduce(self.pending, op=MPI.MAX)
        if signum:
            raise Interrupted(signum, f"interrupted by {signal.Signals(signum).name} {when}")
