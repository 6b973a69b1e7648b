"""The finite-strain (total-Lagrangian) balance, solved by Newton's method in every step.

With the kinematics of :class:`~dolfinx_cell.constitutive.kinematics.AxisymmetricFiniteStrain`, a
step
from t_n to t_{n+1} solves for u^{n+1}

    ∫ S^{n+1} : δE(u^{n+1}; v) 2πR dX = ∫ t^{n+1}(X) (J F⁻ᵀ N) · v 2πR dS,

with the second Piola–Kirchhoff stress of the generalized-Maxwell law

    S^{n+1} = (E∞ + Σ_j g_j E_j) S₁(C^{n+1}) + Σ_j e^{−x_j} H_j^n − (Σ_j g_j E_j) S₁(Cⁿ) + S_v,

the finite-strain form of the Kaliske–Rothert recursion (H_j PK2 4-vectors in the
quadrature space, updated by :meth:`~dolfinx_cell.constitutive.history.MaxwellHistory.update` with
S₁ in place of D(1, ν) ε). It is explicit in u^{n+1}, so no local Newton is needed. The
parallel dashpot is objective: the Newtonian spatial stress σ_v = η∞ D(1, ν) d of the
rate of deformation d = sym(Ḟ F⁻¹), pulled back, S_v = J F⁻¹ σ_v F⁻ᵀ, with Ḟ from the
history's (BDF2 or backward-difference) rate formula; its dissipation σ_v : d ≥ 0, and it
tends to today's dashpot as u → 0. Surface loads follow the surface (Nanson's J F⁻ᵀ N).
The Jacobian is ``ufl.derivative`` of the residual; no tangent is written by hand.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from mpi4py import MPI

from ..constitutive.kinematics import elastic_stress
from ..errors import SolverError
from .problem import Simulation
from .solvers import NewtonSolver

__all__ = ["NonlinearSimulation"]


class NonlinearSimulation(Simulation):
    """A :class:`~dolfinx_cell.discrete.problem.Simulation` whose balance is nonlinear in u (finite
    strain): each step is a Newton solve (see the module docstring)."""

    def __init__(self, scene: Any, comm: MPI.Comm = MPI.COMM_WORLD, body: Any = None):
        if scene.discretization.kinematics == "small-strain":
            raise ValueError("NonlinearSimulation solves nonlinear kinematics; the scene has "
                             "kinematics='small-strain' (use make_simulation)")
        super().__init__(scene, comm, body)

    def _viscous_stress(self) -> Any:
        """S_v = J F⁻¹ [η∞ D(1, ν) sym(Ḟ F⁻¹)] F⁻ᵀ, Ḟ = a (F − Fⁿ) + c (Fⁿ⁻¹ − Fⁿ)
        [+ c₂ (Fⁿ⁻² − Fⁿ) on adaptive grids]."""
        h, kin = self.history, self.kin
        F = kin.deformation_gradient(self.u)
        Fn = kin.deformation_gradient(self.u_old)
        Fo = kin.deformation_gradient(self.u_older)
        Fdot = h.rate_a * (F - Fn) + h.rate_c * (Fo - Fn)
        if self.u_oldest is not None:
            Fdot = Fdot + h.rate_c2 * (kin.deformation_gradient(self.u_oldest) - Fn)
        Finv = ufl.inv(F)
        L = Fdot * Finv
        d = 0.5 * (L + L.T)
        sigma = elastic_stress(d, h.eta_coef.coef, h.nu)
        return ufl.det(F) * Finv * sigma * Finv.T

    def _build_forms(self) -> None:
        sc, h = self.scene, self.history
        kin: Any = self.kin  # a nonlinear kinematics: it also has nanson()
        nu = h.nu
        u, v, du = self.u, ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        w = kin.weight()
        S = kin.stress(u, h.E_spring_coef.coef, nu)
        if h.h_pred is not None:  # Maxwell branches: the known part of their stress
            S = S + kin.to_tensor(h.h_pred.function) - kin.stress(self.u_old,
                                                                  h.E_branch_coef.coef, nu)
        if sc.material.has_dashpot:
            S = S + self._viscous_stress()
        R = ufl.inner(S, kin.variation(u, v)) * w * self.dx
        # follower loads: the current normal and area
        R = R - self._load_form(v, w, normal=lambda n: kin.nanson(u, n))
        self._loads_before = [0.0] * len(sc.loads)  # the load factors of the last solve
        self.step_residual = R  # the step's residual R(u^{n+1}; past states, coefficients)
        J = ufl.derivative(R, u, du)
        self._det_f = self.rule.compile(ufl.det(kin.deformation_gradient(u)))
        self.solver = NewtonSolver(R, J, u, self.bcs, self.counters, prefix=f"{sc.name}_",
                                   admissible=self.admissible)

    def state_attributes(self) -> tuple[str, ...]:
        """The state also holds the load factors of the last solve (continuation)."""
        return (*super().state_attributes(), "_loads_before")

    def admissible(self) -> bool:
        """Whether det F > 0 at every quadrature point of every rank (no inverted cell)."""
        local = float(np.min(self._det_f(), initial=np.inf))
        return bool(self.comm.allreduce(local, op=MPI.MIN) > 0.0)

    def _extrapolate(self) -> None:
        """Start Newton from the linear extrapolation of the last two states,
        u^n + (Δt/Δt_prev)(u^n − u^{n−1}), inside a smooth stretch of the history (not after
        a jump or a restart): about one Newton iteration fewer per step."""
        a, old, older = self.step_arguments, self.u_old, self.u_older
        if old is None or older is None or a.get("restart", True) or not a.get("dt_prev"):
            return
        ratio = a["dt"] / a["dt_prev"]
        self.u.x.array[:] += ratio * (old.x.array - older.x.array)
        if not self.admissible():  # an extrapolation through an inversion: start from u^n
            self.u.x.array[:] = old.x.array

    def _newton(self) -> None:
        """Newton from the current u; a converged state that inverts an element (det F ≤ 0
        at a quadrature point) is a failure, never accepted."""
        self.solver.solve()
        if not self.admissible():
            raise SolverError("the step would invert an element (det F <= 0 at a "
                              "quadrature point)")

    def _solve_step(self, t_new: float, dt: float) -> None:
        """Newton; if it fails, the same step with its load change split into 2, 4, …, 64
        increments (the step's equations depend on the final load only, so this is a
        continuation of the solver, not another time discretization)."""
        u0 = self.u.x.array.copy()
        target = [float(c.value) for c, _ in self._load_constants]
        self._extrapolate()
        try:
            self._newton()
            self._loads_before = target
            return
        except SolverError as exc:
            first = exc
        start = self._loads_before
        for k in range(1, 7):
            n = 2**k
            self.u.x.array[:] = u0
            try:
                for i in range(1, n + 1):
                    for (c, _), a, b in zip(self._load_constants, start, target):
                        c.value = a + (b - a) * i / n
                    self._newton()
            except SolverError:
                continue
            self._loads_before = target
            return
        for (c, _), b in zip(self._load_constants, target):
            c.value = b
        self.u.x.array[:] = u0
        raise SolverError(f"Newton failed at t={t_new:.6g} even with the load change split "
                          f"into 64 increments: {first}")
