"""Observables of a spherical cell: axis strains and the von Mises stress of the spring part.

Strains
-------
The *strain along the laser axis* is the change of the cell's length along the z axis
divided by its original length, 2 u_z(pole) / 2R = u_z(0, R) / R; the strain
*perpendicular* to it is u_r(R, 0) / R (equator). Both are read from the displacement
dofs that sit exactly on the pole and equator vertices of the mesh (no point location,
which is fragile on curved boundary cells) and summed over ranks, so every rank returns
the same numbers.

The spring part of a three-parameter fluid
------------------------------------------
The thesis computes its Fig. 4.9 von Mises stress "using the spring element in the
three-parameter viscoelastic fluid model". The 3pF (thesis eq. 57) is a dashpot η1 in
series with a Kelvin–Voigt element (spring k ∥ dashpot η2); its only spring is k, whose
stress is s = D(k, ν) ε_KV, with ε_KV the strain of the Kelvin–Voigt element.
The package integrates the 3pF in its exact parallel form
(:func:`~dolfinx_cell.constitutive.materials.fluid3`): σ = η∞ ε̇ + h, with η∞ = η1η2/(η1+η2) and one
Maxwell branch h (µ_M, τ_M). Eliminating the series strains
(σ = η1 ε̇_1 = s + η2 ε̇_KV, ε̇ = ε̇_1 + ε̇_KV) gives, derived here,

    σ = η1/(η1+η2) · s + η∞ ε̇,   so   s = (1 + η2/η1) · h,

and one checks that h = η1/(η1+η2) · s obeys the Maxwell law ḣ + h/τ_M = µ_M ε̇. So the
spring stress is the Maxwell-branch stress scaled pointwise by 1 + η2/η1. (With
time-dependent η1 the parallel and series forms are no longer the same model; the scaling
then uses the current η1, which is how the spring of the parallel form is defined.)
The material records this as ``spring_ratio = (η2, η1)``
(:func:`~dolfinx_cell.constitutive.materials.fluid3`), and :meth:`Simulation.spring_stress` applies
it. For a material without a ``spring_ratio``, the "spring part" is the stress stored in
springs, σ∞ + Σ_j h_j (:meth:`Simulation.stress`), which for an elastic solid is the
stress.

The maximum is taken over the quadrature points of the owned cells of every rank and
reported with its polar position (ρ = |x|/R, θ = angle from the laser axis z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from .. import compat
from ..constitutive.kinematics import von_mises

__all__ = ["AxisStrains", "SpringVonMises", "VonMisesMax"]


class AxisStrains:
    """Strain along (z) and perpendicular to (r) the laser axis of a sphere of radius R.

    Args:
        sim: a :class:`~dolfinx_cell.discrete.problem.Simulation` on a quarter or half disk.
        radius: the undeformed radius R.
    """

    def __init__(self, sim: Any, radius: float):
        self.sim, self.radius = sim, float(radius)
        V = sim.V
        bs = V.dofmap.index_map_bs
        n_owned = V.dofmap.index_map.size_local
        x = V.tabulate_dof_coordinates()[:n_owned, :2]
        tol = 1e-8 * self.radius
        self._dofs = []
        for point, comp in (((0.0, self.radius), 1), ((self.radius, 0.0), 0)):
            hit = np.flatnonzero(np.hypot(x[:, 0] - point[0], x[:, 1] - point[1]) < tol)
            self._dofs.append([int(bs * i + comp) for i in hit[:1]])
        found = sim.comm.allreduce(np.array([len(d) for d in self._dofs]), op=MPI.SUM)
        if not np.all(found == 1):
            raise ValueError(f"the pole and equator points must be mesh nodes, found {found}")

    def __call__(self, u: Any = None) -> tuple[float, float]:
        """(strain along the axis, strain perpendicular), identical on every rank, of the
        displacement (or of the Function ``u`` of the same space)."""
        arr = (self.sim.u if u is None else u).x.array
        local = np.array([sum(arr[d] for d in dofs) if dofs else 0.0 for dofs in self._dofs])
        total = self.sim.comm.allreduce(local, op=MPI.SUM)
        return float(total[0] / self.radius), float(total[1] / self.radius)


@dataclass(frozen=True)
class VonMisesMax:
    """The maximum of a von Mises field and where it lies."""

    value: float  # maximum von Mises stress
    rho: float  # polar radius of its quadrature point over the cell radius
    theta: float  # angle from the laser axis z, radians in [0, π/2] for a quarter disk
    r: float  # its r coordinate
    z: float  # its z coordinate


class SpringVonMises:
    """Von Mises stress of the spring part at the quadrature points, and its maximum.

    The expression is compiled once; calling :meth:`values` after each step re-evaluates it.

    Args:
        sim: the simulation.
        radius: the cell radius (for ρ).
    """

    def __init__(self, sim: Any, radius: float):
        self.sim, self.radius = sim, float(radius)
        self.expr = von_mises(sim.spring_stress())
        self._eval = sim.rule.compile(self.expr)
        xs = sim.rule.evaluate(ufl.SpatialCoordinate(sim.mesh))[:, :2]
        n_owned = sim.mesh.topology.index_map(sim.mesh.topology.dim).size_local
        self._npts = len(xs) // compat.num_cells_with_ghosts(sim.mesh)
        self._n_owned_pts = n_owned * self._npts
        self.coords = xs[: self._n_owned_pts]
        self._dg0: Any = None

    def values(self) -> np.ndarray:
        """Values at the quadrature points of the owned cells (local to this rank)."""
        self.sim.ctx.update(self.sim.t)
        return self._eval().reshape(-1)[: self._n_owned_pts]

    def maximum(self) -> VonMisesMax:
        """The global maximum with its position, identical on every rank.

        Ties (equal values to the last bit) go to the smallest ρ, then the smallest θ.
        """
        vals = self.values()
        if len(vals):
            i = int(np.argmax(vals))
            r, z = self.coords[i]
            cand = (float(vals[i]), float(r), float(z))
        else:
            cand = (-math.inf, 0.0, 0.0)
        allc = self.sim.comm.allgather(cand)
        best = max(allc, key=lambda c: (c[0], -math.hypot(c[1], c[2]), -math.atan2(c[1], c[2])))
        v, r, z = best
        return VonMisesMax(v, math.hypot(r, z) / self.radius, math.atan2(r, z), r, z)

    def cell_average(self) -> Any:
        """A DG0 Function holding the mean over each cell's quadrature points (for XDMF)."""
        if self._dg0 is None:
            V0 = compat.create_scalar_space(self.sim.mesh, "DG", 0)
            self._dg0 = fem.Function(V0, name="von_mises_spring")
            ncells = compat.num_cells_with_ghosts(self.sim.mesh)
            self._dg0_dofs = np.array([V0.dofmap.cell_dofs(c)[0] for c in range(ncells)])
        self.sim.ctx.update(self.sim.t)
        vals = self._eval().reshape(-1, self._npts).mean(axis=1)
        self._dg0.x.array[self._dg0_dofs] = vals
        return self._dg0
