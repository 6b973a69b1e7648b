"""Closed-form 1D creep and recovery of the benchmark viscoelastic models.

All responses are for a stress step ``sigma0`` applied at ``t = 0`` (strain
is zero for ``t < 0``) and, if ``t_off`` is given, removed at ``t_off``.
By linearity the recovery is ``sigma0 * (J(t) - J(t - t_off))`` with ``J``
the creep compliance.

Models (thesis ch. 3):

* SLS (eq. 27-37 with one branch): spring ``mu0`` in parallel with a
  Maxwell branch (``mu1``, ``eta1``);
  ``J(t) = 1/mu0 * (1 - mu1/(mu0+mu1) * exp(-t/tau_c))``,
  ``tau_c = eta1 (mu0+mu1) / (mu0 mu1)``.
* Kelvin-Voigt (eq. 61-67): ``J(t) = (1 - exp(-E t/eta)) / E``.
* Three-parameter fluid (eq. 57-60): dashpot ``eta1`` in series with a
  Kelvin-Voigt element (``k``, ``eta2``);
  ``J(t) = t/eta1 + (1 - exp(-k t/eta2)) / k``.

:func:`prony_creep` gives the exact response of a general generalized
Maxwell model (equilibrium spring, Maxwell branches, parallel dashpot) to a
piecewise-constant stress history.  Its creep compliance is obtained from
the 1D state equations ``H x' = -K x + b sigma`` (``H``, ``K`` symmetric,
``H`` positive definite), whose generalized eigenvalues are the (real,
non-negative) decay rates, i.e. minus the poles of the Laplace-domain
compliance ``1/(s Q(s))`` with ``Q(s) = mu_inf + eta_inf s +
sum_j mu_j s tau_j / (1 + s tau_j)``.

Equivalences (checked in the tests): SLS = ``mu_inf=mu0``, branch
``(mu1, eta1/mu1)``; KV = ``mu_inf=E``, ``eta_inf=eta``; 3pF =
``mu_inf=0``, ``eta_inf=eta1 eta2/(eta1+eta2)`` and one branch
``mu_M = k eta1**2/(eta1+eta2)**2``, ``tau_M = (eta1+eta2)/k``.  The last
follows from ``Q_3pF(s) = eta1 s (k + eta2 s) / (k + (eta1+eta2) s)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.special

from ..validation import check_finite, check_positive

__all__ = [
    "CreepCompliance",
    "PronyParameters",
    "creep_compliance",
    "fluid3_as_prony",
    "fluid3_creep",
    "kv_as_prony",
    "kv_creep",
    "prony_creep",
    "sls_as_prony",
    "sls_creep",
]


def _ramp(rate: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(1 - exp(-rate t)) / rate`` (``= t`` for ``rate = 0``), cancellation-free."""
    return t * scipy.special.exprel(-rate * t)


def _with_recovery(
    compliance: CreepCompliance, t: np.ndarray, sigma0: float, t_off: float | None
) -> np.ndarray:
    """Creep under ``sigma0`` from ``t = 0``, unloaded at ``t_off`` if given."""
    history: list[tuple[float, float]] = [(0.0, sigma0)]
    if t_off is not None:
        history.append((check_positive("t_off", t_off), 0.0))
    return _superpose(compliance, t, history)


@dataclass(frozen=True)
class PronyParameters:
    """Generalized Maxwell model in 1D.

    Attributes:
        mu_inf: Equilibrium spring modulus (``>= 0``; 0 gives a fluid).
        branches: Maxwell branches ``(mu_j, tau_j)``, each ``> 0``.
        eta_inf: Viscosity of a dashpot in parallel (``>= 0``).
    """

    mu_inf: float
    branches: tuple[tuple[float, float], ...] = ()
    eta_inf: float = 0.0

    def __post_init__(self) -> None:
        """Validate the parameters (raises ``ValueError``)."""
        check_positive("mu_inf", self.mu_inf, allow_zero=True)
        check_positive("eta_inf", self.eta_inf, allow_zero=True)
        for j, (mu, tau) in enumerate(self.branches):
            check_positive(f"branches[{j}] mu", mu)
            check_positive(f"branches[{j}] tau", tau)
        total = float(self.mu_inf) + sum(float(mu) for mu, _ in self.branches)
        if self.eta_inf == 0.0 and total == 0.0:
            raise ValueError(
                "model has no stiffness: need mu_inf > 0, a branch or eta_inf > 0, "
                f"got mu_inf={self.mu_inf!r}, branches={self.branches!r}, "
                f"eta_inf={self.eta_inf!r}"
            )

    def relaxation(self, t: np.ndarray) -> np.ndarray:
        """Regular part of the relaxation modulus ``mu_inf + sum mu_j exp(-t/tau_j)``.

        The dashpot adds ``eta_inf * delta(t)``, which is not included.
        """
        t_arr = np.asarray(t, dtype=float)
        out = np.full(t_arr.shape, float(self.mu_inf))
        for mu, tau in self.branches:
            out = out + mu * np.exp(-t_arr / tau)
        return out


