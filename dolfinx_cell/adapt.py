"""Meshes adapted to a run's spatial error: refine where the error is, coarsen elsewhere.

**The indicator.** The spatial estimate (:mod:`dolfinx_cell.space_error`) runs a
companion at degree p + 1 on the same mesh. Both runs keep the displacement of the state
that decides the observable (:class:`Capture`: its peak, or the end), and on each cell K

    η_K² = ∫_K ε(u_{p+1} − u_p) : ε(u_{p+1} − u_p) w dr dz

is the strain-norm error of u_p there (ε the axisymmetric strain, hoop term included).
Both displacements live on one mesh: no interpolation between meshes (dolfinx 0.5 has
none). w = 1 is the (r, z) area, not the volume r dr dz: the observables sit on the axis,
where the volume would make the cells count least. For a value read at a point
(``Observable.near``) w = 1/(d + δ), d the distance to it: a stand-in for the decay of
the observable's dual solution away from it. (1/(d + δ)² serves the pole's strain alone
better, 600 against 754 dofs at 1e-3 on the stretcher, but starves the cortex's inner
boundary, where its von Mises maximum lies: ``--tol 1e-3`` then needs 41 324 dofs
against 5 724.) Where a scene admits no degree p + 1
(contact: P1 and P2 only), a P2 run is compared with the P1 run on the same mesh (the
indicator of u_1's error, which sits where u_2's does) and its estimate is the P2 run
on the sizes halved, as in :mod:`~dolfinx_cell.space_error`.

**The size field.** On a cell of size h the error density d = η_K² / (A_K h^{2q}) is a
property of the solution (A_K its area, q the degree whose error η measures). A mesh of
sizes s(x) then has the error Σ d_K A_K s_K^{2q} and c ∫ s⁻² cells; the fewest cells for
an error make the cells' errors equal, d s^{2q+2} = λ (equidistribution). λ is chosen so
that the predicted error is the present one times ``SAFETY`` (target/estimate)^{1/β},
where the observable's error goes as the indicator's norm to the power β (1 at the first
mesh; then measured from the last two meshes, within [1, 2p/q]). Each cell's size changes
by at most ``MAX_REFINE`` (down) and ``MAX_COARSEN`` (up) per mesh, where the model
extrapolates least, and within ``SIZES`` of the body's size; a mesh has at most
``MAX_GROWTH`` times the cells of the last and keeps within the cell limit (its P2 companion
on the sizes halved too); the field grows by at most ``GROWTH`` per unit length. The
field is given to gmsh as a view on the previous mesh's triangles
(:class:`~dolfinx_cell.meshes.SizeMap`, corner sizes the area-weighted geometric mean of
their cells'), with a skirt of triangles beyond the boundary so that the curved boundary
lies inside it.

**The loop.** :func:`refine_to` (what ``--tol`` runs, :mod:`dolfinx_cell.tolerance`)
starts from the parameters' own mesh and iterates run, companion, indicator, size field
and a new mesh until the observable's estimate meets the target. A run on the last mesh
is ``with meshes.adapted(found.size_map): offer.run(found.params)``, the scene's code
untouched; a scene admits it when its ``simulate`` takes ``extra`` observers. On
adaptive steps each run takes its own steps, so the two decisive states also differ by
the time error, of order rtol (``--tol`` sets rtol to the spatial target).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI

from . import compat, meshes
from .constitutive.kinematics import AxisymmetricSmallStrain
from .space_error import refined

__all__ = ["CELLS_PER_AREA", "GROWTH", "MAX_COARSEN", "MAX_GROWTH", "MAX_MESHES", "MAX_REFINE",
           "NEAR_WIDTH", "SAFETY", "SIZES", "Adapted", "Capture", "Observable",
           "cell_indicator", "corners", "equidistribute", "map_of", "partners", "refine_to",
           "size_map"]

MAX_MESHES = 6  # the most meshes refine_to tries
SAFETY = 0.8  # the predicted error aims this much below what the target asks
MAX_REFINE = 4.0  # a cell's size shrinks by at most this factor per mesh
MAX_COARSEN = 2.0  # and grows by at most this factor
MAX_GROWTH = 4.0  # a mesh has at most this many times the cells of the one before
GROWTH = 0.3  # the size field grows by at most this per unit length
SIZES = (1e-3, 0.5)  # the sizes' bounds, over the body's reference length (R)
NEAR_WIDTH = 0.05  # the weight 1/(d + δ) of a point observable: δ over the body's extent
CELL_SHARE = 0.8  # a map asks for at most this share of the cell limit (its estimate errs)
SKIRT = 0.5  # the skirt beyond a boundary edge, over the edge's length
#: triangles per unit area at size 1 (gmsh's frontal-Delaunay: meshes.sizes.CELLS_PER_AREA)
CELLS_PER_AREA = meshes.sizes.CELLS_PER_AREA


@dataclass(frozen=True)
class Observable:
    """The observable a mesh is adapted for: a column of the scene's record, at its
    decisive state (``peak``: the largest |value|; ``end``: the last row)."""

    column: str  # e.g. strain_axis (the stretcher), force_nN (contact)
    at: str = "peak"
    near: tuple[float, float] | None = None  # (r, z) where a point value is read

    def __post_init__(self) -> None:
        if self.at not in ("peak", "end"):
            raise ValueError(f"at must be 'peak' or 'end', got at={self.at!r}")


class Capture:
    """Observer: keeps the displacement of the observable's decisive state (a copy of
    ``sim.u`` at the peak, or at the end) and the observable's value there."""

    def __init__(self, observable: Observable):
        self.observable = observable
        self.value: float | None = None
        self.t: float | None = None
        self._sim: Any = None
        self._x: np.ndarray | None = None

    def start(self, sim: Any) -> None:
        self._sim = sim

    def __call__(self, sim: Any) -> dict[str, float]:
        return {}

    def stop(self, row: dict[str, Any]) -> None:
        """Keep the state if it is the decisive one so far (never stops the run)."""
        col = self.observable.column
        if col not in row:
            raise ValueError(f"the record has no column {col!r} (columns: {sorted(row)})")
        v = float(row[col])
        if self.observable.at == "end" or self.value is None or abs(v) > abs(self.value):
            self.value, self.t = v, float(row["t"])
            self._x = self._sim.u.x.array.copy()
        return None

    def state(self) -> Any:
        """The kept displacement as a Function of the run's space."""
        if self._x is None:
            raise ValueError("no state was kept: the run recorded no row")
        u = fem.Function(self._sim.V)
        u.x.array[:] = self._x
        return u


