"""How accurate a run's observables are in space.

**The estimate.** A run is repeated, with the same time steps, by a *companion* that is
more accurate: the next element degree p + 1 on the same mesh, or, where a scene admits
no higher degree (contact: P1 or P2 nodes), the same degree on a mesh with both sizes
halved. The difference of an observable Q between the two runs estimates the run's error:

    Q_h − Q = (Q_h − Q_c) + (Q_c − Q),   |Q_c − Q| ≪ |Q_h − Q|,

so est = |Q_h − Q_c| over the true |Q_h − Q| is 1 ± (the companion's error over the
run's): a factor h/R better at degree p + 1, 2^{−k} better on the halved mesh (k the
observable's rate). The same mesh matters: on an unstructured mesh the pointwise error of
a strain does not fall smoothly with h (gmsh draws a new mesh), so a Richardson estimate
from a coarser mesh can be off by 30× (measured: the sphere's equator strain), while the
p + 1 companion on the same cells sees the same mesh's error. Effectivity (the estimate
over the true error) is measured in ``tests/test_space_error.py`` on every case with a
closed form or a converged reference, and must lie in [1/3, 3].

**Why this method, and its cost.** It needs nothing from a scene but its parameters, so
one piece of code estimates a static sphere, a creeping block, a transient with contact
and history variables, and a fit's forward model. A residual or dual-weighted estimator
would need the adjoint of every term and of the history recursion, backwards in time.
The price is a second run: at degree p + 1 about 2.3× the dofs (P2 → P3 in 2D) and
2–4× the time; on the halved mesh 4× the dofs and 4–8× the time. ``--no-space-error``
skips it.

**Transients.** The companion runs the history up to the state that decides the
observables (a scene's ``decisive_end``: the stretcher's peak, the end of a ramp) and
stops there; it cannot start later, since the history variables there depend on every
earlier step.

**The time part.** On adaptive steps the time error is the controller's tolerance
``rtol`` (met within a factor 3 on every closed-form case, ``docs/time_stepping.md``);
fixed steps carry no estimate. The companion takes the same fixed steps, or its own
adaptive steps at the same ``rtol``, so that the difference is spatial to ≈ 2 rtol.

A mesh chosen to reach an accuracy (``--tol``) is :mod:`dolfinx_cell.tolerance`'s.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from mpi4py import MPI

from . import meshes
from .errors import SolverError, ValidityStop
from .param_groups import flat_dict

__all__ = ["SpaceEstimate", "degree_of", "dofs_of", "error_line", "estimate", "mesh_sizes",
           "refined", "time_tolerance"]

WARN_FACTOR = 10.0  # warn when the space part exceeds the time tolerance by this much


@dataclass(frozen=True)
class SpaceEstimate:
    """The spatial error estimate of a run's observables."""

    values: dict[str, float]  # each observable on the run's mesh
    errors: dict[str, float]  # the estimated |Q_h − Q| of each
    degree: int  # the run's element degree p
    how: str  # what the companion refined: the degree, or the mesh
    companion: dict[str, Any] = field(default_factory=dict)  # its sizes, dofs and run time
    unavailable: str | None = None  # why there is no estimate (None: there is one)

    @property
    def relative(self) -> dict[str, float]:
        """The errors over |Q| (the error itself where Q is 0)."""
        return {k: e / abs(self.values[k]) if self.values[k] else e
                for k, e in self.errors.items()}

    @property
    def worst(self) -> float | None:
        """The largest relative error (None: no estimate)."""
        rel = self.relative
        return max(rel.values()) if rel else None

    def as_dict(self) -> dict[str, Any]:
        return {"method": f"a companion run at {self.how}", "errors": self.errors,
                "relative": self.relative,
                "worst_relative": self.worst, "companion": self.companion,
                "unavailable": self.unavailable}


def mesh_sizes(params: Any) -> dict[str, float]:
    """The scene's offered mesh sizes (h, and h_surface where it is offered and set)."""
    flat = flat_dict(params)
    out = {"h": float(flat["h"])} if "h" in flat else {}
    if flat.get("h_surface") is not None:
        out["h_surface"] = float(flat["h_surface"])
    return out