@dataclass(frozen=True)
class CreepCompliance:
    """Creep compliance ``J(t) = j0 + sum_k w_k (1 - exp(-lambda_k t))/lambda_k``.

    A zero rate contributes ``w_k t`` (the flow of a fluid).  ``J = 0`` for
    ``t < 0``.

    Attributes:
        j0: Instantaneous compliance ``J(0+)``.
        weights: ``w_k >= 0``.
        rates: ``lambda_k >= 0`` (inverse retardation times).
    """

    j0: float
    weights: tuple[float, ...]
    rates: tuple[float, ...]

    @property
    def fluidity(self) -> float:
        """Long-time slope ``dJ/dt`` (0 for a solid)."""
        return float(sum(w for w, lam in zip(self.weights, self.rates) if lam == 0.0))

    @property
    def equilibrium(self) -> float:
        """``J(infinity)`` for a solid, ``inf`` for a fluid."""
        if self.fluidity > 0.0:
            return math.inf
        return self.j0 + float(sum(w / lam for w, lam in zip(self.weights, self.rates)))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """Evaluate ``J`` at times ``t`` (array, any shape)."""
        t_arr = np.asarray(t, dtype=float)
        tp = np.maximum(t_arr, 0.0)
        out = np.full(t_arr.shape, self.j0)
        for w, lam in zip(self.weights, self.rates):
            out = out + w * _ramp(np.asarray(lam), tp)
        return np.where(t_arr >= 0.0, out, 0.0)


    def integral(self, t: np.ndarray) -> np.ndarray:
        """``I(t) = ∫_0^t J(s) ds`` (0 for t ≤ 0): the response to a unit stress rate."""
        tp = np.maximum(np.asarray(t, dtype=float), 0.0)
        out = self.j0 * tp
        for w, lam in zip(self.weights, self.rates):
            if lam == 0.0:
                out = out + 0.5 * w * tp**2
            else:
                out = out + w * (tp / lam + np.expm1(-lam * tp) / lam**2)
        return out

    def piecewise_linear(self, t: np.ndarray, times: Sequence[float],
                         values: Sequence[float]) -> np.ndarray:
        """The strain under a stress that interpolates ``values`` at ``times`` linearly,
        is 0 before ``times[0]`` and constant after the last time; a repeated time is a
        jump (Boltzmann superposition of J over the jumps and of I over the kinks)."""
        ts, vs = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
        t_arr = np.asarray(t, dtype=float)
        out = vs[0] * self(t_arr - ts[0])
        slope_before = 0.0
        for i in range(len(ts) - 1):
            dt_i = ts[i + 1] - ts[i]
            if dt_i == 0.0:  # a jump at ts[i]
                out = out + (vs[i + 1] - vs[i]) * self(t_arr - ts[i])
                slope = 0.0
            else:
                slope = (vs[i + 1] - vs[i]) / dt_i
            if slope != slope_before or dt_i == 0.0:
                out = out + (slope - slope_before) * self.integral(t_arr - ts[i])
            slope_before = slope
        return out - slope_before * self.integral(t_arr - ts[-1])


