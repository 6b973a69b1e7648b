"""One accuracy for the whole run (``--tol``): the time steps and a mesh chosen to reach it.

``tol`` splits in two halves: the time steps get ``rtol = tol/2`` (the step controller),
and the mesh is chosen so that the spatial estimate (:mod:`dolfinx_cell.space_error`) of
every observable the scene declares is ≤ tol/2, relative. Two ways to choose it:

* **adapted** (where the scene admits it: an ``adapt_observable`` and a run
  at degree p ± 1 on the same mesh). A starting mesh that meets the target is kept.
  Otherwise :func:`dolfinx_cell.adapt.refine_to` refines the
  mesh where the error of the scene's principal observable is, at its decisive state,
  and coarsens it elsewhere, until that observable's estimate meets the target. The run
  is then estimated for *all* its observables on that mesh; where one still misses the
  target, the whole size field is scaled by 0.8 (target/estimate)^{1/p} (at most
  :data:`MAX_REFINEMENTS` meshes);
* **uniform**: every mesh size is scaled that way, from the starting mesh. The fallback
  where a scene cannot be adapted (no adapt observable, as the block, exact in space; no
  run of degree p ± 1 on the same mesh), and a choice (``--tol-mesh uniform``).

``auto`` (the default) takes the scene's own choice, ``TOL_MESH = (way, why)`` (default
adapted): the plates and the pipette refine uniformly, since their graded default
meshes, refined uniformly, reached 1e-4 with fewer dofs and in less time than adapted
ones (``benchmarks/bench_accuracy.py``).

Either way the last mesh's run is a plain run of the scene, meshed with the size field
found (:func:`~dolfinx_cell.meshes.adapted`), and its estimate is the one reported. The
rows of :attr:`Met.meshes` say what each run was: ``uniform`` (a mesh scaled uniformly),
``start`` (the starting mesh, estimated for every observable: where it meets the target,
nothing is adapted), ``adapting`` (a mesh of the adaptive loop, estimated for the
principal observable; the first is the starting mesh), ``checked`` (the last of those
again, as the scene's plain run estimated for every observable: one more run and
companion of that mesh) and ``scaled`` (its size field scaled).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from mpi4py import MPI

from . import adapt, meshes, space_error
from .param_groups import flat_dict

__all__ = ["MAX_REFINEMENTS", "REFINE", "SAFETY", "Met", "adaptable", "choose", "meet",
           "next_mesh", "time_half"]

REFINE = ("auto", "adapted", "uniform")  # how --tol chooses the mesh (auto: as the scene says)
MAX_REFINEMENTS = 4  # the most meshes scaled (the starting one included)
SAFETY = 0.8  # a mesh is scaled below what the estimate asks for, by this factor


@dataclass
class Met:
    """What :func:`meet` found: the run that meets the tolerance, and how."""

    params: Any  # the run's parameters (rtol = tol/2 where the scene has adaptive steps)
    result: dict[str, Any]  # the run's summary
    estimate: space_error.SpaceEstimate  # its spatial estimate
    size_map: meshes.SizeMap | None  # the size field it was meshed with (None: its sizes)
    refine: str  # "adapted" or "uniform"
    why_uniform: str | None = None  # why the mesh was not adapted (None: it was, or asked)
    meshes: list[dict[str, Any]] = field(default_factory=list)  # one row per run (below)

    @property
    def meshes_tried(self) -> int:
        """The meshes tried: the first ``adapting`` mesh is the ``start`` mesh again, and a
        ``checked`` one the last ``adapting`` mesh."""
        kinds = [row["kind"] for row in self.meshes]
        return (sum(k in ("start", "uniform", "scaled") for k in kinds)
                + max(kinds.count("adapting") - 1, 0))

    def as_dict(self, tol: float) -> dict[str, Any]:
        """What the summary's ``tol`` says: asked, how, whether met, the runs."""
        return {"asked": tol, "refine": self.refine, "why_uniform": self.why_uniform,
                "met": self.estimate.worst is not None and self.estimate.worst <= tol / 2,
                "meshes_tried": self.meshes_tried, "meshes": self.meshes}


def adaptable(offer: Any, params: Any) -> str | None:
    """Why ``params`` cannot be run on an adapted mesh (None: it can)."""
    if offer.adapt_observable(params) is None:
        return f"scene '{offer.name}' declares no observable to adapt the mesh for"
    try:
        adapt.partners(offer, params)
    except ValueError as exc:
        return str(exc)
    return None