def cell_indicator(u_p: Any, u_q: Any, degree: int, near: tuple[float, float] | None = None
                   ) -> np.ndarray:
    """η_K² of the module docstring on each owned cell of the mesh of ``u_p`` and ``u_q``
    (displacements of degrees p < q = ``degree`` on one mesh; the quadrature is of degree
    2q + 1), in the order of the mesh's cells; weighted by 1/(distance to ``near`` +
    :data:`NEAR_WIDTH` times the body's extent) where a point is given."""
    mesh = u_q.function_space.mesh
    if u_p.function_space.mesh is not mesh:
        raise ValueError("the indicator needs both displacements on one mesh")
    kin = AxisymmetricSmallStrain(mesh)
    e = kin.strain(u_q) - kin.strain(u_p)
    V0 = compat.create_scalar_space(mesh, "DG", 0)
    v = ufl.TestFunction(V0)
    dx = ufl.dx(domain=mesh, metadata={"quadrature_degree": 2 * int(degree) + 1})
    w: Any = 1.0
    if near is not None:  # a stand-in for the decay of the observable's influence
        x = ufl.SpatialCoordinate(mesh)
        extent = mesh.comm.allreduce(float(np.max(np.abs(mesh.geometry.x), initial=0.0)),
                                     op=MPI.MAX)
        w = 1.0 / (ufl.sqrt((x[0] - near[0]) ** 2 + (x[1] - near[1]) ** 2)
                   + NEAR_WIDTH * extent)
    vec = fem_petsc.assemble_vector(fem.form(ufl.inner(e, e) * w * v * dx))
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    out = np.asarray(vec.array)[compat.cell_dofs(V0)[:n, 0]].copy()
    vec.destroy()
    return np.maximum(out, 0.0)