def creep_compliance(params: PronyParameters) -> CreepCompliance:
    """Exact creep compliance of a generalized Maxwell model.

    Without a parallel dashpot the state is the branch viscous strains
    ``alpha``; ``eps = (sigma + mu.alpha) / M`` with ``M = mu_inf + sum mu``
    and ``eta_j alpha_j' = mu_j (eps - alpha_j)``.  With a dashpot, ``eps``
    joins the state and ``eta_inf eps' = sigma - mu_inf eps - sum mu_j
    (eps - alpha_j)``.  Both are ``H x' = -K x + b sigma`` with symmetric
    ``K >= 0`` and diagonal ``H > 0``; the generalized eigenpairs
    ``K v = lambda H v`` (``v^T H v = 1``) diagonalise the step response.

    Args:
        params: The model.

    Returns:
        The compliance as a sum of exponentials (plus a linear term if
        ``mu_inf = 0``).
    """
    mu = np.array([b[0] for b in params.branches], dtype=float)
    tau = np.array([b[1] for b in params.branches], dtype=float)
    mu_inf = float(params.mu_inf)
    eta_inf = float(params.eta_inf)
    if eta_inf > 0.0:
        size = mu.size + 1
        k_mat = np.zeros((size, size))
        k_mat[0, 0] = mu_inf + mu.sum()
        k_mat[0, 1:] = -mu
        k_mat[1:, 0] = -mu
        k_mat[1:, 1:] = np.diag(mu)
        h_diag = np.concatenate(([eta_inf], mu * tau))
        b_vec = np.zeros(size)
        b_vec[0] = 1.0
        out_vec = b_vec  # eps = x[0]
        j0 = 0.0
    else:
        if mu.size == 0:
            return CreepCompliance(j0=1.0 / mu_inf, weights=(), rates=())
        total = mu_inf + mu.sum()
        k_mat = np.diag(mu) - np.outer(mu, mu) / total
        h_diag = mu * tau
        b_vec = mu / total
        out_vec = mu / total  # eps = sigma/M + (mu/M).alpha
        j0 = 1.0 / total
    lam, vec = scipy.linalg.eigh(k_mat, np.diag(h_diag))
    lam = np.maximum(lam, 0.0)
    if mu_inf == 0.0:
        # K has the exact null vector (1, ..., 1): one rate is exactly zero.
        lam[int(np.argmin(lam))] = 0.0
    weights = (vec.T @ out_vec) * (vec.T @ b_vec)
    return CreepCompliance(
        j0=j0,
        weights=tuple(float(w) for w in weights),
        rates=tuple(float(v) for v in lam),
    )


def _superpose(
    compliance: CreepCompliance, t: np.ndarray, history: Sequence[tuple[float, float]]
) -> np.ndarray:
    """Boltzmann superposition of ``J`` over the jumps of a step history."""
    t_arr = np.asarray(t, dtype=float)
    out = np.zeros(t_arr.shape)
    previous_sigma = 0.0
    previous_time = -math.inf
    for i, (t_start, sigma) in enumerate(history):
        t_start = check_finite(f"sigma_history[{i}] t_start", t_start)
        sigma = check_finite(f"sigma_history[{i}] sigma", sigma)
        if t_start <= previous_time:
            raise ValueError(
                "sigma_history start times must be strictly increasing, got "
                f"t_start={t_start!r} after {previous_time!r}"
            )
        jump = sigma - previous_sigma
        if jump != 0.0:
            out = out + jump * compliance(t_arr - t_start)
        previous_sigma, previous_time = sigma, t_start
    return out[()] if out.ndim == 0 else out


def prony_creep(
    t: np.ndarray,
    sigma_history: Sequence[tuple[float, float]],
    mu_inf: float,
    branches: Sequence[tuple[float, float]] = (),
    eta_inf: float = 0.0,
) -> np.ndarray:
    """Exact 1D strain of a generalized Maxwell model under step stresses.

    Args:
        t: Times at which to evaluate the strain (any shape).
        sigma_history: ``[(t_start, sigma), ...]`` with strictly increasing
            ``t_start``: the stress is ``sigma`` from ``t_start`` until the
            next start time, and 0 before the first.
        mu_inf: Equilibrium spring modulus (``>= 0``).
        branches: Maxwell branches ``[(mu_j, tau_j), ...]`` (``tau_j =
            eta_j / mu_j``).
        eta_inf: Parallel dashpot viscosity (``>= 0``).

    Returns:
        Strain at ``t`` (same shape; a scalar for scalar ``t``).

    Raises:
        ValueError: For invalid parameters or history.
    """
    params = PronyParameters(
        mu_inf=mu_inf,
        branches=tuple((float(m), float(s)) for m, s in branches),
        eta_inf=eta_inf,
    )
    return _superpose(creep_compliance(params), t, sigma_history)


def sls_as_prony(mu0: float, mu1: float, eta1: float) -> PronyParameters:
    """Standard linear solid: spring ``mu0`` parallel to Maxwell (``mu1``, ``eta1``)."""
    mu1 = check_positive("mu1", mu1)
    return PronyParameters(
        mu_inf=check_positive("mu0", mu0), branches=((mu1, check_positive("eta1", eta1) / mu1),)
    )


def kv_as_prony(E: float, eta: float) -> PronyParameters:
    """Kelvin-Voigt solid: spring ``E`` parallel to dashpot ``eta``."""
    return PronyParameters(mu_inf=check_positive("E", E), eta_inf=check_positive("eta", eta))