def choose(offer: Any, params: Any, refine: str = "auto") -> tuple[str, str | None]:
    """How ``--tol`` refines the mesh of ``params`` when asked for ``refine``, and why it
    does not adapt it (None: it does, or uniform was asked for). ``auto`` takes the
    scene's ``TOL_MESH`` (default adapted); adapted falls back to uniform where the scene
    cannot be adapted.

    Raises:
        ValueError: ``refine`` is none of :data:`REFINE` (one line).
    """
    if refine not in REFINE:
        raise ValueError(f"refine must be one of {', '.join(REFINE)}, got refine={refine!r}")
    if refine == "auto":
        refine, why = offer.tol_mesh
        if refine == "uniform":
            return "uniform", f"scene '{offer.name}' refines uniformly: {why}"
    if refine == "uniform":
        return "uniform", None
    why = adaptable(offer, params)
    return ("uniform", why) if why is not None else ("adapted", None)


def time_half(params: Any, tol: float) -> Any:
    """``params`` with adaptive time steps at rtol = tol/2, where the scene has them.

    Raises:
        ValueError: tol is not a number in (0, 0.5] (one line).
    """
    if not (isinstance(tol, float) and math.isfinite(tol) and 0 < tol <= 0.5):
        raise ValueError(f"tol must be a number in (0, 0.5], got tol={tol}")
    flat = flat_dict(params)
    if "rtol" not in flat:
        return params
    if flat.get("dt") is None:
        return dataclasses.replace(params, rtol=tol / 2)
    return dataclasses.replace(params, dt=None, rtol=tol / 2)


def next_mesh(params: Any, size_map: meshes.SizeMap | None, scale: float
              ) -> tuple[Any, meshes.SizeMap | None] | None:
    """The mesh with every size times ``scale``: the size field scaled, or, without one,
    the parameters' sizes; None where it would exceed the cell limit."""
    if size_map is not None:
        scaled = size_map.scaled(scale)
        return None if scaled.cells > meshes.max_cells() else (params, scaled)
    try:
        return dataclasses.replace(params, **{k: v * scale for k, v in
                                              space_error.mesh_sizes(params).items()}), None
    except ValueError:  # the scene's check of its cell count
        return None


def meet(offer: Any, params: Any, tol: float, comm: Any = None, *, refine: str = "auto",
         say: Any = None) -> Met:
    """Run ``params`` at ``rtol = tol/2`` on a mesh whose worst relative spatial estimate
    is ≤ tol/2 (the module docstring).

    Raises:
        ValueError: a bad ``tol`` or ``refine`` (one line, before any run).
    """
    comm = MPI.COMM_WORLD if comm is None else comm
    start = time_half(params, tol)
    refine, why = choose(offer, start, refine)
    target, p = tol / 2, space_error.degree_of(start)
    rows: list[dict[str, Any]] = []

    def check(kind: str, params: Any, size_map: meshes.SizeMap | None) -> tuple[dict, Any]:
        """The scene's plain run on the mesh of ``params`` and ``size_map``, estimated for
        every observable."""
        t0 = time.perf_counter()
        with meshes.adapted(size_map):
            result = offer.run(params, None, comm)
        est = space_error.estimate(offer, params, result, comm, size_map=size_map)
        sizes = space_error.mesh_sizes(params) if size_map is None else {}
        rows.append({"kind": kind, **sizes, "dofs": space_error.dofs_of(result),
                     "worst_relative": est.worst,
                     "run_time_s": comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)})
        if say is not None:
            say(f"--tol {tol:g}: {kind} mesh of {rows[-1]['dofs']} dofs: space ≈ {est.worst}")
        return result, est

    def met(est: Any) -> bool:
        return est.worst is None or est.worst <= target

    # the starting mesh: where it meets the target, nothing is refined
    result, est = check(refine if refine == "uniform" else "start", start, None)
    size_map = None
    if refine == "adapted" and not met(est):
        column, at, near = offer.adapt_observable(start)
        found = adapt.refine_to(offer, start, target, comm, observable=adapt.Observable(
            column, at, near), say=say)
        rows += [{"kind": "adapting", "cells": r["cells"], "dofs": r["dofs"],
                  "observable": column, "worst_relative": r["estimate"],
                  "run_time_s": r["total_s"]} for r in found.rows]
        size_map = found.size_map
        if size_map is not None:  # else the starting mesh, estimated above
            result, est = check("checked", start, size_map)
    for _ in range(MAX_REFINEMENTS - 1):  # scaled until every observable meets it
        if met(est):
            break
        nxt = next_mesh(start, size_map, SAFETY * (target / est.worst) ** (1.0 / p))
        if nxt is None:
            break  # not met within the cell limit: the summary says so, the CLI warns
        start, size_map = nxt
        result, est = check("uniform" if refine == "uniform" else "scaled", start, size_map)
    return Met(start, result, est, size_map, refine, why, rows)