def corners(mesh: Any) -> np.ndarray:
    """(n, 3, 2): the corner coordinates of each owned cell."""
    n = mesh.topology.index_map(mesh.topology.dim).size_local
    return mesh.geometry.x[:, :2][compat.geometry_nodes(mesh)[:n, :3]]


def _area(tri: np.ndarray) -> np.ndarray:
    a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def equidistribute(area: np.ndarray, eta2: np.ndarray, degree: int, reduction: float,
                   bounds: tuple[float, float], most: float) -> np.ndarray:
    """New cell sizes whose predicted strain-norm error is ``reduction`` times the present
    one, with equal errors per cell (the module docstring), within ``bounds``, within the
    per-mesh factors :data:`MAX_REFINE` and :data:`MAX_COARSEN` of each cell's size, and
    with at most :data:`MAX_GROWTH` times as many cells and at most ``most``."""
    h = np.sqrt(CELLS_PER_AREA * area)  # the size of a cell of this area
    p = degree
    lo = np.maximum(h / MAX_REFINE, bounds[0])
    hi = np.maximum(np.minimum(h * MAX_COARSEN, bounds[1]), lo)
    d = eta2 / (area * h ** (2 * p))
    goal = reduction**2 * float(eta2.sum())
    if goal <= 0.0:
        return hi

    def sizes(log_lam: float) -> np.ndarray:
        with np.errstate(divide="ignore", over="ignore"):
            s = np.exp((log_lam - np.log(d)) / (2 * p + 2))
        return np.clip(np.nan_to_num(s, nan=np.inf, posinf=np.inf), lo, hi)

    def error(log_lam: float) -> float:
        return float(np.sum(eta2 * (sizes(log_lam) / h) ** (2 * p)))

    most = min(MAX_GROWTH * len(area), most) / CELLS_PER_AREA

    def few(log_lam: float) -> bool:
        return float(np.sum(area / sizes(log_lam) ** 2)) <= most

    a, b = -800.0, 800.0  # log λ: the error grows and the cells fall with λ
    for _ in range(200):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if error(mid) < goal or not few(mid) else (a, mid)
    return sizes(b)


def _graded(points: np.ndarray, edges: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The largest field ≤ ``s`` that grows by at most :data:`GROWTH` per unit length
    along the edges."""
    length = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    s = s.copy()
    for _ in range(len(s)):
        before = s.copy()
        np.minimum.at(s, edges[:, 0], s[edges[:, 1]] + GROWTH * length)
        np.minimum.at(s, edges[:, 1], s[edges[:, 0]] + GROWTH * length)
        if np.array_equal(s, before):
            break
    return s


def _skirt(points: np.ndarray, tri: np.ndarray, sizes: np.ndarray):
    """The points, triangles and sizes of the mesh with a band of triangles beyond each
    boundary edge (:data:`SKIRT` times its length deep, carrying its corners' sizes)."""
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    third = np.concatenate([tri[:, 2], tri[:, 0], tri[:, 1]])
    _, first, count = np.unique(e, axis=0, return_index=True, return_counts=True)
    once = first[count == 1]
    a, b, c = e[once, 0], e[once, 1], third[once]
    t = points[b] - points[a]
    n = np.stack([t[:, 1], -t[:, 0]], axis=1)
    n *= np.sign(np.sum(n * (points[a] - points[c]), axis=1))[:, None]  # away from the cell
    m = len(points)
    k = np.arange(len(once))
    pts = np.concatenate([points, points[a] + SKIRT * n, points[b] + SKIRT * n])
    extra = np.concatenate([np.stack([a, b, m + len(once) + k], axis=1),
                            np.stack([a, m + len(once) + k, m + k], axis=1)])
    return pts, np.concatenate([tri, extra]), np.concatenate([sizes, sizes[a], sizes[b]])


def _on_root(tri_xy: np.ndarray, s_cell: np.ndarray) -> meshes.SizeMap:
    """The size map of cell sizes ``s_cell`` on the triangles ``tri_xy`` (all cells):
    corner sizes the area-weighted geometric mean of their cells', graded, skirted."""
    points, tri = np.unique(tri_xy.reshape(-1, 2), axis=0, return_inverse=True)
    tri = tri.reshape(-1, 3)
    area = _area(tri_xy)
    num, den = np.zeros(len(points)), np.zeros(len(points))
    np.add.at(num, tri.ravel(), np.repeat(area * np.log(s_cell), 3))
    np.add.at(den, tri.ravel(), np.repeat(area, 3))
    edges = np.unique(np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]),
                              axis=1), axis=0)
    s = _graded(points, edges, np.exp(num / den))
    cells = float(np.sum(CELLS_PER_AREA * area * np.mean(1.0 / s[tri] ** 2, axis=1)))
    return meshes.SizeMap(*_skirt(points, tri, s), cells=cells)


