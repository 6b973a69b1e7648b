"""The chapter-4 studies of the optical stretcher: defaults, sweeps, figures, summaries.

The ``demos/demo_stretcher_*.py`` scripts share these helpers. The quick-run switch, the
output folders and rank-0 printing come from :mod:`dolfinx_cell.demo_support`
(``DOLFINX_CELL_QUICK=1`` or ``CI=true``: coarse mesh and Δt). Figures are drawn on rank 0
with matplotlib's Agg backend and saved atomically; every rank waits for them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from mpi4py import MPI

from .. import io
from ..demo_support import quick, say
from .stretcher import StretcherParams, run_stretcher

__all__ = ["Curve", "base_params", "plot_curves", "plot_profiles", "plot_sweep_with_profiles",
           "plot_vm_map", "summary", "sweep"]

Curve = tuple[str, Sequence[float], Sequence[float]]  # (legend label, x values, y values)


def base_params(**kw: Any) -> StretcherParams:
    """The demos' stretcher parameters, with ``kw`` replacing fields.

    Full runs use h = 0.1 R and Δt = 0.01 s; quick runs (:func:`~dolfinx_cell.demo_support.quick`)
    h = 0.3 R and Δt = 0.1 s.
    """
    p = StretcherParams(h=0.3, dt=0.1) if quick() else StretcherParams(h=0.1, dt=0.01)
    return replace(p, **kw)


def summary(folder: Path, data: dict[str, Any], comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Write ``folder/summary.json`` atomically: ``{"quick": quick(), **data}``."""
    io.write_json(folder / "summary.json", {"quick": quick(), **data}, comm)


def sweep(cases: Sequence[tuple[str, dict[str, Any], StretcherParams]],
          keys: Sequence[str] = ("peak_strain_axis", "residual_strain_axis", "wall_time"),
          ) -> tuple[list[dict[str, Any]], list[Curve]]:
    """Run one stretcher simulation per case and collect its table row and strain curve.

    Args:
        cases: ``(label, fields, params)``: the legend label of the curve, the fields that
            identify the case in the table row (e.g. ``{"alpha": 2.5}``) and the parameters.
        keys: result entries copied into each row after ``fields``.

    Returns:
        The rows (``{**fields, key: result[key], ...}``) and the curves
        ``(label, times, strain_axis)``; one line per case is printed on rank 0.
    """
    rows: list[dict[str, Any]] = []
    curves: list[Curve] = []
    for label, fields, p in cases:
        r = run_stretcher(p)
        rows.append({**fields, **{k: r[k] for k in keys}})
        curves.append((label, r["times"], r["strain_axis"]))
        case = "  ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in fields.items())
        say(f"{case}  peak={r['peak_strain_axis']:.5f} at {r['t_peak']:.2f} s  "
            f"residual={r['residual_strain_axis']:.5f}  ({r['wall_time']:.1f} s)")
    return rows, curves


def plot_curves(path: Path, curves: Sequence[Curve],
                xlabel: str = "t (s)", ylabel: str = "strain along the laser axis",
                extra: Any = None, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Line plot on rank 0 (Agg), saved atomically; ``extra(fig)`` may add panels."""
    if comm.rank == 0:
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
        io.save_figure(fig, path)
    comm.barrier()


def plot_profiles(fig: Any, p: StretcherParams, key: str, idx: int, label: str, panel: int,
                  values: Any) -> None:
    """Panel ``panel`` of ``fig``: parameter ``idx`` (0 = k, 1 = η1) against ρ for each value
    of ``key`` ("alpha" or "profile"), the other profile settings taken from ``p``."""
    import numpy as np

    from ..constitutive.fields import RadialProfile
    from .stretcher import PARAMETER_SETS

    ax = fig.add_subplot(1, 3, panel)
    rho = np.linspace(0, 1, 201)
    ps = PARAMETER_SETS[p.params]
    for v in values:
        q = replace(p, **{key: v})
        prof = RadialProfile(ps["cortex"][idx], ps["cyto"][idx], q.rho_c, q.alpha, q.profile)
        ax.plot(rho, prof.evaluate(rho), label=f"{key}={v}")
    ax.set_xlabel("ρ")
    ax.set_ylabel(label)


def plot_sweep_with_profiles(path: Path, curves: Sequence[Curve], p: StretcherParams, key: str,
                             values: Sequence[Any]) -> None:
    """Strain curves (left) with the k(ρ) and η1(ρ) profiles of each ``key`` value."""

    def extra(fig: Any) -> None:
        plot_profiles(fig, p, key, 0, "k (Pa)", 2, values)
        plot_profiles(fig, p, key, 1, "η1 (Pa s)", 3, values)

    plot_curves(path, curves, extra=extra)


def plot_vm_map(path: Path, m: dict[str, Any], res: dict[str, Any], title: str,
                comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Filled contours of the spring von Mises stress ``m`` (``r``, ``z``, ``vm`` at the
    quadrature points) in the (r, z) quarter, with the maximum of ``res`` (red star) and the
    cortex boundary ρ = ρc (white dashes); drawn on rank 0, saved atomically."""
    if comm.rank == 0:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import numpy as np

        fig, ax = plt.subplots(figsize=(4.6, 4))
        tc = ax.tricontourf(m["r"], m["z"], m["vm"], levels=30)
        fig.colorbar(tc, ax=ax, label="von Mises of the spring (Pa)")
        R = res["params"]["radius"]
        ax.plot(res["vm_max_rho"] * R * math.sin(res["vm_max_theta"]),
                res["vm_max_rho"] * R * math.cos(res["vm_max_theta"]), "r*", ms=12)
        t = np.linspace(0, math.pi / 2, 100)
        rc = 1 - res["params"]["cortex"]
        ax.plot(rc * R * np.sin(t), rc * R * np.cos(t), "w--", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlabel("r (µm)")
        ax.set_ylabel("z, laser axis (µm)")
        ax.set_title(title, fontsize=9)
        io.save_figure(fig, path)
    comm.barrier()
