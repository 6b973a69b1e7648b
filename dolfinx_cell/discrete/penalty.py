"""Frictionless contact by a penalty term, solved with a semi-smooth Newton method.

:class:`PenaltySimulation` is the :class:`~dolfinx_cell.discrete.contact.ContactSimulation` of
``ContactSettings(method="penalty")``. The step residual adds the UFL term on
the potential contact boundary Γc

    R(u; v) = K u − f − ∫_Γc κ ⟨−g(x + u)⟩₊ (n · v) 2πr ds,

with the gap g = n · (x + u − p) in the current configuration. Newton's method uses the
exact (generalised) Jacobian K + ∫_Γc κ H(−g) (n · du)(n · v) 2πr ds; the residual is
piecewise linear, so Newton ends when the penetrating set stops changing (backtracking
on ‖R‖ guards against overshooting the contact set). The contact pressure is κ ⟨−g⟩₊
and a penetration of order p/κ remains; it is reported (nodal, and the mean one,
pressure / κ, since a curved facet can penetrate more between its nodes).

A body held only by contact has a singular K along the axis: when nothing penetrates,
Newton starts from the rigid axial translation that puts the nearest node 1e-6 L inside
the wall. This is an initial guess only; it adds no stiffness.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from .contact import ContactError, ContactSimulation
from .solvers import lu_ksp

__all__ = ["PenaltySimulation"]


class PenaltySimulation(ContactSimulation):
    """Contact by the penalty term (``scene.contact.method == "penalty"``)."""

    method = "penalty"

    def _build_method(self) -> None:
        """The penalty residual and its generalised Jacobian as compiled UFL forms."""
        self._free_axial = not any(con.component == 1 for con in self.scene.constraints)
        kappa = fem.Constant(self.mesh, PETSc.ScalarType(self.contact.penalty_stiffness))
        self._kappa = kappa
        x = ufl.SpatialCoordinate(self.mesh)
        u, v, du = self.u, ufl.TestFunction(self.V), ufl.TrialFunction(self.V)
        y = x + u
        w = self.kin.weight()
        F, J = 0, 0
        self._shift_c = [fem.Constant(self.mesh, PETSc.ScalarType(0.0))
                         for _ in self.obstacles]
        for ob, shift in zip(self.obstacles, self._shift_c):
            n = ufl.as_vector([float(ob.normal[0]), float(ob.normal[1])])
            g = ob.gap(y) - shift
            F = F - kappa * ufl.max_value(-g, 0.0) * ufl.dot(n, v) * w * self.ds_c
            J = J + kappa * ufl.conditional(ufl.lt(g, 0.0), 1.0, 0.0) \
                * ufl.dot(n, du) * ufl.dot(n, v) * w * self.ds_c
        self._Fc, self._Jc = fem.form(F), fem.form(J)
        self._Kc = fem_petsc.create_matrix(self._Jc)
        self._rc = fem_petsc.create_vector(self._Fc)

    def _move_walls(self, t: float) -> None:
        super()._move_walls(t)
        for c, s in zip(self._shift_c, self._shift):
            c.value = s

    def _solve_contact(self) -> None:
        """Semi-smooth Newton with backtracking on ‖R‖ (LU of K + K_c each iteration)."""
        c = self.contact
        g, _ = self.gaps()
        if self._free_axial and self._sum(int(np.count_nonzero(g < 0))) == 0:
            self._rigid_predictor(g)
        load = self._begin_step()
        x = compat.petsc_vec(self.u)
        du = self._f.duplicate()
        x_old = self._f.duplicate()
        res = self._penalty_residual().norm()
        scale = max(load, res, 1e-300)
        tol = c.rtol * scale
        # a stalled Newton is accepted only near equilibrium with the load itself: a
        # start dominated by a stiff penalty term must not make any state acceptable
        stall = 1e-6 * (load if load > 0 else scale)
        for it in range(1, c.max_iterations + 1):
            if res <= tol:
                self.last["iterations"] = it - 1
                return
            self.counters.newton_iterations += 1
            self._Kc.zeroEntries()
            fem_petsc.assemble_matrix(self._Kc, self._Jc, bcs=self.bcs, diagonal=0.0)
            self._Kc.assemble()
            J = self._solid_jacobian().copy()
            J.axpy(1.0, self._Kc, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
            ksp = lu_ksp(self.comm, J)
            R = self._penalty_residual()
            R.scale(-1.0)
            ksp.solve(R, du)
            reason = ksp.getConvergedReason()
            self.counters.factorizations += 1
            ksp.destroy()
            J.destroy()
            if reason <= 0 or not np.isfinite(du.norm()):
                raise ContactError(f"singular Newton system at iteration {it} "
                                   f"(residual {res:.3e})")
            # backtracking on ‖R‖: the semi-smooth step can overshoot the contact set
            x.copy(x_old)
            alpha = 1.0
            while True:
                x_old.copy(x)
                x.axpy(alpha, du)
                self.u.x.scatter_forward()
                new = self._penalty_residual().norm()
                if new < (1.0 - 1e-4 * alpha) * res or alpha < 1e-3:
                    break
                alpha *= 0.5
            step = alpha * du.norm()
            res = new
            if step <= 1e-13 * max(x.norm(), 1e-300) and res <= stall:
                # no progress possible beyond round-off
                self.last["iterations"] = it
                return
        raise ContactError(f"Newton did not converge in {c.max_iterations} iterations "
                           f"(residual {res:.3e}, tolerance {tol:.3e})")

    # ------------------------------------------------------------------ the balance
    # The solid part of the residual and its Jacobian: K u − f with the step matrix here
    # (linear kinematics); the finite-strain subclass assembles them at u in every call.
    def _begin_step(self) -> float:
        """Prepare the step's solid terms; returns the size of the load."""
        self._A, self._b = self._step_matrix(), self.solver.assemble_rhs()
        return float(self._b.norm())

    def _solid_residual(self) -> Any:
        """K u − f at the current u, into ``self._f``."""
        self._A.mult(compat.petsc_vec(self.u), self._f)
        self._f.axpy(-1.0, self._b)
        return self._f

    def _solid_jacobian(self) -> Any:
        """The solid part of the Jacobian at the current u (K)."""
        return self._A

    def _assemble_penalty(self) -> Any:
        """The penalty term's nodal forces at the current u, into ``self._rc``."""
        with self._rc.localForm() as loc:
            loc.set(0.0)
        fem_petsc.assemble_vector(self._rc, self._Fc)
        self._rc.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(self._rc, self.bcs)
        return self._rc

    def _penalty_residual(self) -> Any:
        """The whole residual, solid part plus penalty term (``self._f``)."""
        self._solid_residual().axpy(1.0, self._assemble_penalty())
        return self._f

    def _rigid_predictor(self, g: np.ndarray) -> None:
        """Translate axially so the nearest node sits 1e-6 L inside the wall."""
        gmin = self.comm.allreduce(float(np.min(g, initial=np.inf)), op=MPI.MIN)
        k = None
        for j, ob in enumerate(self.obstacles):
            gj = ob.gap(self._X + self._node_u()) - self._shift[j]
            if self.comm.allreduce(float(np.min(gj, initial=np.inf)), op=MPI.MIN) == gmin:
                k = j
                break
        if k is None:  # gmin is the minimum of these same gaps, so one wall attains it
            raise ContactError("no wall attains the smallest gap")
        nz = float(self.obstacles[k].normal[1])
        if abs(nz) < 1e-12:
            raise ContactError("the body is free along the axis and no wall can stop it")
        shift = -(gmin + 1e-6 * self.contact.length_scale) / nz
        self.u.x.array.reshape(-1, 2)[:, 1] += shift
        self.u.x.scatter_forward()

    def _finish_step(self) -> None:
        # nodal forces of the assembled penalty term (consistent with the balance);
        # between nodes a curved facet can penetrate more than its nodes, so the
        # reported penetration also includes the mean one, pressure / κ. Not on the
        # axis: there the weight 2πr vanishes, ∫φ_i 2πr ds is O(h²) (0 for a straight P2
        # edge) instead of O(h r), and λ_i over it is no mean of the pressure (it gave
        # 20× the nodal penetration at β = 1); the axis node's own gap still counts
        g, k = self.gaps()
        pen = float(np.max(np.maximum(-g, 0.0), initial=0.0))
        f = -self._assemble_penalty().getArray().reshape(-1, 2)[self._cn]
        self._obs = k
        self._lam = np.einsum("ij,ij->i", f, self._normals(k))
        self._act = self._lam > 0
        ok = (self._mass > 0) & ~self._fixed_r
        pm = np.where(ok, self._lam / np.where(ok, self._mass, 1.0), 0.0)
        self._record(max(pen, float(np.max(pm, initial=0.0)) / self.contact.penalty_stiffness))
