"""Generalized-Maxwell internal stress variables and their recursive update.

Each Maxwell branch j carries an internal stress h_j, a 4-vector (rr, zz, θθ, rz) in
a quadrature space of the same degree as the ``dx`` measure. Over a step of length Δt
the Kaliske–Rothert recursion (thesis eq. 33/37), written with absolute branch moduli,
is

    h_j^{n+1} = e^{-x_j} h_j^n + g_j µ_j D(1, ν) (ε^{n+1} − ε^n),
    x_j = Δt / τ_j,   g_j = (1 − e^{-x_j}) / x_j = −expm1(−x_j) / x_j,

exact for a strain that varies linearly over the step, and finite for every x_j in
[0, ∞): g → 1 as x → 0 (instantaneous response) and g µ_j → η_j / Δt as µ_j → ∞ at fixed
η_j (a dashpot). ``expm1`` avoids the cancellation of 1 − e^{-x} for small x.

Parameters that change in time: the Maxwell branches and the dashpot use their
values at the mid-step time t_{n+1/2} (a rate-type part integrates its rate over the
step, and the midpoint keeps the scheme second order), and the equilibrium spring
uses its value at t_{n+1} (σ∞ = D(µ∞(t)) ε(t) is a total, not an incremental, law).
The stored h_j^n are not rescaled when µ_j changes: the branch stress relaxes from the
value it had, as a spring-dashpot whose spring stiffens or softens does.

The updates are pointwise numpy operations on the quadrature values of every local
cell, ghosts included, so they need no global solve and no communication.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .fields import FieldContext, TimeFunction, as_field
from .kinematics import AxisymmetricSmallStrain, elastic_stress
from .materials import GeneralizedMaxwell
from .spaces import QuadratureRule

__all__ = ["MaxwellHistory", "relaxation_factors"]


def relaxation_factors(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Decay e^{-x} and increment weight g(x) = (1 − e^{-x})/x, accurate for all x ≥ 0."""
    x = np.asarray(x, dtype=float)
    decay = np.exp(-x)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(x > 0.0, -np.expm1(-x) / np.where(x > 0.0, x, 1.0), 1.0)
    return decay, g


class _Scalar:
    """A scalar coefficient: a Constant if uniform in space, else a quadrature field."""

    def __init__(self, rule: QuadratureRule, uniform: bool, name: str):
        self.uniform = uniform
        if uniform:
            self.coef = fem.Constant(rule.mesh, PETSc.ScalarType(0.0))
        else:
            self.field = rule.field((), name)
            self.coef = self.field.function
        self.current: np.ndarray | None = None

    def set(self, values: np.ndarray) -> None:
        self.current = np.array(values, dtype=float)
        if self.uniform:
            self.coef.value = float(values.reshape(-1)[0])
        else:
            self.field.set_values(np.broadcast_to(values, (len(self.field.values),)))


