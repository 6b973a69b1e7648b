"""Newmark time stepping (β = 1/4, γ = 1/2) for scenes with a density.

The balance with inertia, M ü^{n+1} + F_int(u^{n+1}) = f^{n+1}, uses the average
acceleration rule

    u^{n+1} = u^n + Δt v^n + Δt²/4 (a^n + a^{n+1}),   v^{n+1} = v^n + Δt/2 (a^n + a^{n+1}),

so a^{n+1} = c (u^{n+1} − u^n) − (4/Δt) v^n − a^n with c = 4/Δt², and each step solves

    (K_eff + c M) u^{n+1} = f^{n+1} − (known viscoelastic stress) + M (c u^n + (4/Δt) v^n + a^n).

The viscoelastic part is exactly that of the quasistatic :class:`Simulation`. The mass
matrix M = ∫ ρ u·v 2πr dx is assembled once (with zero rows and columns at the
constrained dofs) and added to the step matrix, which is re-factorized only when Δt or a
parameter changes. With inertia the body cannot move in zero time, so a zero-length step
at a load jump only switches the load (the jump acts from the next step). The body starts
at rest: u = v = a = 0.

:func:`~dolfinx_cell.discrete.factory.make_simulation` builds this class for a scene whose density
is positive.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

from .. import compat
from .problem import Simulation

__all__ = ["NewmarkSimulation"]


class NewmarkSimulation(Simulation):
    """A :class:`Simulation` with inertia, integrated by the Newmark average-acceleration rule."""

    supports_inertia = True
    beta = 0.25  # Newmark β
    gamma = 0.5  # Newmark γ

    def _build_forms(self) -> None:
        super()._build_forms()
        if not self.scene.density > 0:
            raise ValueError(f"NewmarkSimulation needs density > 0, got {self.scene.density}")
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        rho = fem.Constant(self.mesh, PETSc.ScalarType(self.scene.density))
        m_form = fem.form(rho * ufl.inner(u, v) * self.kin.weight() * self.dx)
        M = fem_petsc.create_matrix(m_form)
        fem_petsc.assemble_matrix(M, m_form, bcs=self.bcs, diagonal=0.0)
        M.assemble()
        self.counters.mass_assemblies += 1
        self.mass = M
        self.u_n = fem.Function(self.V, name="u_n")
        self.v_n = fem.Function(self.V, name="velocity")
        self.a_n = fem.Function(self.V, name="acceleration")
        self._known = fem.Function(self.V, name="newmark_known")
        self._tmp = M.createVecLeft()
        self.solver.add_mass(M, self._add_inertia)

    def state_arrays(self) -> list[np.ndarray]:
        """The state also holds the Newmark displacement, velocity and acceleration."""
        return [*super().state_arrays(), self.u_n.x.array, self.v_n.x.array, self.a_n.x.array]

    def _add_inertia(self, b: Any) -> None:
        """b += M (c u^n + (4/Δt) v^n + a^n), the inertia of the known state."""
        self.mass.mult(compat.petsc_vec(self._known), self._tmp)
        b.axpy(1.0, self._tmp)

    def step(self, t_new: float, after_jump: bool = False) -> None:
        """Advance to ``t_new``; a zero-length step only switches the load."""
        dt = t_new - self.t
        if dt == 0.0:
            if t_new < self.t:
                raise ValueError(f"step: time must not decrease, from t={self.t} to t={t_new}")
            self._set_loads(t_new, after_jump)
            self.counters.skipped_steps += 1
            self.t = t_new
            self._after_jump = after_jump
            return
        super().step(t_new, after_jump)

    def _solve_step(self, t_new: float, dt: float) -> None:
        c = 1.0 / (self.beta * dt * dt)
        self.solver.set_mass_shift(c)
        un, vn, an = self.u_n.x.array, self.v_n.x.array, self.a_n.x.array
        cv, ca = 1.0 / (self.beta * dt), 0.5 / self.beta - 1.0
        self._known.x.array[:] = c * un + cv * vn + ca * an
        self.solver.solve()
        a_new = c * (self.u.x.array - un) - cv * vn - ca * an
        self.v_n.x.array[:] = vn + dt * ((1.0 - self.gamma) * an + self.gamma * a_new)
        self.a_n.x.array[:] = a_new
        self.u_n.x.array[:] = self.u.x.array
