"""What a tolerance buys: adaptive against uniform and graded time steps.

Four cases, each with a reference free of time-discretization error:

* ``block-kv``, ``block-3pf``: the block under creep and recovery (t_off = 30, t_end =
  60), against the closed-form 1D creep (exact in P1);
* ``stretcher-3pf``: the optical stretcher with a uniform cell of the 0.2 s cortex
  material of Table 4.2 (k = 135 Pa, η1 = 60, η2 = 8 Pa·s: retardation η2/k = 0.059 s).
  All parts share ν, so the semi-discrete solution is the elastic one at E = 1 times the
  creep compliance: ε(t) = ε₁ (J(t) − J(t − t_load)), with ε₁ from one elastic solve on
  the same mesh (the correspondence principle), so the error is temporal only;
* ``pipette-kv``: the Kelvin–Voigt neutrophil in the tapered pipette (contact; finite
  strain, 25 dyn/cm² held 30 s; quick: small strain, 10 s), against an adaptive run at
  rtol = 1e-6 (interpolated linearly to the other runs' instants).

For each case it runs the adaptive grid at rtol = 1e-2 … 1e-5, uniform grids (the number
of steps growing by √2) and graded grids (8 sub-steps after each jump, ratio 2; the
nominal step growing by √2). The error is max_t |y_h − y| / max_t |y| of the case's
observable (axial strain; the pipette's displacement). For each tolerance it prints the
adaptive run's error, steps and wall time and the ratios of steps and wall time of the
coarsest uniform grid, and of the cheapest graded grid, that reach the same error
("—": none of the grids tried did). It writes ``bench_adaptive.json`` and
``bench_adaptive.png`` (error against wall time, one curve per kind of grid) to
``$DOLFINX_CELL_OUT``.

    PYTHONPATH=. python3 benchmarks/bench_adaptive.py    (also run by bench_time_cost.py)

``DOLFINX_CELL_QUICK=1`` or ``CI=true``: coarser meshes, fewer grids.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_cell import demo_support, runner
from dolfinx_cell.analytic.creep import creep_compliance, fluid3_as_prony
from dolfinx_cell.constitutive.materials import elastic, fluid3
from dolfinx_cell.io import save_figure, write_json
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes.block import BlockParams, BlockStrains, block_scene, exact_strain
from dolfinx_cell.scenes.pipette import PipetteObserver, PipetteParams, pipette_scene
from dolfinx_cell.scenes.stretcher import StretcherObserver, StretcherParams, stretcher_scene

COMM = MPI.COMM_WORLD
RTOLS = (1e-2, 1e-3, 1e-4, 1e-5)
K_CO = (135.0, 60.0, 8.0)  # Table 4.2, 0.2 s set, cortex: k, η1, η2


def _say(*a: Any) -> None:
    if COMM.rank == 0:
        print(*a, flush=True)


class Case:
    """A scene whose time grid is swapped, an observable and its reference."""

    name = ""
    column = ""
    rtols = RTOLS  # the tolerances studied
    n_max = 2**16  # the most uniform steps tried

    def scene(self, grid: TimeGrid) -> Any:
        raise NotImplementedError

    def observers(self) -> list:
        raise NotImplementedError

    def reference(self, t: np.ndarray, after: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    t_end = 0.0

    def run(self, grid: TimeGrid) -> dict[str, Any]:
        t0 = time.perf_counter()
        rec = runner.run(self.scene(grid), self.observers())
        wall = COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        t, y = rec.column("t"), rec.column(self.column)
        after = np.array([False] + [a == b for a, b in zip(t[:-1], t[1:])])
        ref = self.reference(t, after)
        err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
        ts = rec.summary["time_stepping"]
        return {"error": err, "steps": ts["steps"], "wall": wall,
                "factorizations": rec.summary["counters"]["factorizations"],
                "t": t, "y": y}


class BlockCase(Case):
    column = "strain_zz"

    def __init__(self, model: str):
        self.name, self.p = f"block-{model}", BlockParams(model=model, t_off=30.0)
        self.t_end = self.p.t_end

    def scene(self, grid: TimeGrid) -> Any:
        return dataclasses.replace(block_scene(self.p), time=grid)

    def observers(self) -> list:
        return [BlockStrains(self.p)]

    def reference(self, t: np.ndarray, after: np.ndarray) -> np.ndarray:
        left = np.isin(t, (0.0, 30.0)) & ~after
        return exact_strain(self.p, t, left)


class StretcherCase(Case):
    column = "strain_axis"

    def __init__(self, quick: bool):
        self.name = "stretcher-3pf"
        self.p = StretcherParams(params="table42-0.2s", h=0.4 if quick else 0.2, dt=0.05)
        self.law = fluid3(*K_CO, self.p.nu)
        self.t_end = self.p.t_end
        one = runner.run(stretcher_scene(self.p, material=elastic(1.0, self.p.nu)),
                         [StretcherObserver(self.p)])
        self.eps1 = float(one.column("strain_axis")[1])  # just after the jump at t = 0
        self.J = creep_compliance(fluid3_as_prony(*K_CO))

    def scene(self, grid: TimeGrid) -> Any:
        return dataclasses.replace(stretcher_scene(self.p, material=self.law), time=grid)

    def observers(self) -> list:
        return [StretcherObserver(self.p)]

    def reference(self, t: np.ndarray, after: np.ndarray) -> np.ndarray:
        t_on = np.where((t == 0.0) & ~after, -1.0, t)  # before the jump: J = 0
        t_off = np.where((t == self.p.t_load) & ~after, -1.0, t - self.p.t_load)
        return self.eps1 * (self.J(t_on) - self.J(t_off))


class PipetteCase(Case):
    column = "displacement_um"

    def __init__(self, quick: bool):
        self.name = "pipette-kv"
        self.rtols = RTOLS[:3]  # the reference is rtol = 1e-6
        self.n_max = 2**9 if quick else 2**11
        mesh = dict(h=0.3, h_surface=0.15) if quick else {}
        self.p = PipetteParams(t_hold=10.0 if quick else 30.0,
                               kinematics="small-strain" if quick else "finite-strain", **mesh)
        self.t_end = self.p.t_end
        fine = self.run_plain(TimeGrid.make(self.t_end, None, 1e-6))
        self.t_ref, self.y_ref = fine.column("t"), fine.column(self.column)

    def run_plain(self, grid: TimeGrid) -> Any:
        return runner.run(self.scene(grid), self.observers())

    def scene(self, grid: TimeGrid) -> Any:
        return dataclasses.replace(pipette_scene(self.p), time=grid)

    def observers(self) -> list:
        return [PipetteObserver(self.p)]

    def reference(self, t: np.ndarray, after: np.ndarray) -> np.ndarray:
        return np.interp(t, self.t_ref, self.y_ref)


def _sweep(case: Case, grids: list[TimeGrid], floor: float) -> list[dict]:
    """Run ``grids`` (coarse to fine) until the error is below ``floor``."""
    rows = []
    for g in grids:
        r = case.run(g)
        rows.append(r)
        if r["error"] <= floor:
            break
    return rows


def _cheapest(rows: list[dict], err: float) -> dict | None:
    ok = [r for r in rows if r["error"] <= err]
    return min(ok, key=lambda r: r["steps"]) if ok else None


def study(case: Case, quick: bool) -> dict[str, Any]:
    """The three kinds of grid on one case (see the module docstring)."""
    for grid in (TimeGrid.make(case.t_end, None, case.rtols[0]),
                 TimeGrid(case.t_end, case.t_end / 8)):
        case.run(grid)  # compile the forms of both kinds of grid before any timing
    adaptive = [dict(case.run(TimeGrid.make(case.t_end, None, rt)), rtol=rt)
                for rt in case.rtols]
    floor = min(r["error"] for r in adaptive)
    n_max = min(case.n_max, 2**13) if quick else case.n_max
    ns = [int(round(8 * 2 ** (k / 2))) for k in range(0, 60)]
    uniform = _sweep(case, [TimeGrid(case.t_end, case.t_end / n) for n in ns if n <= n_max],
                     floor)
    graded = _sweep(case, [TimeGrid(case.t_end, case.t_end / n, grade_after_jumps=8)
                           for n in ns if n <= n_max // 2], floor)
    _say(f"\n{case.name}: error of max_t |y_h - y| / max |y|")
    _say(f"{'rtol':>7s} {'error':>9s} {'err/rtol':>8s} {'steps':>6s} {'wall s':>7s} {'LU':>4s} "
         f"{'uni steps x':>11s} {'uni time x':>10s} {'grad steps x':>12s} {'grad time x':>11s}")
    table = []
    for r in adaptive:
        u, g = _cheapest(uniform, r["error"]), _cheapest(graded, r["error"])
        row = {"rtol": r["rtol"], "error": r["error"], "steps": r["steps"], "wall": r["wall"],
               "factorizations": r["factorizations"],
               "uniform_steps_ratio": u["steps"] / r["steps"] if u else None,
               "uniform_time_ratio": u["wall"] / r["wall"] if u else None,
               "graded_steps_ratio": g["steps"] / r["steps"] if g else None,
               "graded_time_ratio": g["wall"] / r["wall"] if g else None}
        table.append(row)
        f = lambda v: f"{v:.2f}" if v is not None else "—"  # noqa: E731
        _say(f"{r['rtol']:7.0e} {r['error']:9.2e} {r['error'] / r['rtol']:8.2f} {r['steps']:6d} "
             f"{r['wall']:7.2f} {r['factorizations']:4d} {f(row['uniform_steps_ratio']):>11s} "
             f"{f(row['uniform_time_ratio']):>10s} {f(row['graded_steps_ratio']):>12s} "
             f"{f(row['graded_time_ratio']):>11s}")
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("t", "y")}  # noqa: E731
                          for r in rows]
    return {"case": case.name, "table": table, "adaptive": strip(adaptive),
            "uniform": strip(uniform), "graded": strip(graded)}


def main() -> list[dict[str, Any]]:
    demo_support.quiet()
    quick = demo_support.quick()
    out = Path(os.environ.get("DOLFINX_CELL_OUT", "."))
    results = []
    for make in (lambda: BlockCase("kv"), lambda: BlockCase("3pf"),
                 lambda: StretcherCase(quick), lambda: PipetteCase(quick)):
        results.append(study(make(), quick))
    if COMM.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    write_json(out / "bench_adaptive.json", results, COMM)  # atomic, rank 0
    if COMM.rank == 0:
        _plot(results, out / "bench_adaptive.png")
    return results


def _plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.8))
    for ax, res in zip(np.atleast_1d(axes), results):
        for kind, mk in (("uniform", "o-"), ("graded", "s-"), ("adaptive", "^-")):
            rows = sorted(res[kind], key=lambda r: r["wall"])
            ax.loglog([r["wall"] for r in rows], [r["error"] for r in rows], mk, label=kind,
                      ms=4)
        for r in res["adaptive"]:
            ax.annotate(f"{r['rtol']:.0e}", (r["wall"], r["error"]), fontsize=7,
                        textcoords="offset points", xytext=(4, 2))
        ax.set_title(res["case"])
        ax.set_xlabel("wall time (s)")
        ax.grid(True, which="major", lw=0.3)
    np.atleast_1d(axes)[0].set_ylabel("max relative error")
    np.atleast_1d(axes)[0].legend()
    save_figure(fig, path)


if __name__ == "__main__":
    main()