def map_of(mesh: Any, sizes: np.ndarray) -> meshes.SizeMap:
    """The size map of the cell sizes ``sizes`` on the owned cells of ``mesh`` (collective:
    made on rank 0, where gmsh runs, and shared)."""
    parts = mesh.comm.gather((corners(mesh), np.asarray(sizes, float)), root=0)
    out = None
    if mesh.comm.rank == 0:
        out = _on_root(np.concatenate([c for c, _ in parts]),
                       np.concatenate([s for _, s in parts]))
    return mesh.comm.bcast(out, root=0)


def size_map(mesh: Any, eta2: np.ndarray, degree: int, reduction: float,
             bounds: tuple[float, float], most: float) -> meshes.SizeMap:
    """The size field of the module docstring from the indicator ``eta2`` on the owned
    cells of ``mesh``, with at most ``most`` cells (collective: :func:`equidistribute`
    on rank 0, then :func:`map_of`)."""
    parts = mesh.comm.gather((corners(mesh), eta2), root=0)
    out = None
    if mesh.comm.rank == 0:
        tri = np.concatenate([c for c, _ in parts])
        eta = np.concatenate([e for _, e in parts])
        out = _on_root(tri, equidistribute(_area(tri), eta, degree, reduction, bounds, most))
    return mesh.comm.bcast(out, root=0)


@dataclass
class Adapted:
    """What :func:`refine_to` found: the parameters, the size field of the last mesh (None:
    the starting mesh met the target) and one row per mesh."""

    params: Any
    size_map: meshes.SizeMap | None
    rows: list[dict[str, Any]] = field(default_factory=list)

    @property
    def met(self) -> bool:
        return bool(self.rows) and self.rows[-1]["met"]


def _simulate(offer: Any, params: Any, obs: Observable, comm: Any,
              previous: Any = None) -> tuple[Any, Capture, float]:
    """A run of ``params`` (on the mesh of ``previous`` if given), its capture and time."""
    cap = Capture(obs)
    t0 = time.perf_counter()
    rec = offer.simulate(params, None, comm, previous=previous, extra=(cap,))
    seconds = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    if previous is not None and rec.simulation.mesh is not previous.mesh:
        raise ValueError(f"scene '{offer.name}': the second run did not reuse the mesh")
    return rec, cap, seconds


def partners(offer: Any, params: Any) -> tuple[Any, Any]:
    """The run on the same mesh that the indicator compares with (degree p + 1, or p − 1
    where the scene admits no p + 1), and the companion of the estimate where that is
    not the same run (None), the sizes halved.

    Raises:
        ValueError: the scene admits neither (contact at degree 1), in one line.
    """
    fine, how = refined(params)
    if "degree" in how:
        return fine, None
    if int(params.degree) < 2:
        raise ValueError(f"scene '{offer.name}': adapting needs a run at degree p ± 1 on "
                         f"the same mesh, but the scene admits {how} only at degree "
                         f"{params.degree}")
    return dataclasses.replace(params, degree=int(params.degree) - 1), fine


