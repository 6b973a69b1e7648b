"""What an adapted mesh buys: error against dofs and wall time, uniform beside adaptive.

Two cases, each with a reference whose own uncertainty is stated:

* ``stretcher``: the optical stretcher (Table 4.3 remodeling set, n = 18: the load's
  cos¹⁸θ concentration at the pole and the cortex's profile), P2, fixed steps dt = 0.1 s to
  t = 2.6 s (the peak at t_load = 2.5 s), the peak axial strain. Reference: P4 on a fine
  uniform mesh (h = 0.025 R);
* ``hertz``: the AFM indentation of a round cell (radius 5 µm, ν = 0.3) by a bead of
  2.5 µm, 0.5 µm deep, the cell resting on a rigid flat: two Hertz contacts. P2 (contact
  admits P1 and P2 only, so the indicator compares the P1 run on the same mesh and the
  estimate is the P2 run on the sizes halved), the force on the bead. Reference: P2 on
  the scene's own point-refined mesh, h = 0.0125, h_surface = 0.005 (200 000 dofs). Its
  uncertainty is about 1e-5: with node-wise contact, meshes of that fineness scatter by
  ±1e-5 (h = 0.05, 0.025, 0.0125 at h_surface = 0.005 or 0.0025: 0.339276, 0.339271,
  0.339269 nN; an adapted mesh with its sizes capped three ways: within 1e-5), so errors
  below 3e-5 are not resolved.

Uniform meshes (h_surface = h, h falling by √2), and for ``hertz`` also the scene's own
point-refined meshes (h and h_surface scaled together), against the meshes of
:func:`dolfinx_cell.adapt.refine_to` started from the coarsest uniform mesh. At each
adaptive mesh's error it reports the dofs and the run time a uniform mesh needs for the
same error: on the envelope of the uniform errors (the largest error of any uniform mesh
with as many dofs or more, interpolated log-log), so that a uniform mesh whose error
happens to cross zero does not count as reaching every error below it; the run time of
those dofs from a power law t = a N^b fitted to the uniform runs (single runs on a
shared machine vary by 2x). ``>`` marks an error below every uniform mesh tried (the
ratio is then a lower bound).

Then ``--tol``-like loops reach a target estimate: the uniform one scales h by
0.8 (target/estimate)^{1/p} (what ``--tol-mesh uniform`` does, with the
same fixed steps), the adaptive one is :func:`~dolfinx_cell.adapt.refine_to`; each
reports its final dofs, its achieved error and its whole time (every mesh tried, the
companions included).

Writes ``bench_adaptive_mesh.json`` and ``bench_adaptive_mesh.png`` (error against dofs
and against run time) to ``$DOLFINX_CELL_OUT`` (default .). The adaptive meshes keep to
the default cell limit; the references and the uniform loops may use 100 000 cells
(``DOLFINX_CELL_MAX_CELLS``). The adaptive curve stops at three times the reference's own
uncertainty (stretcher 4e-8: P4 at h = 0.04 and 0.025 agree to 3e-8).

    PYTHONPATH=. python3 benchmarks/bench_adaptive_mesh.py

``DOLFINX_CELL_QUICK=1`` or ``CI=true``: coarse references, three uniform meshes, three
adaptive ones, no loops.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from dolfinx_cell import adapt, demo_support, meshes, space_error, tolerance
from dolfinx_cell.io import save_figure
from dolfinx_cell.scenes.contract import load
from dolfinx_cell.scenes.indentation import IndentationParams
from dolfinx_cell.scenes.stretcher import StretcherParams

COMM = MPI.COMM_WORLD
LARGE = "100000"  # the cell limit of the references and the uniform loops


@contextlib.contextmanager
def _large() -> Iterator[None]:
    """The cell limit raised to :data:`LARGE` within the block."""
    old = os.environ.get(meshes.MAX_CELLS_ENV)
    os.environ[meshes.MAX_CELLS_ENV] = LARGE
    try:
        yield
    finally:
        if old is None:
            del os.environ[meshes.MAX_CELLS_ENV]
        else:
            os.environ[meshes.MAX_CELLS_ENV] = old


@dataclasses.dataclass(frozen=True)
class Case:
    """One benchmark case: the scene, its coarse start, the observable and references."""

    name: str
    scene: str
    start: Any  # the coarsest uniform mesh (the adaptive loop starts here)
    key: str  # the summary's value of the observable
    observable: adapt.Observable
    reference: dict[str, Any]  # the reference run's parameters, as changes of start
    uniform: tuple[float, ...]  # the uniform meshes' h
    graded: tuple[tuple[float, float], ...] = ()  # the scene's own refined meshes (h, hs)
    targets: tuple[float, ...] = ()  # the loops' target estimates
    floor: float = 1e-12  # the reference's own uncertainty (relative)


def cases(quick: bool) -> list[Case]:
    st = StretcherParams(h=0.2, dt=0.1, t_end=2.6)
    ind = IndentationParams(cell="sphere", nu=0.3, degree=2, h=0.2, h_surface=None, dt=0.5)
    sq = tuple(0.2 * 2 ** (-k / 2) for k in range(3 if quick else 11))
    return [
        Case("stretcher", "stretcher", st, "peak_strain_axis",
             adapt.Observable("strain_axis", near=(0.0, st.radius)),
             {"degree": 3 if quick else 4, "h": 0.1 if quick else 0.025},
             sq, targets=() if quick else (1e-3, 1e-4, 1e-5), floor=4e-8),
        Case("hertz", "indentation", ind, "force_nN", adapt.Observable("force_nN", "end"),
             {"h": 0.1 if quick else 0.0125, "h_surface": 0.01 if quick else 0.005},
             sq[:3] if quick else sq[:9],
             graded=((0.1, 0.02),) if quick else ((0.2, 0.04), (0.1, 0.02), (0.05, 0.01)),
             targets=() if quick else (1e-3,), floor=1e-5),
    ]


def _uniform_run(offer: Any, params: Any, key: str, ref: float) -> dict[str, Any]:
    t0 = time.perf_counter()
    res = offer.run(params, None, COMM)
    seconds = COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    return {"h": params.h, "h_surface": params.h_surface, "dofs": res["num_dofs"],
            "value": float(res[key]), "error": abs(float(res[key]) / ref - 1.0),
            "run_time_s": seconds}


def _envelope(rows: list[dict], field: str) -> tuple[np.ndarray, np.ndarray]:
    """(cost, error) of the uniform meshes, the error replaced by the largest of every
    mesh costing as much or more (a non-increasing curve)."""
    rows = sorted(rows, key=lambda r: r[field])
    cost = np.array([r[field] for r in rows], float)
    err = np.array([r["error"] for r in rows], float)
    return cost, np.maximum.accumulate(err[::-1])[::-1]


def _at_error(cost: np.ndarray, env: np.ndarray, err: float) -> tuple[float, bool]:
    """The cost at which the envelope falls to ``err`` (log-log between meshes), and
    whether it does within the meshes tried (else the largest cost: a lower bound)."""
    if env[-1] > err:
        return float(cost[-1]), False
    k = int(np.argmax(env <= err))
    if k == 0:
        return float(cost[0]), True
    x0, x1, y0, y1 = np.log(cost[k - 1]), np.log(cost[k]), np.log(env[k - 1]), np.log(env[k])
    return float(np.exp(x0 + (np.log(err) - y0) * (x1 - x0) / (y1 - y0))), True


def _uniform_loop(offer: Any, params: Any, key: str, ref: float, target: float) -> dict:
    """Scale h (and h_surface) by 0.8 (target/estimate)^{1/p} until the estimate is ≤
    target (at most tolerance.MAX_REFINEMENTS meshes; fixed steps kept)."""
    t0, p, rows = time.perf_counter(), int(params.degree), []
    for _ in range(tolerance.MAX_REFINEMENTS):
        res = offer.run(params, None, COMM)
        est = space_error.estimate(offer, params, res, COMM)
        e = est.relative.get(key)
        rows.append({"h": params.h, "dofs": res["num_dofs"], "estimate": e,
                     "error": abs(float(res[key]) / ref - 1.0)})
        if e is None or e <= target:
            break
        nxt = tolerance.next_mesh(params, None, tolerance.SAFETY * (target / e) ** (1.0 / p))
        if nxt is None:
            rows.append({"refused": "the next mesh exceeds the cell limit"})
            break
        params = nxt[0]
    last = [r for r in rows if "dofs" in r][-1]
    return {"kind": "uniform", "target": target, "meshes": len(rows), "dofs": last["dofs"],
            "estimate": last["estimate"], "error": last["error"],
            "met": last["estimate"] is not None and last["estimate"] <= target,
            "seconds": COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX), "rows": rows}


def _adaptive(offer: Any, case: Case, ref: float, target: float, meshes: int) -> dict:
    t0 = time.perf_counter()
    found = adapt.refine_to(offer, case.start, target, COMM, observable=case.observable,
                            max_meshes=meshes)
    rows = [{**r, "error": abs(r["value"] / ref - 1.0)} for r in found.rows]
    return {"kind": "adaptive", "target": target, "meshes": len(rows),
            "dofs": rows[-1]["dofs"], "estimate": rows[-1]["estimate"],
            "error": rows[-1]["error"], "met": found.met,
            "seconds": COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX), "rows": rows}


def study(case: Case, quick: bool) -> dict[str, Any]:
    offer = load(case.scene)
    say = demo_support.say
    partner = dataclasses.replace(case.start, degree=case.start.degree + (
        1 if case.scene == "stretcher" else -1))
    for p in (case.start, partner):  # compile the forms before anything is timed
        offer.run(p, None, COMM)
    with _large():
        ref = float(offer.run(dataclasses.replace(case.start, **case.reference), None,
                              COMM)[case.key])
    say(f"\n{case.name}: reference {case.key} = {ref!r}")
    with _large():
        uniform = [_uniform_run(offer, dataclasses.replace(case.start, h=h), case.key, ref)
                   for h in case.uniform]
        graded = [_uniform_run(offer, dataclasses.replace(case.start, h=h, h_surface=hs),
                               case.key, ref) for h, hs in case.graded]
    curve = _adaptive(offer, case, ref, 3 * case.floor, 3 if quick else 6)["rows"]
    say(f"{'mesh':>10} {'dofs':>7} {'error':>9} {'run s':>6} | uniform at equal error: "
        f"{'dofs':>8} {'ratio':>6} {'run s':>6} {'ratio':>6}")
    for r in uniform + graded:
        kind = "uniform" if r["h_surface"] is None else "graded"
        say(f"{kind:>10} {r['dofs']:7d} {r['error']:9.2e} {r['run_time_s']:6.2f}")
    b, a = np.polyfit(np.log([r["dofs"] for r in uniform]),
                      np.log([r["run_time_s"] for r in uniform]), 1)
    for r in curve:
        n, n_ok = _at_error(*_envelope(uniform, "dofs"), r["error"])
        s, s_ok = float(np.exp(a) * n**b), n_ok
        r.update(uniform_dofs=n, dofs_ratio=n / r["dofs"], dofs_bound=not n_ok,
                 uniform_time_s=s, time_ratio=s / r["run_time_s"], time_bound=not s_ok)
        say(f"{'adaptive':>10} {r['dofs']:7d} {r['error']:9.2e} {r['run_time_s']:6.2f} | "
            f"{' ' * 24}{n:8.0f} {'>' if not n_ok else ' '}{r['dofs_ratio']:5.1f} "
            f"{s:6.2f} {'>' if not s_ok else ' '}{r['time_ratio']:5.1f}")
    loops = []
    for target in case.targets:
        for kind in ("uniform", "adaptive"):
            if kind == "uniform":
                with _large():
                    row = _uniform_loop(offer, case.start, case.key, ref, target)
            else:
                row = _adaptive(offer, case, ref, target, adapt.MAX_MESHES)
            loops.append(row)
            say(f"  target {target:.0e} {kind:>8}: {row['meshes']} meshes, {row['dofs']} dofs,"
                f" error {row['error']:.2e} (estimate {row['estimate']:.2e}), "
                f"{row['seconds']:.1f} s, met: {row['met']}")
    return {"case": case.name, "reference": ref, "floor": case.floor, "uniform": uniform,
            "graded": graded,
            "adaptive": curve, "loops": loops}


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 2, figsize=(9, 3.6 * len(results)), squeeze=False)
    for row, res in zip(axes, results):
        for ax, field, label in ((row[0], "dofs", "dofs"), (row[1], "run_time_s",
                                                            "run time (s)")):
            for kind, style in (("uniform", "o-"), ("graded", "^-"), ("adaptive", "s-")):
                pts = sorted(res[kind], key=lambda p: p[field])
                if pts:
                    ax.loglog([p[field] for p in pts], [max(p["error"], 1e-12) for p in pts],
                              style, label=kind)
            ax.axhline(res["floor"], color="grey", ls="--", lw=0.8,
                       label="the reference's uncertainty")
            ax.set_xlabel(label)
            ax.set_ylabel("relative error")
            ax.set_title(res["case"])
            ax.legend()
    save_figure(fig, path)


def main() -> None:
    demo_support.quiet()
    quick = demo_support.quick()
    results = []
    for case in cases(quick):
        results.append(study(case, quick))
        demo_support.write_benchmark("bench_adaptive_mesh", {"quick": quick,
                                                             "cases": results})
    if COMM.rank == 0:
        plot(results, Path(os.environ.get(demo_support.OUT_ENV, ".")) /
             "bench_adaptive_mesh.png")


if __name__ == "__main__":
    main()
