"""The quasistatic axisymmetric balance and its time loop.

One step from t_n to t_{n+1} = t_n + Δt solves, for the displacement u^{n+1},

    ∫ ε(v) : σ^{n+1} 2πr dx = ∫ t^{n+1} · v 2πr ds,

with the generalized-Maxwell stress (see :mod:`dolfinx_cell.constitutive.history`)

    σ^{n+1} = D(E_eff) ε^{n+1} + Σ_j e^{-Δt/τ_j} h_j^n − D(E_rate) ε^n,
    E_eff  = µ∞ + Σ_j g_j µ_j + η∞/Δt,     E_rate = Σ_j g_j µ_j + η∞/Δt,

as written for a one-step dashpot rate; after the first step the dashpot uses a
second-order (BDF2) rate, which changes only its coefficients and adds u^{n−1} to the
known part (see :mod:`dolfinx_cell.constitutive.history`).

The step matrix depends only on E_eff, so it is assembled and factorized again only
when Δt or a parameter changes. A loop is a plain ``step()`` / ``run()`` pair: update
loads and parameters, solve, update the history, record.
"""

from __future__ import annotations

import copy
import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat, meshes
from ..constitutive.fields import FieldContext, TimeFunction
from ..constitutive.history import MaxwellHistory
from ..constitutive.kinematics import Kinematics, elastic_stress, make_kinematics
from ..constitutive.spaces import QuadratureRule
from ..scene import Scene
from .queries import Queries
from .solvers import Counters, LinearSolver

__all__ = ["Simulation"]

_EPS = float(np.finfo(float).eps)


