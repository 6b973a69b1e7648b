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

The parallel dashpot's stress η∞ D(1, ν) ε̇^{n+1} uses the second-order backward
difference (BDF2, L-stable like the exponential recursion) on variable steps,

    ε̇^{n+1} ≈ a ε^{n+1} + b ε^n + c ε^{n−1},  ω = Δt_n/Δt_{n−1},
    a = (1+2ω)/(Δt(1+ω)),  c = ω²/(Δt(1+ω)),  b = −a − c,

and restarts with the backward difference (a = 1/Δt, c = 0) on the first step after
a load jump (the only place where ε̇ is discontinuous: the dashpot is in parallel with
every other part, so ε̇ = (σ − σ∞ − Σ h_j)/η∞ follows the stress), or when ω > 2.4
(beyond BDF2's zero-stability limit 1 + √2). The caller decides (``restart``); a body
that starts at rest has ε^{−1} = ε^0 = 0. The average rate Δε/Δt alone would make every
law with a dashpot (KV, 3pF) first order only.

On adaptive and frozen grids the dashpot uses the fixed-leading-coefficient form of BDF2
instead (``fixed_leading=True``): ε̇ is the derivative at t_{n+1} of the quadratic through
ε^{n+1} and the values at t_{n+1} − Δt and t_{n+1} − 2Δt of the quadratic P through the
three previous states,

    ε̇^{n+1} ≈ [3 (ε^{n+1} − ε^n) + l₁ (ε^{n−1} − ε^n) + l₂ (ε^{n−2} − ε^n)] / (2Δt),
    l₁ = Δt (Δt_{n−1} + Δt_{n−2} − Δt) / (Δt_{n−1} Δt_{n−2}),
    l₂ = Δt (Δt − Δt_{n−1}) / ((Δt_{n−1} + Δt_{n−2}) Δt_{n−2}),

(l₁ = Δt/Δt_{n−1}, l₂ = 0 with only two previous states). It is second order on any
grid, equals BDF2 on uniform steps, and its leading coefficient 3/(2Δt) depends on the
step alone, so that the step matrix of a constant law is a function of Δt only and an
error-controlled run can keep one factorization per step length.

Parameters that change in time: the Maxwell branches use their values at the
mid-step time t_{n+1/2} (a rate-type part integrates its rate over the step, and the
midpoint keeps the scheme second order); the equilibrium spring and the dashpot use
their values at t_{n+1} (σ∞ = D(µ∞(t)) ε(t) is a total law, and the dashpot's stress
is η∞(t_{n+1}) times the strain rate at t_{n+1}).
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

from .. import compat
from .fields import FieldContext, TimeFunction, as_field
from .kinematics import Kinematics, elastic_stress
from .maxwell import GeneralizedMaxwell, is_zero
from .rates import dashpot_rate, relaxation_factors
from .spaces import QuadratureRule

__all__ = ["MaxwellHistory"]


def _inplace_view(f: Any) -> np.ndarray:
    """The field's own array as (points, 4) if the layout allows, else a private array
    (then copied into the field with ``set_values``)."""
    view = f.inplace_view()
    return view if view is not None else np.zeros_like(f.values)


def _is_view(a: np.ndarray, f: Any) -> bool:
    return np.shares_memory(a, f.function.x.array)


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
            self.field.set_values(np.broadcast_to(values, (self.field.num_points,)))


class MaxwellHistory:
    """Internal variables, sampled parameters and the step coefficients of one material.

    Args:
        material: the law; its parameters may be fields of space and time.
        rule: quadrature rule shared with ``dx``.
        ctx: where fields are built (mesh, regions, time constants).
        kin: kinematics giving the strain.
        fixed_leading: the dashpot uses the fixed-leading-coefficient BDF2 rate (adaptive
            and frozen grids; see the module docstring).
    """

    def __init__(
        self,
        material: GeneralizedMaxwell,
        rule: QuadratureRule,
        ctx: FieldContext,
        kin: Kinematics,
        fixed_leading: bool = False,
    ):
        self.material = material
        self.rule, self.ctx, self.kin = rule, ctx, kin
        #: the Poisson ratio as a Constant: one compiled form or expression serves every ν
        self.nu = fem.Constant(rule.mesh, PETSc.ScalarType(material.nu))
        m = material
        fields = {k: as_field(v) for k, v in m.parameters().items()}
        self._fields = fields
        self._time_dependent = m.time_dependent  # evaluated once, not per step
        uniform = all(f.uniform for f in fields.values())
        self._sample = {k: ctx.sampler(f, rule) for k, f in fields.items()}
        self._nb = len(m.branches)
        self.E_eff_coef = _Scalar(rule, uniform, "E_eff")
        self.needs_previous = m.has_history or m.has_dashpot
        self.needs_older = m.has_dashpot  # BDF2 dashpot rate needs ε^{n−1}
        # the fixed-leading-coefficient BDF2 rate (adaptive grids) also needs ε^{n−2}
        self.needs_oldest = m.has_dashpot and fixed_leading
        self.fixed_leading = fixed_leading
        self.has_rhs = self.needs_previous
        if self.needs_previous:
            self.E_rate_coef = _Scalar(rule, uniform, "E_rate")
        if self.needs_older:
            self.E_older_coef = _Scalar(rule, uniform, "E_older")
        if self.needs_oldest:
            self.E_oldest_coef = _Scalar(rule, uniform, "E_oldest")
        self.bdf_order = 0  # order of the last dashpot rate formula (1 or 2; 0: none)
        # finite strain keeps the springs and the dashpot apart (the dashpot's stress is
        # objective, not a multiple of the spring law): E∞ + Σ g_j E_j, Σ g_j E_j, η∞ and
        # the rate formula ε̇ ≈ a (ε − εⁿ) + c (εⁿ⁻¹ − εⁿ)
        self.split = not kin.linear
        if self.split:
            self.E_spring_coef = _Scalar(rule, uniform, "E_spring")
            self.E_branch_coef = _Scalar(rule, uniform, "E_branch")
            self.eta_coef = _Scalar(rule, uniform, "eta")
            self.rate_a = fem.Constant(rule.mesh, PETSc.ScalarType(0.0))
            self.rate_c = fem.Constant(rule.mesh, PETSc.ScalarType(0.0))
            self.rate_c2 = fem.Constant(rule.mesh, PETSc.ScalarType(0.0))
        # Internal variables exist only for Maxwell branches.
        self.h = [rule.field((4,), f"h_{j}") for j in range(self._nb)]
        self.h_pred = rule.field((4,), "h_pred") if self._nb else None
        # h_j values, updated in place: views of the Functions' arrays when the quadrature
        # layout is the identity (the usual case), else private arrays copied after update
        self._h_vals = [_inplace_view(f) for f in self.h]
        self._h_copy = [not _is_view(v, f) for v, f in zip(self._h_vals, self.h)]
        self._pred_view = _inplace_view(self.h_pred) if self._nb else None
        # h_pred values: the Function's array, or a private buffer copied with set_values
        self._pred_vals = (self._pred_view if self._pred_view is not None
                           else np.zeros_like(self._h_vals[0])) if self._nb else None
        self._cells = np.arange(compat.num_cells_with_ghosts(rule.mesh), dtype=np.int32)
        # per-step buffers, allocated once: the strain-increment stress (as evaluated,
        # and viewed as points x 4) and the scaled increment of one branch
        self._eval_ds: Any = None
        self._ds: np.ndarray | None = None
        self._tmp: np.ndarray | None = None
        # factors of the current step, shaped to broadcast over (points, 4)
        self._decay: list[np.ndarray] = []
        self._gmu: list[np.ndarray] = []
        # h_pred already equals Σ_j decay_j h_j for the current factors (written by
        # update for constant laws, so that a step with unchanged factors skips _predict)
        self._pred_current = False
        self._last_key: tuple | None = None
        self._dstress: Any = None
        self.matrix_changed = True
        #: what the step matrix depends on, for a constant law (None: a time-dependent law)
        self.matrix_key: tuple | None = None

    @property
    def time_dependent(self) -> bool:
        """Whether a parameter of the law changes in time (remodeling)."""
        return self._time_dependent

    @property
    def E_eff(self) -> Any:
        """UFL coefficient of the step matrix's modulus."""
        return self.E_eff_coef.coef

    def sample(self, name: str, t: float) -> np.ndarray:
        """Parameter ``name`` (``E_inf``, ``eta_inf``, ``E_<j>``, ``tau_<j>``) at time ``t``
        at every quadrature point (one value if it is uniform in space)."""
        return self._sample[name](t)

    def histories(self) -> list[TimeFunction]:
        """Time histories of the parameters (remodeling schedules)."""
        return [h for f in self._fields.values() for h in f.histories()]

    # ----------------------------------------------------------------- per step
    def prepare(
        self, t_old: float, t_new: float, dt: float, restart: bool = True,
        dt_prev: float | None = None, dt_prev2: float | None = None,
    ) -> None:
        """Sample the parameters for the step t_old → t_new and set its coefficients.

        Args:
            restart: the strain rate may be discontinuous at ``t_old`` (first step,
                after a jump or at a kink): the dashpot uses the one-step difference.
            dt_prev: length of the previous step (for the BDF2 dashpot rate).
            dt_prev2: length of the step before it (fixed-leading-coefficient rate).

        Sets :attr:`matrix_changed` when E_eff differs from the previous step's on any
        rank (the step matrix then needs re-assembly and re-factorization), and
        :attr:`matrix_key` (what E_eff depends on, for a constant law).
        """
        m = self.material
        a_rate, c_rate, c2_rate, self.bdf_order = dashpot_rate(
            dt, restart, dt_prev, dt_prev2, self.fixed_leading, self.material.has_dashpot)
        self.matrix_key = (dt, a_rate) if not self._time_dependent else None
        key = (dt, a_rate, c_rate, c2_rate) if not self._time_dependent else None
        if key is not None and key == self._last_key:
            # constant law, same Δt and rate formula: coefficients, matrix and the
            # decay factors are those of the last step (no sampling, no allreduce)
            self.matrix_changed = False
            if not self._pred_current:
                self._predict()
            return
        t_mid = 0.5 * (t_old + t_new)
        s = self._sample
        E_eff = s["E_inf"](t_new)
        E_rate = np.zeros(1)
        self._decay, self._gmu = [], []
        for j in range(self._nb):
            mu_j, tau_j = s[f"E_{j}"](t_mid), s[f"tau_{j}"](t_mid)
            decay, g = relaxation_factors(dt / tau_j)
            self._decay.append(decay[:, None])
            self._gmu.append((g * mu_j)[:, None])
            E_rate = E_rate + g * mu_j
        if self.split:
            self.E_branch_coef.set(E_rate)
            self.E_spring_coef.set(E_eff + E_rate)
        if m.has_dashpot:
            if dt <= 0.0:
                raise ValueError("a dashpot cannot take a zero-length step (it is rigid)")
            eta = s["eta_inf"](t_new)
            E_rate = E_rate + eta * a_rate
            self.E_older_coef.set(eta * c_rate)
            if self.needs_oldest:
                self.E_oldest_coef.set(eta * c2_rate)
            if self.split:
                self.eta_coef.set(eta)
                self.rate_a.value, self.rate_c.value = a_rate, c_rate
                self.rate_c2.value = c2_rate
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
        if not self._nb:
            return
        out = self._pred_vals
        np.multiply(self._decay[0], self._h_vals[0], out=out)
        if self._nb > 1:
            tmp = self._scratch()
            for d, h in zip(self._decay[1:], self._h_vals[1:]):
                np.multiply(d, h, out=tmp)
                out += tmp
        if self._pred_view is None:
            self.h_pred.set_values(out)  # type: ignore[union-attr]
        self._pred_current = True

    def _scratch(self) -> np.ndarray:
        if self._tmp is None:
            self._tmp = np.empty_like(self._h_vals[0])
        return self._tmp

    def rhs_stress(self, u_old: Any, u_older: Any = None, u_oldest: Any = None) -> Any:
        """Known stress of the step: to_tensor(h_pred) − D(E_rate) ε(u^n)
        + D(η∞ c)(ε(u^{n−1}) − ε(u^n)) [+ D(η∞ c₂)(ε(u^{n−2}) − ε(u^n))] (the last terms
        only with a dashpot, the third on adaptive grids)."""
        nu = self.nu
        out = -elastic_stress(self.kin.strain(u_old), self.E_rate_coef.coef, nu)
        if self.needs_older:
            if u_older is None:
                raise ValueError("a law with a dashpot needs u_older in rhs_stress")
            d = self.kin.strain(u_older) - self.kin.strain(u_old)
            out = out + elastic_stress(d, self.E_older_coef.coef, nu)
        if self.needs_oldest:
            if u_oldest is None:
                raise ValueError("the fixed-leading-coefficient rate needs u_oldest")
            d2 = self.kin.strain(u_oldest) - self.kin.strain(u_old)
            out = out + elastic_stress(d2, self.E_oldest_coef.coef, nu)
        if self._nb:
            out = out + self.kin.to_tensor(self.h_pred.function)  # type: ignore[union-attr]
        return out

    def update(self, u: Any, u_old: Any) -> None:
        """h_j ← e^{-x_j} h_j + g_j E_j ΔS₁, pointwise, with ΔS₁ the unit-modulus stress
        increment of the kinematics (small strain: D(1, ν)(ε(u) − ε(u_old)))."""
        if not self._nb:
            return
        if self._dstress is None:  # compiled once, evaluated every step into one buffer
            ds = self.kin.stress_increment(u, u_old, self.nu)
            self._dstress = compat.compile_expression(self.kin.to_vector(ds), self.rule.points)
            self._eval_ds, buf = compat.expression_evaluator(
                self._dstress, self.rule.mesh, self._cells)
            self._ds = buf.reshape(-1, 4)  # a view of the buffer
        self._eval_ds()
        ds, tmp = self._ds, self._scratch()
        for j in range(self._nb):
            h = self._h_vals[j]
            h *= self._decay[j]
            np.multiply(self._gmu[j], ds, out=tmp)
            h += tmp
            if self._h_copy[j]:
                self.h[j].set_values(h)
        # A constant law usually takes its next step with the same factors: the next
        # prediction Σ_j e^{-x_j} h_j^{n+1} is computed now, while h_j is in cache, and
        # prepare() skips it if the factors stay (recomputed there if they change).
        self._pred_current = False
        if not self._time_dependent:
            self._predict()

    def coefficients(self) -> dict[str, Any]:
        """The current step's coefficients as arrays (one value if uniform): ``E_eff``,
        ``E_rate``, ``E_older``, ``E_oldest`` (those the law has; at finite strain also
        ``E_spring``, ``E_branch``, ``eta``) and the branch factors
        ``decay`` = [e^{−x_j}] and ``gmu`` = [g_j E_j], shaped to broadcast over (points, 4)."""
        out: dict[str, Any] = {k: c.current for k, c in self._scalars().items()}
        out["decay"], out["gmu"] = list(self._decay), list(self._gmu)
        return out

    def _scalars(self) -> dict[str, Any]:
        """The scalar coefficients the balance reads, by name (finite strain adds the
        springs' E_spring, E_branch and the dashpot's eta)."""
        names = ["E_eff", "E_rate", "E_older", "E_oldest"]
        if self.split:
            names += ["E_spring", "E_branch"] + (["eta"] if self.material.has_dashpot else [])
        out = {}
        for name in names:
            coef = getattr(self, f"{name}_coef", None)
            if coef is not None:
                out[name] = coef
        return out

    def scalar_coefficients(self) -> dict[str, Any]:
        """The UFL coefficients (a Constant, or a quadrature Function) of
        :meth:`coefficients`' scalars, by name."""
        return {k: c.coef for k, c in self._scalars().items()}

    def internal_arrays(self) -> list[np.ndarray]:
        """The internal variables h_j as (points, 4) arrays (live; do not write)."""
        return self._h_vals

    def state(self) -> list[np.ndarray]:
        """Copies of the internal variables (restored by :meth:`restore`)."""
        return [v.copy() for v in self._h_vals]

    def restore(self, saved: list[np.ndarray]) -> None:
        """Set the internal variables to a :meth:`state` (a rejected step is undone)."""
        for j, v in enumerate(saved):
            np.copyto(self._h_vals[j], v)
            if self._h_copy[j]:
                self.h[j].set_values(self._h_vals[j])
        self._pred_current = False  # the prediction is recomputed from the restored h_j

    def internal(self, name: str) -> Any:
        """The internal variable ``h_<j>`` (stress of Maxwell branch j) as a quadrature field."""
        names = [f"h_{j}" for j in range(self._nb)]
        if name not in names:
            raise ValueError(f"unknown internal variable {name!r}; the material has {names}")
        return self.h[names.index(name)]

    def spring_stress(self, u: Any, kin: Kinematics | None = None) -> Any:
        """The stress carried by the springs: σ∞ + w Σ h_j, with w = 1 + a/b for a law
        whose ``spring_ratio`` is (a, b) (the 3pF's spring, see observables), else w = 1;
        in the stress measure of ``kin`` (default: the history's own kinematics)."""
        kin = self.kin if kin is None else kin
        ratio = self.material.spring_ratio
        if ratio is None:
            return self.total_stress(u, kin)
        a, b = (as_field(v).build(self.ctx) for v in ratio)
        out = sum((kin.to_tensor(hj.function) for hj in self.h[1:]),
                  kin.to_tensor(self.h[0].function)) * (1.0 + a / b)
        if not is_zero(self.material.E_inf):
            E_inf = self._fields["E_inf"].build(self.ctx)
            out = out + kin.stress(u, E_inf, self.nu)
        return out

    def total_stress(self, u: Any, kin: Kinematics | None = None) -> Any:
        """σ∞ + Σ h_j as a UFL tensor (the dashpot's rate stress is not stored), in the
        stress measure of ``kin`` (default: the history's own kinematics)."""
        kin = self.kin if kin is None else kin
        E_inf = self._fields["E_inf"].build(self.ctx)
        out = kin.stress(u, E_inf, self.nu)
        for hj in self.h:
            out = out + kin.to_tensor(hj.function)
        return out
