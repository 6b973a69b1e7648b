"""What a fit writes: ``fit.json``, ``fit.csv`` (data, fit, residual) and ``fit.png``
(the data with error bars and the fitted curve, the residuals beneath), each atomically;
for a batch ``fits.json`` and ``fits.csv`` (one row per file)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mpi4py import MPI

from ..io import save_figure, write_csv, write_json
from .batch import batch_header, batch_row

__all__ = ["finite", "write_batch", "write_fit"]


def finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinity replaced by None (for standard JSON)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def write_fit(folder: Path, result: dict[str, Any], comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """``fit.json``, ``fit.csv`` and ``fit.png`` of one fit in ``folder``."""
    write_json(folder / "fit.json", finite(result), comm)
    sig = result["sigma"] or [""] * len(result["t"])
    header = ["t", result["observable"], "sigma", "fit", "weighted_residual"]
    cols = [result["t"], result["data"], sig, result["fitted"], result["residuals"]]
    if len(set(result.get("curve", ()))) > 1:  # a joint fit: say which curve
        header, cols = ["curve", *header], [result["curve"], *cols]
    write_csv(folder / "fit.csv", header, zip(*cols), comm)
    if comm.rank == 0:
        _plot(folder / "fit.png", result)
    comm.barrier()


def write_batch(folder: Path, rows: list[dict[str, Any]], free: Sequence[str],
                comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """``fits.json`` and ``fits.csv`` of a batch in ``folder``."""
    write_json(folder / "fits.json", finite(rows), comm)
    write_csv(folder / "fits.csv", batch_header(free), [batch_row(r, free) for r in rows],
              comm)


def _plot(path: Path, r: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1]})
    curve = r.get("curve") or [0] * len(r["t"])
    for k in sorted(set(curve)):  # one colour per curve: its data, fit and residuals
        pick = [i for i, c in enumerate(curve) if c == k]
        name = f" {k + 1}" if len(set(curve)) > 1 else ""
        top.errorbar([r["t"][i] for i in pick], [r["data"][i] for i in pick],
                     yerr=None if r["sigma"] is None else [r["sigma"][i] for i in pick],
                     fmt="o", ms=3, color=f"C{k}", label=f"data{name}")
        top.plot([r["t"][i] for i in pick], [r["fitted"][i] for i in pick], "-",
                 color=f"C{k}", label=f"fit{name}")
        bottom.plot([r["t"][i] for i in pick], [r["residuals"][i] for i in pick], "o", ms=3,
                    color=f"C{k}")
    top.set_ylabel(r["observable"])
    names = [f"{k} = {v:.4g}" for k, v in r["estimates"].items()]
    top.set_title("\n".join(", ".join(names[i:i + 3]) for i in range(0, len(names), 3)),
                  fontsize=8)
    top.legend()
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_xlabel("t")
    bottom.set_ylabel("residual / σ" if r["sigma"] else "residual")
    save_figure(fig, path)