class Simulation(Queries):
    """Builds the discrete problem of a :class:`~dolfinx_cell.scene.Scene` and marches it.

    This class solves quasistatic scenes without contact in the displacement formulation;
    :func:`~dolfinx_cell.discrete.factory.make_simulation` picks it or one of its subclasses
    from what the scene contains: ``NewmarkSimulation`` (inertia), ``MixedSimulation``
    (mixed u–p), ``NonlinearSimulation`` (finite strain), ``UpdatedMeshSimulation`` (the
    updated mesh), ``ContactSimulation`` and ``PenaltySimulation`` (contact by multipliers
    or penalty), ``FiniteContactSimulation`` and ``FinitePenaltySimulation`` (both at
    finite strain) and ``UpdatedContactSimulation`` (contact on the updated mesh).

    Args:
        scene: the experiment description (validated here, before any mesh is built).
        comm: MPI communicator.
        body: a prebuilt :class:`~dolfinx_cell.meshes.TaggedMesh` to reuse (else built from
            the scene).
    """

    #: the step's solver: a LinearSolver, or a NewtonSolver for nonlinear kinematics
    solver: Any
    #: Subclasses that enforce contact (:mod:`dolfinx_cell.discrete.contact`) set this to True.
    accepts_obstacles = False
    #: Subclasses that integrate inertia (:mod:`dolfinx_cell.discrete.dynamics`) set this to True.
    supports_inertia = False

    formulation = "displacement"  # the Discretization.formulation this class solves
    #: what an adaptive march did (:class:`~dolfinx_cell.discrete.stepping.StepStats`; None: no
    #: march)
    stepping: Any = None

    def __init__(self, scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, body: Any = None):
        if scene.discretization.formulation != self.formulation:
            raise ValueError(
                f"formulation={scene.discretization.formulation!r} is not solved by "
                f"{type(self).__name__}; build the simulation with make_simulation(scene)"
            )
        if scene.obstacles and not self.accepts_obstacles:
            raise ValueError(f"scene {scene.name!r}: contact is not solved by "
                             f"{type(self).__name__}; use make_simulation(scene)")
        if scene.density > 0 and not self.supports_inertia:
            raise ValueError(f"scene {scene.name!r}: inertia is not solved by "
                             f"{type(self).__name__}; use make_simulation(scene)")
        self.scene = scene
        self.comm = comm
        self.counters = Counters()
        t0 = _time.perf_counter()
        g = scene.geometry
        self.body = body if body is not None else meshes.build(g.kind, comm, g.mesh, **g.size)
        self.timings: dict[str, float] = {"mesh": _time.perf_counter() - t0}
        self.mesh = self.body.mesh
        self._tree: Any = None  # bounding-box tree for point_values, built on first use
        self._build()

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        sc, msh = self.scene, self.mesh
        disc = sc.discretization
        self.kin: Kinematics = make_kinematics(disc.kinematics, msh)
        # the same kinematics for output fields evaluated at nodes (finite on the axis)
        self.kin_output: Kinematics = make_kinematics(disc.kinematics, msh, axis_limit=True)
        self.rule = QuadratureRule(msh, disc.qdeg)
        self.dx = self.rule.measure()
        self.ds = ufl.Measure("ds", domain=msh, subdomain_data=self.body.facet_tags,
                              metadata={"quadrature_degree": disc.load_qdeg})
        self.V = compat.create_vector_space(msh, "Lagrange", disc.degree)
        self.u = fem.Function(self.V, name="displacement")
        self.ctx = FieldContext(msh, self.body.cell_tags, self.body.regions)
        self.t = 0.0
        self.visited: list[float] = []  # the times run() visited so far
        #: callables hook(sim) run after each step's solve, before the history update (the
        #: state is then u^{n+1} with u^n, u^{n−1}, h^n and the step's coefficients)
        self.solve_hooks: list[Callable[[Any], None]] = []
        #: the arguments of the last step's history.prepare (t_old, t_new, dt, restart, …)
        self.step_arguments: dict[str, Any] = {}
        self._after_jump = False
        grid = sc.time
        self.history = MaxwellHistory(sc.material, self.rule, self.ctx, self.kin,
                                      fixed_leading=grid is not None and grid.mode != "fixed")
        h = self.history
        self.u_old = fem.Function(self.V, name="u_old") if h.needs_previous else None
        self.u_older = fem.Function(self.V, name="u_older") if h.needs_older else None
        self.u_oldest = fem.Function(self.V, name="u_oldest") if h.needs_oldest else None
        self._dt_prev: float | None = None  # length of the last step solved (BDF2 dashpot)
        self._dt_prev2: float | None = None  # and of the one before it, since the last restart
        self._lengths: list[float] = []  # distinct step lengths taken (round-off snapping)
        self._has_dashpot = sc.material.has_dashpot  # evaluated once, not per step
        self._has_history = int(sc.material.has_history)
        # array pairs copied after each step, oldest first (views of the Functions' arrays)
        chain = [f for f in (self.u_oldest, self.u_older, self.u_old, self.u) if f is not None]
        self._shifts = [(d.x.array, s.x.array) for d, s in zip(chain[:-1], chain[1:])]
        self._build_bcs()
        self._build_forms()

    def _facets(self, name: str) -> np.ndarray:
        tags = self.body.facets
        if name not in tags:
            raise ValueError(f"unknown boundary {name!r}; the mesh has {sorted(tags)}")
        return self.body.facet_tags.find(tags[name])

    def _build_bcs(self) -> None:
        fdim = self.mesh.topology.dim - 1
        self.bcs = []
        for c in self.scene.constraints:
            facets = self._facets(c.boundary)
            dofs = fem.locate_dofs_topological(self.V.sub(c.component), fdim, facets)
            self.bcs.append(fem.dirichletbc(PETSc.ScalarType(0), dofs, self.V.sub(c.component)))

    def _build_forms(self) -> None:
        sc, kin = self.scene, self.kin
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        w = kin.weight()
        nu = self.history.nu
        eps_v = kin.strain(v)
        a = ufl.inner(elastic_stress(kin.strain(u), self.history.E_eff, nu), eps_v) * w * self.dx
        L = self._load_form(v, w)
        if self.history.has_rhs:
            known = self.history.rhs_stress(self.u_old, self.u_older, self.u_oldest)
            L = L - ufl.inner(known, eps_v) * w * self.dx
        if isinstance(L, int) or L.empty():  # no load (or loads that vanish identically)
            L = ufl.inner(fem.Constant(self.mesh, PETSc.ScalarType((0.0, 0.0))), v) * w * self.dx
        #: the step's bilinear and linear forms (UFL): a(u^{n+1}, v) = L(v)
        self.step_forms = (a, L)
        self.step_residual = ufl.action(a, self.u) - L  # R(u^{n+1}) of the step
        self.solver = LinearSolver(a, L, self.bcs, self.u, self.counters, prefix=f"{sc.name}_")
        self._cache_factorizations()

    def _cache_factorizations(self) -> None:
        """On adaptive and frozen grids a constant law keeps the factorizations of the step
        lengths it met (``LinearSolver.cache_size`` of them), reused when a length recurs."""
        grid = self.scene.time
        if grid is not None and grid.mode != "fixed" and not self.history.time_dependent:
            self.solver.enable_cache()

    def _load_form(self, v: Any, w: Any, normal: Any = None, dead: Any = None) -> Any:
        """Σ_loads c_k(t) ∫ t_k(x, n) · v w ds (0 without loads), with one Constant c_k per
        load registered in ``_load_constants``; ``normal(n)`` replaces the facet normal n
        of a follower load (its J F⁻ᵀ N on a reference mesh), ``dead(n)`` that of a dead
        load (its reference normal and area on a moving mesh)."""
        x, n0 = ufl.SpatialCoordinate(self.mesh), ufl.FacetNormal(self.mesh)
        self._load_constants: list[tuple[Any, TimeFunction]] = []
        L: Any = 0
        for load in self.scene.loads:
            c = fem.Constant(self.mesh, PETSc.ScalarType(0.0))
            self._load_constants.append((c, load.history))
            change = normal if load.follower else dead
            n = n0 if change is None else change(n0)
            amplitude = fem.Constant(self.mesh, PETSc.ScalarType(load.amplitude()))
            tr = load.traction(x, n, amplitude)
            for b in load.boundaries:
                self._facets(b)  # validates the name
                L = L + c * ufl.inner(tr, v) * w * self.ds(self.body.facets[b])
        return L

    # ------------------------------------------------------------------ stepping
    def _set_loads(self, t: float, after_jump: bool) -> None:
        for c, h in self._load_constants:
            c.value = h(t) if after_jump or t not in h.jumps else h.left(t)

    def histories(self) -> list[TimeFunction]:
        """Every time history of the scene (loads and parameters)."""
        walls = [h for ob in self.scene.obstacles for h in ob.histories()]
        return [ld.history for ld in self.scene.loads] + self.history.histories() + walls

    def solve_static(self) -> None:
        """One solve at t = 0 with the loads' values after any jump at 0 (elastic scenes)."""
        self._set_loads(0.0, True)
        self.history.prepare(0.0, 0.0, 0.0)
        if self.history.matrix_changed:
            self.solver.mark_matrix_changed()
        self.solver.solve()

    def step(self, t_new: float, after_jump: bool = False) -> None:
        """Advance from the current time to ``t_new`` (Δt = 0 allowed at a load jump).

        A step whose length differs from one already taken by round-off only (grid times
        i·Δt do not have exactly equal differences in floating point) reuses that length,
        so that a constant law keeps its coefficients and its factorization.
        """
        dt = t_new - self.t
        if dt < 0:
            raise ValueError(f"step: time must not decrease, from t={self.t} to t={t_new}")
        dt_prev = self._dt_prev
        if dt > 0.0:
            dt = self._known_length(dt, 8.0 * _EPS * max(abs(t_new), abs(self.t)))
        self._set_loads(t_new, after_jump)
        if dt == 0.0 and self._has_dashpot:
            # A dashpot is rigid for an instant: the deformation cannot change.
            self.counters.skipped_steps += 1
        else:
            # With a parallel dashpot the strain rate is continuous except at load jumps,
            # so the dashpot's BDF2 rate restarts only after a jump step. The first step
            # starts from rest when every load is zero there: the past is then ε = 0.
            dt_prev2 = self._dt_prev2
            if dt_prev is None and not self._after_jump and self._starts_at_rest():
                dt_prev = dt_prev2 = dt
            restart = dt_prev is None or self._after_jump or dt == 0.0
            self.step_arguments = dict(t_old=self.t, t_new=t_new, dt=dt, restart=restart,
                                       dt_prev=dt_prev, dt_prev2=dt_prev2)
            self.history.prepare(**self.step_arguments)
            self._select_matrix()
            self._solve_step(t_new, dt)
            for hook in self.solve_hooks:
                hook(self)
            self.history.update(self.u, self.u_old)
            self.counters.history_updates += self._has_history
            for dst, src in self._shifts:  # u^{n−2} ← u^{n−1} ← u^n ← u^{n+1}
                np.copyto(dst, src)
            self._dt_prev2 = None if restart else dt_prev
            self._dt_prev = dt if dt > 0.0 else None
        self.t = t_new
        self._after_jump = after_jump

    def _known_length(self, dt: float, tol: float) -> float:
        """``dt``, or a length taken before that differs from it by at most ``tol`` (the
        previous step's first; at most 64 distinct lengths are remembered)."""
        known = self._lengths
        if self._dt_prev is not None and abs(dt - self._dt_prev) <= tol:
            return self._dt_prev
        for length in known:
            if abs(dt - length) <= tol:
                return length
        known.insert(0, dt)
        del known[64:]
        return dt

    def _select_matrix(self) -> None:
        """Point the solver at the step matrix of the prepared step: a cached factorization
        of the same step length, or a fresh assembly when the coefficients changed."""
        solver, key = self.solver, self.history.matrix_key
        if getattr(solver, "caching", False) and key is not None:
            solver.select(key)
        elif self.history.matrix_changed:
            solver.mark_matrix_changed()

    def _starts_at_rest(self) -> bool:
        """Whether the loads vanish just before the current time (a body at rest)."""
        return all(h.left(self.t) == 0.0 for _, h in self._load_constants)

    def _solve_step(self, t_new: float, dt: float) -> None:
        """Solve the step's balance into ``self.u`` (contact solvers override this)."""
        self.solver.solve()

    def run(self, callback: Callable[[Any], None] | None = None) -> list[float]:
        """March the scene's time grid; call ``callback(self)`` after the start and each step.

        Progress, output and observers belong to :func:`dolfinx_cell.runner.run`.

        Returns:
            The times visited, the initial one included.
        """
        def observe() -> None:
            if callback is not None:
                self.ctx.update(self.t)  # parameter fields at the state's own time
                callback(self)

        if self.scene.time is None:
            self.solve_static()
            observe()
            return [0.0]
        if self.scene.time.adaptive:
            from .stepping import march  # the controller is only loaded when it is used

            return march(self, observe)
        instants = self.scene.time.instants(self.histories())
        self.visited = [instants[0][0]]
        self.t = instants[0][0]
        observe()
        for t, jump in instants[1:]:
            self.step(t, jump)
            self.visited.append(t)
            observe()
        return self.visited

    def time_stepping(self) -> dict[str, Any]:
        """How time was discretized: the grid's mode, the steps taken and their shortest
        and longest lengths (zero-length jump steps excluded), and for an adaptive grid
        the controller's statistics (:class:`~dolfinx_cell.discrete.stepping.StepStats`)."""
        grid = self.scene.time
        if grid is None:
            return {"mode": "static"}
        steps = [b - a for a, b in zip(self.visited[:-1], self.visited[1:]) if b > a]
        out: dict[str, Any] = {"mode": grid.mode, "dt": grid.dt, "steps": len(steps),
                               "dt_smallest": min(steps, default=None),
                               "dt_largest": max(steps, default=None)}
        if self.stepping is not None:
            out.update(self.stepping.as_dict())
        return out

    # ------------------------------------------------------------------ state
    def state_attributes(self) -> tuple[str, ...]:
        """Attributes that, with :meth:`state_arrays`, make the state of a run (subclasses
        with more state extend both)."""
        return ("t", "_dt_prev", "_dt_prev2", "_after_jump")

    def state_arrays(self) -> list[np.ndarray]:
        """The arrays (restored in place) of the state: displacements and their past."""
        fs = (self.u, self.u_old, self.u_older, self.u_oldest)
        return [f.x.array for f in fs if f is not None]

    def snapshot(self) -> dict[str, Any]:
        """A copy of the state after the last step (see :meth:`restore`)."""
        return {"arrays": [a.copy() for a in self.state_arrays()],
                "history": self.history.state(),
                "attributes": {k: copy.deepcopy(getattr(self, k))
                               for k in self.state_attributes()}}

    def restore(self, saved: dict[str, Any]) -> None:
        """Return to a :meth:`snapshot`: a rejected or trial step leaves no trace in the
        displacements, the internal variables, the step lengths or the loads."""
        for a, v in zip(self.state_arrays(), saved["arrays"]):
            np.copyto(a, v)
        self.history.restore(saved["history"])
        for k, v in saved["attributes"].items():
            setattr(self, k, copy.deepcopy(v))
        self._set_loads(self.t, self._after_jump)