class MaxwellHistory:
    """Internal variables, sampled parameters and the step coefficients of one material.

    Args:
        material: the law; its parameters may be fields of space and time.
        rule: quadrature rule shared with ``dx``.
        ctx: where fields are built (mesh, regions, time constants).
        kin: kinematics giving the strain.
    """

    def __init__(
        self,
        material: GeneralizedMaxwell,
        rule: QuadratureRule,
        ctx: FieldContext,
        kin: AxisymmetricSmallStrain,
    ):
        self.material = material
        self.rule, self.ctx, self.kin = rule, ctx, kin
        m = material
        fields = {k: as_field(v) for k, v in m.parameters().items()}
        self._fields = fields
        uniform = all(f.uniform for f in fields.values())
        self._sample = {k: ctx.sampler(f, rule) for k, f in fields.items()}
        self._nb = len(m.branches)
        self.E_eff_coef = _Scalar(rule, uniform, "E_eff")
        self.needs_previous = m.has_history or m.has_dashpot
        self.has_rhs = self.needs_previous
        if self.needs_previous:
            self.E_rate_coef = _Scalar(rule, uniform, "E_rate")
        # Internal variables exist only for Maxwell branches.
        self.h = [rule.field((4,), f"h_{j}") for j in range(self._nb)]
        self.h_pred = rule.field((4,), "h_pred") if self._nb else None
        self._h_vals = [np.zeros((len(self.h[0].values), 4)) for _ in self.h] if self._nb else []
        self._decay: list[np.ndarray] = []
        self._gmu: list[np.ndarray] = []
        self._last_key: tuple | None = None
        self._dstress: Any = None
        self.matrix_changed = True

    @property
    def E_eff(self) -> Any:
        """UFL coefficient of the step matrix's modulus."""
        return self.E_eff_coef.coef

    def histories(self) -> list[TimeFunction]:
        """Time histories of the parameters (remodeling schedules)."""
        return [h for f in self._fields.values() for h in f.histories()]

    # ----------------------------------------------------------------- per step
    def prepare(self, t_old: float, t_new: float, dt: float) -> None:
        """Sample the parameters for the step t_old → t_new and set its coefficients.

        Sets :attr:`matrix_changed` when E_eff differs from the previous step's on any
        rank (the step matrix then needs re-assembly and re-factorization).
        """
        m = self.material
        key = (dt,) if not m.time_dependent else None
        if key is not None and key == self._last_key:
            self.matrix_changed = False
            self._predict()
            return
        t_mid = 0.5 * (t_old + t_new)
        s = self._sample
        E_eff = s["mu_inf"](t_new)
        E_rate = np.zeros(1)
        self._decay, self._gmu = [], []
        for j in range(self._nb):
            mu_j, tau_j = s[f"mu_{j}"](t_mid), s[f"tau_{j}"](t_mid)
            decay, g = relaxation_factors(dt / tau_j)
            self._decay.append(decay)
            self._gmu.append(g * mu_j)
            E_rate = E_rate + g * mu_j
        if m.has_dashpot:
            if dt <= 0.0:
                raise ValueError("a dashpot cannot take a zero-length step (it is rigid)")
            E_rate = E_rate + s["eta_inf"](t_mid) / dt
        E_eff = E_eff + E_rate
        old = self.E_eff_coef.current
        changed = old is None or old.shape != E_eff.shape or not np.array_equal(old, E_eff)
        self.matrix_changed = bool(self.rule.mesh.comm.allreduce(changed, op=MPI.LOR))
        if self.matrix_changed:
            self.E_eff_coef.set(E_eff)
        if self.needs_previous:
            self.E_rate_coef.set(E_rate)
        self._last_key = key
        self._predict()

    def _predict(self) -> None:
        """h_pred = Σ_j e^{-x_j} h_j^n, the part of σ^{n+1} known before the solve."""
        if self._nb:
            pred = sum(d[:, None] * h for d, h in zip(self._decay, self._h_vals))
            self.h_pred.set_values(pred)  # type: ignore[union-attr]

    def rhs_stress(self, u_old: Any) -> Any:
        """Known stress of the step: to_tensor(h_pred) − D(E_rate) ε(u^n)."""
        out = -elastic_stress(self.kin.strain(u_old), self.E_rate_coef.coef, self.material.nu)
        if self._nb:
            out = out + self.kin.to_tensor(self.h_pred.function)  # type: ignore[union-attr]
        return out

    def update(self, u: Any, u_old: Any) -> None:
        """h_j ← e^{-x_j} h_j + g_j µ_j D(1, ν)(ε(u) − ε(u_old)), pointwise."""
        if not self._nb:
            return
        if self._dstress is None:
            de = self.kin.strain(u) - self.kin.strain(u_old)
            self._dstress = self.rule.compile(
                self.kin.to_vector(elastic_stress(de, 1.0, self.material.nu))
            )
        ds = self._dstress()
        for j in range(self._nb):
            self._h_vals[j] = self._decay[j][:, None] * self._h_vals[j] + self._gmu[j][:, None] * ds
            self.h[j].set_values(self._h_vals[j])

    def total_stress(self, u: Any) -> Any:
        """σ∞ + Σ h_j as a UFL tensor (the dashpot's rate stress is not stored)."""
        mu_inf = self._fields["mu_inf"].build(self.ctx)
        out = elastic_stress(self.kin.strain(u), mu_inf, self.material.nu)
        for hj in self.h:
            out = out + self.kin.to_tensor(hj.function)
        return out
