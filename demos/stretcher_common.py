"""Shared settings of the chapter-4 demos (``demo_stretcher_*.py``).

Environment: ``DOLFINX_CELL_OUT`` (output root, default ``out``), ``DOLFINX_CELL_QUICK=1``
(coarse mesh and Δt, for CI and ``make run``), ``CI=true`` (same as quick).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any

from mpi4py import MPI

from dolfinx_cell import io
from dolfinx_cell.scenes.stretcher import StretcherParams

__all__ = ["QUICK", "base_params", "out_dir", "plot_curves", "say", "summary"]

QUICK = os.environ.get("DOLFINX_CELL_QUICK") == "1" or os.environ.get("CI") == "true"
COMM = MPI.COMM_WORLD


def base_params(**kw: Any) -> StretcherParams:
    """Demo defaults: full runs h = 0.1 R, Δt = 0.01 s; quick runs h = 0.3 R, Δt = 0.1 s."""
    p = StretcherParams(h=0.3, dt=0.1) if QUICK else StretcherParams(h=0.1, dt=0.01)
    return replace(p, **kw)


def out_dir(name: str) -> Path:
    """``$DOLFINX_CELL_OUT/<name>``, created and checked writable."""
    return io.check_writable(Path(os.environ.get("DOLFINX_CELL_OUT", "out")) / name, COMM)


def say(*args: Any) -> None:
    """Print on rank 0 only."""
    if COMM.rank == 0:
        print(*args, flush=True)


def summary(folder: Path, data: dict[str, Any]) -> None:
    """Write ``summary.json`` atomically."""
    io.write_json(folder / "summary.json", {"quick": QUICK, **data}, COMM)


def plot_curves(path: Path, curves: list[tuple[str, list[float], list[float]]],
                xlabel: str = "t (s)", ylabel: str = "strain along the laser axis",
                extra: Any = None) -> None:
    """Line plot on rank 0 (Agg), saved atomically; ``extra(fig)`` may add panels."""
    if COMM.rank == 0:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(11, 3.8) if extra else (5.5, 3.8))
        ax = fig.add_subplot(1, 3 if extra else 1, 1)
        for label, x, y in curves:
            ax.plot(x, y, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        if extra:
            extra(fig)
        fig.tight_layout()
        tmp = path.with_name(f".{path.name}.tmp.png")
        fig.savefig(tmp, dpi=120)
        plt.close(fig)
        tmp.replace(path)
    COMM.barrier()