def _relative(value: float | None, other: float | None) -> float:
    """|other − value| / |value| (the difference itself where value is 0)."""
    if value is None or other is None:
        raise ValueError("the observable was not captured: the run never reached its "
                         "decisive time")
    return abs(other - value) / abs(value) if value else abs(other)


def refine_to(offer: Any, params: Any, target: float, comm: Any = None, *,
              observable: Observable, max_meshes: int = MAX_MESHES, say: Any = None
              ) -> Adapted:
    """Adapt the mesh of ``params`` until the relative estimate of ``observable`` is ≤
    ``target`` (at most ``max_meshes`` meshes; the module docstring).

    Returns:
        :class:`Adapted`; each row has the mesh's ``cells``, ``dofs``, the observable's
        ``value`` and its companion's, the relative ``estimate``, the indicator's norm
        ``energy``, ``met``, the run's ``run_time_s``, the mesh's ``total_s`` (with the
        indicator's and the estimate's runs), and the ``cells_predicted`` by the field.

    Raises:
        ValueError: a bad target or max_meshes, or a scene with no run at degree p ± 1.
    """
    comm = MPI.COMM_WORLD if comm is None else comm
    if not (isinstance(target, float) and math.isfinite(target) and 0 < target <= 0.5):
        raise ValueError(f"target must be a number in (0, 0.5], got target={target}")
    if isinstance(max_meshes, bool) or not isinstance(max_meshes, int) or max_meshes < 1:
        raise ValueError(f"max_meshes must be an integer >= 1, got max_meshes={max_meshes}")
    partner, halved = partners(offer, params)
    p, q = int(params.degree), min(int(params.degree), int(partner.degree))
    result = Adapted(params, None)
    beta = 1.0  # the observable's error as the indicator's norm to this power
    predicted = None
    for i in range(max_meshes):
        with meshes.adapted(result.size_map):
            rec, cap, t_run = _simulate(offer, params, observable, comm)
            other, cap_o, t_other = _simulate(offer, partner, observable, comm,
                                              rec.simulation)
        value, companion, t_comp = cap.value, cap_o.value, 0.0
        if halved is not None:  # the estimate: the same degree on the sizes halved
            half = None if result.size_map is None else result.size_map.scaled(0.5)
            with meshes.adapted(half):
                _, cap_h, t_comp = _simulate(offer, params if result.size_map else halved,
                                             observable, comm)
            companion = cap_h.value
        est = _relative(value, companion)
        low, high = (cap, cap_o) if partner.degree > p else (cap_o, cap)
        eta2 = cell_indicator(low.state(), high.state(), max(p, int(partner.degree)),
                              observable.near)
        energy = math.sqrt(comm.allreduce(float(eta2.sum()), op=MPI.SUM))
        sim = rec.simulation
        row = {"mesh": i, "cells": comm.allreduce(len(eta2), op=MPI.SUM),
               "cells_predicted": predicted, "dofs": sim.num_dofs(), "value": value,
               "companion": companion, "t_decisive": cap.t, "estimate": est,
               "energy": energy, "met": est <= target, "run_time_s": t_run,
               "total_s": t_run + t_other + t_comp}
        if result.rows:  # the observable's error against the indicator's norm: measured
            last = result.rows[-1]
            if energy < last["energy"] and est > 0 and last["estimate"] > 0:
                beta = min(max(math.log(last["estimate"] / est)
                               / math.log(last["energy"] / energy), 1.0), 2.0 * p / q)
        result.rows.append(row)
        if say is not None:
            say(f"adapt: mesh {i}: {row['cells']} cells, {row['dofs']} dofs, estimate "
                f"{est:.3g}")
        if row["met"] or i == max_meshes - 1:
            break
        g = sim.scene.geometry
        length = meshes.reference_length(g.kind, **g.size)
        reduction = (SAFETY * target / est) ** (1.0 / beta) if est > 0 else 1.0
        most = CELL_SHARE * meshes.max_cells() / (1 if halved is None else 4)
        result.size_map = size_map(sim.mesh, eta2, q, min(reduction, 1.0),
                                   (SIZES[0] * length, SIZES[1] * length), most)
        predicted = round(result.size_map.cells)
    return result
