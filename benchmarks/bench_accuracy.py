"""What accuracy costs, for every scene: ask for ``--tol``, measure what it achieved.

For each scene and each requested tolerance, :func:`dolfinx_cell.tolerance.meet` chooses
rtol = tol/2 and a mesh whose spatial estimate of the scene's observables is ≤ tol/2,
twice: adapted to the error (``--tol-mesh adapted``, the default; the block, exact in
space, declares nothing to adapt for and is refined uniformly either way) and refined
uniformly (``--tol-mesh uniform``). The achieved error is the worst relative error of
those observables against a reference: the closed form where there is one, otherwise a
run on a mesh finer than any tried, at rtol = 1e-6 (1e-5 for the aspiration, asked for
1e-2). The indentation is measured in ``bench_adaptive_mesh.py`` (Hertz), against a
reference 8× finer: a reference here would be the estimate's own companion (the sizes
halved) or 200 000 dofs. Prints, per scene, tolerance and way, the achieved error,
the estimate, the meshes tried, the final dofs, the steps and the wall time (the meshes
tried and their companions included), and writes ``bench_accuracy.json`` into
``$DOLFINX_CELL_OUT`` (default .) after every run, so that an interrupted run keeps what
it measured.

Run: ``python3 benchmarks/bench_accuracy.py [SCENE ...] [--tols T,T]`` (the scenes named,
default all; the tolerances given, default each scene's;
``DOLFINX_CELL_QUICK=1`` or ``CI=true``: the sphere and the block at tol = 1e-2 only).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Callable
from typing import Any

from mpi4py import MPI

from dolfinx_cell import demo_support, tolerance
from dolfinx_cell.scenes import compression, pipette, sphere, stretcher
from dolfinx_cell.scenes.aspiration import AspirationParams
from dolfinx_cell.scenes.block import BlockParams
from dolfinx_cell.scenes.contract import load

COMM = MPI.COMM_WORLD


def _closed_sphere(result: dict[str, Any]) -> dict[str, float]:
    return {"strain_axis": result["analytic_axis"], "strain_equator": result["analytic_equator"]}


def _closed_block(result: dict[str, Any]) -> dict[str, float]:
    ex = result["exact"]
    return {"peak_strain_zz": max(ex, key=abs)}


def _fine(offer: Any, params: Any, sizes: dict[str, float],
          rtol: float = 1e-6) -> Callable[[dict], dict]:
    """A reference run of ``params`` on the mesh ``sizes`` at ``rtol`` (computed once)."""
    cache: dict[str, dict[str, float]] = {}

    def ref(_: dict[str, Any]) -> dict[str, float]:
        if not cache:
            p = dataclasses.replace(params, dt=None, rtol=rtol, **sizes)
            res = offer.run(p, None, COMM)
            cache.update({k: float(res[k]) for k in offer.space_observables})
        return cache

    return ref


def cases(quick: bool) -> list[tuple[str, Any, Callable[[dict], dict], tuple[float, ...]]]:
    """(scene, start parameters, reference of a result, tolerances)."""
    out: list[tuple[str, Any, Callable[[dict], dict], tuple[float, ...]]] = [
        ("sphere", sphere.SphereParams(degree=2, h=0.5, h_surface=0.25), _closed_sphere,
         (1e-2,) if quick else (1e-2, 1e-3, 1e-4)),
        ("block", BlockParams(model="sls", t_off=30.0), _closed_block,
         (1e-2,) if quick else (1e-2, 1e-3, 1e-4)),
    ]
    if quick:
        return out
    st = stretcher.StretcherParams()
    pp = pipette.PipetteParams()
    cp = compression.CompressionParams()
    ap = AspirationParams()
    out += [
        ("stretcher", st, _fine(load("stretcher"), st, {"h": 0.025}), (1e-2, 1e-3)),
        ("pipette", pp, _fine(load("pipette"), pp, {"h": 0.05, "h_surface": 0.025}),
         (1e-2, 1e-3)),
        ("compression", cp, _fine(load("compression"), cp, {"h": 0.05, "h_surface": 0.0125}),
         (1e-2, 1e-3)),
        ("aspiration", ap, _fine(load("aspiration"), ap, {"h": 0.1, "h_surface": 0.00625}, 1e-5),
         (1e-2,)),
    ]
    return out


def measure(name: str, start: Any, reference: Callable[[dict], dict], tol: float,
            refine: str) -> dict:
    offer = load(name)
    t0 = time.perf_counter()
    met = tolerance.meet(offer, start, tol, COMM, refine=refine)
    seconds = COMM.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    result, tried = met.result, met.meshes
    ref = reference(result)
    achieved = max(abs(float(result[k]) - v) / abs(v) for k, v in ref.items())
    ts = result.get("time_stepping") or {}
    return {"scene": name, "tol": tol, "refine": met.refine, "achieved": achieved,
            "estimate": met.estimate.worst, "reference": ref, "meshes": met.meshes_tried,
            "final_mesh": tried[-1], "dofs": tried[-1]["dofs"], "steps": ts.get("steps"),
            "seconds": seconds, "met": achieved <= tol, "tried": tried}


def main(argv: list[str]) -> None:
    import argparse

    demo_support.quiet()
    quick = demo_support.quick()
    rows: list[dict[str, Any]] = []
    chosen = cases(quick)
    parser = argparse.ArgumentParser(prog="bench_accuracy")
    names = [n for n, *_ in chosen]
    parser.add_argument("scenes", nargs="*", help=f"of {', '.join(names)} (default: all)")
    parser.add_argument("--tols", type=lambda s: tuple(float(v) for v in s.split(",")),
                        default=None, help="the tolerances, comma-separated (default: "
                                           "each scene's own)")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.scenes) - set(names))
    if unknown:
        parser.error(f"no scene {', '.join(unknown)} (scenes: {', '.join(names)})")
    for name, start, reference, tols in chosen:
        if args.scenes and name not in args.scenes:
            continue
        ways = (("adapted", "uniform") if tolerance.adaptable(load(name), start) is None
                else ("uniform",))
        for tol in args.tols or tols:
            for refine in ways:
                rows.append(measure(name, start, reference, tol, refine))
                r = rows[-1]
                if COMM.rank == 0:
                    print(f"{name:>11} tol {tol:7.0e} {r['refine']:>8}: achieved "
                          f"{r['achieved']:.2e} (estimate {r['estimate']:.2e}), {r['meshes']} "
                          f"meshes, {r['dofs']} dofs, {r['steps']} steps, "
                          f"{r['seconds']:.1f} s, met: {r['met']}", flush=True)
                # after every run, so that a crash keeps what was measured
                demo_support.write_benchmark("bench_accuracy", {"quick": quick, "rows": rows})


if __name__ == "__main__":
    main(sys.argv[1:])
