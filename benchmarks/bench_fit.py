"""What a fit costs: 3-parameter fits (stretcher; block at finite strain), and a batch.

1. The stretcher's creep curve (3pF, exponential profile, the 0.2 s set of Table 4.2,
   default mesh; quick: h = 0.4), made by the model at known cortex k, η1, η2 and fitted
   from a factor 3 away, with tangent-linear sensitivities and again with central
   differences: wall time, forward runs, tangent solves, iterations, final cost and the
   recovery error of each, and the ratio of their times.
2. The same comparison at finite strain: a 3pF block (k, η1, η2) creeping to 90 % strain
   and recovering (P2, h = 0.15; quick: h = 0.5), where every forward step is a Newton
   solve and the tangent adds one factorization per step and one back-substitution per
   parameter.
3. A batch of 8 synthetic KV block curves (1 % noise) fitted on 1 rank and on 2 ranks
   (``mpiexec -n 2``, the communicator split per fit): the speedup.

    PYTHONPATH=. python3 benchmarks/bench_fit.py        (DOLFINX_CELL_QUICK=1: coarser)
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from dolfinx_cell import demo_support
from dolfinx_cell.fitting import Data, fit
from dolfinx_cell.fitting.batch import fit_batch
from dolfinx_cell.scenes import block, stretcher

COMM = MPI.COMM_WORLD
ROOT = Path(__file__).resolve().parents[1]


def _compare(module, true, start, data: Data, free: list[str]) -> dict:
    """The same fit with tangent-linear sensitivities ("auto") and with differences."""
    out = {}
    for method in ("auto", "fd"):
        r = fit(module, start, data, free, comm=COMM, sensitivities=method)
        err = max(abs(r.estimates[n] / getattr(true, n) - 1) for n in free)
        out[method] = {"fit_s": r.seconds, "forward_runs": r.forward_runs,
                       "tangent_solves": r.tangent_solves, "iterations": r.iterations,
                       "max_rel_error": err, "cost": r.cost,
                       "methods": sorted(set(r.sensitivity_method.values()))}
    return out


def stretcher_fit(quick: bool) -> dict:
    true = stretcher.StretcherParams(params="table42-0.2s", h=0.4 if quick else 0.2, dt=0.05,
                                     k_cortex=135.0, eta1_cortex=60.0, eta2_cortex=8.0)
    t0 = time.perf_counter()
    rec = stretcher.simulate(true, None, COMM)
    one_run = time.perf_counter() - t0
    last = {float(r["t"]): float(r["strain_axis"]) for r in rec.rows}
    t = np.array(sorted(last))[1::2]  # every other instant, as a measured curve would be
    data = Data(t, np.array([last[x] for x in t]), None, "strain_axis")
    free = ["k_cortex", "eta1_cortex", "eta2_cortex"]
    start = dataclasses.replace(true, k_cortex=3 * 135.0, eta1_cortex=20.0, eta2_cortex=24.0)
    out = {"dofs": rec.simulation.num_dofs(), "points": len(data), "one_run_s": one_run}
    return {**out, **_compare(stretcher, true, start, data, free)}


def finite_strain_fit(quick: bool) -> dict:
    true = block.BlockParams(model="3pf", k=0.1, eta1=2.0, eta2=2.0, sigma0=0.03, t_off=30.0,
                             dt=2.0, kinematics="finite-strain", h=0.5 if quick else 0.15,
                             degree=1 if quick else 2)
    rec = block.simulate(true, None, COMM)
    last = {float(r["t"]): float(r["strain_zz"]) for r in rec.rows}
    t = np.array(sorted(last))[1:]
    data = Data(t, np.array([last[x] for x in t]), None, "strain_zz")
    free = ["k", "eta1", "eta2"]
    start = dataclasses.replace(true, k=0.3, eta1=2.0 / 3, eta2=6.0)
    out = {"dofs": rec.simulation.num_dofs(), "points": len(data),
           "max_strain": float(np.max(np.abs(data.y)))}
    return {**out, **_compare(block, true, start, data, free)}


def _report(title: str, res: dict) -> None:
    print(title)
    for method in ("auto", "fd"):
        r = res[method]
        print(f"  {'/'.join(r['methods']):8s} {r['fit_s']:6.1f} s, {r['forward_runs']} "
              f"forward runs, {r['tangent_solves']} tangent solves, {r['iterations']} "
              f"iterations, cost {r['cost']:.2e}, largest relative error "
              f"{r['max_rel_error']:.1e}")
    print(f"  time of differences / tangent: {res['fd']['fit_s'] / res['auto']['fit_s']:.2f}",
          flush=True)


def _curves(folder: Path, n: int) -> None:
    true = block.BlockParams(model="kv", t_off=30.0, dt=2.0)
    rec = block.simulate(true, None, MPI.COMM_SELF)
    last = {float(r["t"]): float(r["strain_zz"]) for r in rec.rows}
    t = np.array(sorted(last))[1:]
    y = np.array([last[x] for x in t])
    for i in range(n):
        noisy = y * (1 + 0.01 * np.random.default_rng(i).standard_normal(len(y)))
        rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t, noisy))
        (folder / f"cell{i:02d}.csv").write_text(f"t,strain_zz\n{rows}\n")


def batch_time(folder: str) -> float:
    """Fit every curve of ``folder`` on COMM_WORLD; the wall time (max over ranks)."""
    t0 = time.perf_counter()
    rows = fit_batch(block, block.BlockParams(model="kv", t_off=30.0, dt=2.0), folder,
                     ["E", "eta"], comm=COMM)
    if any(r["status"] != "ok" for r in rows):
        raise RuntimeError(f"a batch fit failed: {rows}")
    return COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)


def main() -> None:
    demo_support.quiet()
    if len(sys.argv) > 2 and sys.argv[1] == "--batch-only":
        s = batch_time(sys.argv[2])
        if COMM.rank == 0:
            print(json.dumps({"seconds": s}))
        return
    quick = demo_support.quick()
    sf = stretcher_fit(quick)
    if COMM.rank == 0:
        _report(f"stretcher 3-parameter fit ({sf['dofs']} dofs, {sf['points']} points; the "
                f"first run, with its mesh, {sf['one_run_s']:.2f} s):", sf)
    ff = finite_strain_fit(quick)
    if COMM.rank == 0:
        _report(f"finite-strain 3pF block fit ({ff['dofs']} dofs, {ff['points']} points, "
                f"strain up to {ff['max_strain']:.2f}):", ff)
    if COMM.size > 1:
        return
    with tempfile.TemporaryDirectory() as tmp:
        _curves(Path(tmp), 8)
        batch_time(tmp)  # compile once before timing
        one = batch_time(tmp)
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                   PYTHONPATH=str(ROOT))
        out = subprocess.run(["mpiexec", "-n", "2", sys.executable, __file__, "--batch-only",
                              tmp], env=env, capture_output=True, text=True, check=True)
        two = json.loads(out.stdout.strip().splitlines()[-1])["seconds"]
    print(f"batch of 8 KV curves: {one:.2f} s on 1 rank, {two:.2f} s on 2 ranks: "
          f"speedup {one / two:.2f}", flush=True)


if __name__ == "__main__":
    main()