def refined(params: Any) -> tuple[Any, str]:
    """The companion of ``params``: degree p + 1 on the same mesh, or, where the scene
    refuses it, the mesh sizes halved. Returns the parameters and what was refined.

    Raises:
        ValueError: neither companion is admitted (one line naming why).
    """
    p = degree_of(params)
    try:
        return dataclasses.replace(params, degree=p + 1), f"degree {p + 1} on the same mesh"
    except (ValueError, TypeError) as first:
        sizes = mesh_sizes(params)
        if not sizes:
            raise ValueError(f"no companion: {first}, and the scene offers no mesh size") \
                from None
        try:
            return (dataclasses.replace(params, **{k: v / 2 for k, v in sizes.items()}),
                    "the mesh sizes halved")
        except ValueError as second:
            raise ValueError(f"no companion: {first}; {second}") from None


def degree_of(params: Any) -> int:
    """The element degree of ``params`` (1 where the scene offers none)."""
    return int(flat_dict(params).get("degree", 1))


def estimate(offer: Any, params: Any, result: dict[str, Any], comm: Any,
             size_map: Any = None) -> SpaceEstimate:
    """The spatial error estimate of ``result`` (the summary of a run of ``params``) by a
    more accurate companion run of ``offer`` (see the module docstring). A companion that
    cannot be built or does not finish gives an estimate marked ``unavailable``, with the
    reason. ``size_map``: the size field the run was meshed with
    (:func:`~dolfinx_cell.meshes.adapted`); the companion meshes with it, or with its
    sizes halved."""
    keys = [k for k in offer.space_observables
            if isinstance(result.get(k), (int, float)) and math.isfinite(result[k])]
    values = {k: float(result[k]) for k in keys}
    p = degree_of(params)
    try:
        fine, how = refined(params)
    except ValueError as exc:
        return SpaceEstimate(values, {}, p, how="none", unavailable=str(exc))
    try:  # the history after the decisive state is not run
        cut = offer.decisive_end(fine, result)
    except ValueError:  # parameters a shorter run does not admit: the whole run
        cut = None
    fine = fine if cut is None else cut
    t0 = time.perf_counter()
    if size_map is not None and "degree" not in how:
        size_map = size_map.scaled(0.5)
    try:
        with meshes.adapted(size_map):
            other = offer.run(fine, None, comm)
    except (ValidityStop, SolverError, ValueError) as exc:
        return SpaceEstimate(values, {}, p, how=how,
                             unavailable=f"the companion run failed: {exc}")
    seconds = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    errors = {k: abs(float(other[k]) - v) for k, v in values.items()
              if isinstance(other.get(k), (int, float))}
    info = {**mesh_sizes(fine), "degree": degree_of(fine), "run_time_s": seconds,
            "dofs": dofs_of(other), "t_end": getattr(cut, "t_end", None)}
    return SpaceEstimate(values, errors, p, how, info)


def dofs_of(summary: dict[str, Any]) -> Any:
    """The dofs a run's summary reports (its mesh's, or the scene's own key)."""
    mesh = summary.get("mesh")
    if isinstance(mesh, dict) and "dofs" in mesh:
        return mesh["dofs"]
    return summary.get("num_dofs", summary.get("dofs"))


def time_tolerance(result: dict[str, Any]) -> float | None:
    """The time steps' tolerance ``rtol`` of an adaptive run (None: fixed steps or a
    static scene)."""
    ts = result.get("time_stepping")
    if isinstance(ts, dict) and ts.get("mode") == "adaptive":
        return float(ts["rtol"])
    return None


def error_line(result: dict[str, Any], est: SpaceEstimate) -> tuple[str, str | None]:
    """``error: time ≤ …, space ≈ …`` and a warning when the space part exceeds the time
    tolerance by :data:`WARN_FACTOR` (None: no warning)."""
    rtol = time_tolerance(result)
    ts = result.get("time_stepping")
    if rtol is not None:
        time_part = f"time ≤ {rtol:.2g} (adaptive steps)"
    elif isinstance(ts, dict) and ts.get("mode") not in (None, "static"):
        time_part = "time: fixed steps, not estimated (use --rtol)"
    else:
        time_part = "time: none (static)"
    worst = est.worst
    if est.unavailable is not None or worst is None:
        return f"error: {time_part}, space: not estimated ({est.unavailable})", None
    line = f"error: {time_part}, space ≈ {worst:.2g} (worst relative, {_which(est)})"
    warn = None
    if rtol is not None and worst > WARN_FACTOR * rtol:
        warn = (f"the spatial error ≈ {worst:.2g} exceeds the time tolerance rtol={rtol:.2g} "
                f"{worst / rtol:.0f}x: refine the mesh (--h, --h-surface) or ask for "
                "--tol")
    return line, warn


def _which(est: SpaceEstimate) -> str:
    rel = est.relative
    return max(rel, key=lambda k: rel[k])
