"""Mixed displacement–pressure (Taylor–Hood) formulation for nearly incompressible solids.

With the bulk modulus K = E / (3(1 − 2ν)) and the shear modulus G = E / (2(1 + ν)), the
stress is split as σ = 2G dev ε(u) − p I with the pressure p = −K tr ε(u). The discrete
problem is: find u ∈ [P_k]², p ∈ P_{k−1} (k ≥ 2) such that for all (v, q)

    ∫ [2G dev ε(u) : dev ε(v) − p tr ε(v)] 2πr dx = ∫ t · v 2πr ds,
    ∫ [− q tr ε(u) − q p / K] 2πr dx = 0.

K > 0 for every ν in (−1, 0.5), and the pressure block −1/K vanishes smoothly as ν → 0.5,
so the formulation stays uniformly stable (inf–sup stable Taylor–Hood pair) where pure
displacement elements lock. The matrix is symmetric indefinite; the direct LU solver
handles it. Only elastic materials are supported here: the viscoelastic history
recursion is written for the displacement formulation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from ..scene import Scene
from .problem import Simulation
from .solvers import LinearSolver

__all__ = ["MixedSimulation"]


class MixedSimulation(Simulation):
    """A :class:`~dolfinx_cell.discrete.problem.Simulation` with Taylor–Hood u–p elements.

    ``scene.discretization.degree`` is the displacement degree k (≥ 2); the pressure has
    degree k − 1. ``self.u`` is kept equal to the displacement part after each solve, so
    point values, strains and output work as for the displacement formulation.
    """

    formulation = "mixed"

    def __init__(self, scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, body: Any = None):
        if scene.discretization.formulation != "mixed":
            raise ValueError(
                "MixedSimulation needs formulation='mixed', got "
                f"formulation={scene.discretization.formulation!r}"
            )
        if not scene.material.is_elastic:
            raise ValueError(
                f"formulation='mixed' supports elastic materials only, got material "
                f"{scene.material.name!r} (use formulation='displacement')"
            )
        super().__init__(scene, comm, body)

    def _build_bcs(self) -> None:
        self.bcs = []  # built on the mixed space in _build_forms

    def _build_forms(self) -> None:
        sc, kin, msh = self.scene, self.kin, self.mesh
        k = sc.discretization.degree
        self.W = compat.create_mixed_space(msh, k, k - 1)
        self.w = fem.Function(self.W, name="u_p")
        V0, self._u_dofs = self.W.sub(0).collapse()
        self._u_part = fem.Function(V0)
        fdim = msh.topology.dim - 1
        for c in sc.constraints:
            sub = self.W.sub(0).sub(c.component)
            dofs = fem.locate_dofs_topological(sub, fdim, self._facets(c.boundary))
            self.bcs.append(fem.dirichletbc(PETSc.ScalarType(0), dofs, sub))
        u, p = ufl.split(ufl.TrialFunction(self.W))
        v, q = ufl.split(ufl.TestFunction(self.W))
        E, nu = self.history.E_eff, self.history.nu
        self._G = E / (2.0 * (1.0 + nu))
        self._K = E / (3.0 * (1.0 - 2.0 * nu))
        w = kin.weight()
        eu, ev = kin.strain(u), kin.strain(v)
        a = (2.0 * self._G * ufl.inner(_dev(eu), _dev(ev)) - p * ufl.tr(ev)
             - q * ufl.tr(eu) - q * p / self._K) * w * self.dx
        L = self._load_form(v, w) + ufl.inner(ufl.as_vector([0.0, 0.0]), v) * w * self.dx
        self.solver = LinearSolver(a, L, self.bcs, self.w, self.counters,
                                   prefix=f"{sc.name}_mixed_")

    def state_arrays(self) -> list[np.ndarray]:
        """The state also holds the mixed (u, p) unknown."""
        return [*super().state_arrays(), self.w.x.array]

    def _sync(self) -> None:
        """Copy the displacement part of (u, p) into ``self.u``."""
        self._u_part.x.array[:] = self.w.x.array[self._u_dofs]
        self.u.interpolate(self._u_part)
        self.u.x.scatter_forward()

    def solve_static(self) -> None:
        super().solve_static()
        self._sync()

    def _solve_step(self, t_new: float, dt: float) -> None:
        super()._solve_step(t_new, dt)
        self._sync()

    def num_dofs(self) -> int:
        """Global number of dofs of the mixed space (displacement and pressure)."""
        im = self.W.dofmap.index_map
        return int(im.size_global * self.W.dofmap.index_map_bs)

    def stress(self) -> Any:
        """σ = 2G dev ε(u) − p I (UFL 3x3 tensor)."""
        u, p = ufl.split(self.w)
        return 2.0 * self._G * _dev(self.kin.strain(u)) - p * ufl.Identity(3)


def _dev(e: Any) -> Any:
    return e - ufl.tr(e) / 3.0 * ufl.Identity(3)