def fluid3_as_prony(k: float, eta1: float, eta2: float) -> PronyParameters:
    """Three-parameter fluid as a dashpot parallel to one Maxwell branch.

    Dashpot ``eta1`` in series with Kelvin-Voigt (``k``, ``eta2``) has
    ``Q(s) = eta1 s (k + eta2 s) / (k + (eta1+eta2) s)``, identical to
    ``eta_inf s + mu_M tau_M s / (1 + tau_M s)`` with
    ``eta_inf = eta1 eta2/(eta1+eta2)``, ``tau_M = (eta1+eta2)/k`` and
    ``mu_M = k eta1**2/(eta1+eta2)**2`` (and no equilibrium spring).
    """
    k = check_positive("k", k)
    eta1 = check_positive("eta1", eta1)
    eta2 = check_positive("eta2", eta2)
    total = eta1 + eta2
    return PronyParameters(
        mu_inf=0.0,
        branches=((k * eta1**2 / total**2, total / k),),
        eta_inf=eta1 * eta2 / total,
    )


def sls_creep(
    t: np.ndarray,
    sigma0: float,
    mu0: float,
    mu1: float,
    eta1: float,
    t_off: float | None = None,
) -> np.ndarray:
    """SLS creep ``sigma0/mu0 (1 - mu1/(mu0+mu1) exp(-t/tau_c))`` and recovery.

    Args:
        t: Times (any shape).
        sigma0: Applied stress from ``t = 0``.
        mu0: Equilibrium spring.
        mu1: Maxwell-branch spring.
        eta1: Maxwell-branch dashpot.
        t_off: Unloading time (``> 0``), or ``None`` for pure creep.

    Returns:
        Strain at ``t``.
    """
    mu0 = check_positive("mu0", mu0)
    mu1 = check_positive("mu1", mu1)
    eta1 = check_positive("eta1", eta1)
    tau_c = eta1 * (mu0 + mu1) / (mu0 * mu1)
    compliance = CreepCompliance(
        j0=1.0 / (mu0 + mu1),
        weights=(mu1 / ((mu0 + mu1) * mu0 * tau_c),),
        rates=(1.0 / tau_c,),
    )
    return _with_recovery(compliance, t, check_finite("sigma0", sigma0), t_off)


def kv_creep(
    t: np.ndarray, sigma0: float, E: float, eta: float, t_off: float | None = None
) -> np.ndarray:
    """Kelvin-Voigt creep ``sigma0/E (1 - exp(-E t/eta))`` and recovery.

    After unloading at ``t_off`` the strain is
    ``sigma0/E (exp(E t_off/eta) - 1) exp(-E t/eta)`` (thesis eq. 67),
    evaluated here in the cancellation-free superposed form.

    Args:
        t: Times (any shape).
        sigma0: Applied stress from ``t = 0``.
        E: Spring modulus.
        eta: Dashpot viscosity.
        t_off: Unloading time (``> 0``), or ``None``.

    Returns:
        Strain at ``t``.
    """
    E = check_positive("E", E)
    eta = check_positive("eta", eta)
    compliance = CreepCompliance(j0=0.0, weights=(1.0 / eta,), rates=(E / eta,))
    return _with_recovery(compliance, t, check_finite("sigma0", sigma0), t_off)


def fluid3_creep(
    t: np.ndarray,
    sigma0: float,
    k: float,
    eta1: float,
    eta2: float,
    t_off: float | None = None,
) -> np.ndarray:
    """Three-parameter fluid creep ``sigma0 (t/eta1 + (1 - exp(-k t/eta2))/k)``.

    After unloading at ``t_off`` the Kelvin-Voigt part recovers and the
    residual strain ``sigma0 t_off / eta1`` of the series dashpot remains.

    Args:
        t: Times (any shape).
        sigma0: Applied stress from ``t = 0``.
        k: Kelvin-Voigt spring.
        eta1: Series dashpot.
        eta2: Kelvin-Voigt dashpot.
        t_off: Unloading time (``> 0``), or ``None``.

    Returns:
        Strain at ``t``.
    """
    k = check_positive("k", k)
    eta1 = check_positive("eta1", eta1)
    eta2 = check_positive("eta2", eta2)
    compliance = CreepCompliance(j0=0.0, weights=(1.0 / eta1, 1.0 / eta2), rates=(0.0, k / eta2))
    return _with_recovery(compliance, t, check_finite("sigma0", sigma0), t_off)
