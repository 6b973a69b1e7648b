"""Exact reduction of viscoelastic elements in series to one generalized-Maxwell law.

A generalized-Maxwell element has the operational (Laplace-domain) modulus

    Q(s) = µ∞ + η∞ s + Σ_j µ_j s τ_j / (1 + s τ_j),

and elements in series add compliances: 1/Q(s) = Σ_i 1/Q_i(s) =: C(s). The result is
again of generalized-Maxwell form; its relaxation rates are the zeros p_k < 0 of C and
its branch moduli follow from the residues, µ_k = 1 / (p_k C'(p_k)), τ_k = −1/p_k.

The zeros are located without polynomial arithmetic (whose coefficients would span
the square of the modulus range): on the negative real axis every Q_i is increasing
between its poles −1/τ_j, so every 1/Q_i and C are decreasing between their poles, and
C has exactly one zero between consecutive poles (the zeros of the Q_i), plus one to
the left of them when no element has a dashpot. Each zero is bracketed and found by
Brent's method in log(−s), and Q and C are evaluated from the element parameters
directly, so the reduction is accurate to round-off over any range of time scales.
A reconstruction check compares the reduced Q with 1/C at the relaxation rates and
warns (:class:`ConditioningWarning`) if they disagree beyond 1e-8 (on the positive real
axis, where every Q is smooth and positive).
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq

from .fields import Field
from .maxwell import Branch, GeneralizedMaxwell

__all__ = ["ConditioningWarning", "ElementQ", "in_series", "operational_modulus"]


class ConditioningWarning(UserWarning):
    """A computation lost accuracy because of an extreme ratio of parameters."""


def _number(name: str, p: object) -> float:
    if isinstance(p, numbers.Real):
        return float(p)
    if isinstance(p, Field) and p.uniform and not p.time_dependent:
        return float(p.value(0.0))
    raise ValueError(f"in_series needs constant parameters, got {name}={p!r}")


class ElementQ:
    """Q(s), Q'(s) and the real zeros of one constant-parameter element."""

    def __init__(self, law: GeneralizedMaxwell):
        self.E_inf = _number("E_inf", law.E_inf)
        self.eta_inf = _number("eta_inf", law.eta_inf)
        merged: dict[float, float] = {}
        for j, b in enumerate(law.branches):
            tau = _number(f"branches[{j}].tau", b.tau)
            merged[tau] = merged.get(tau, 0.0) + _number(f"branches[{j}].modulus", b.modulus)
        self.tau = np.array(sorted(merged), dtype=float)
        self.mu = np.array([merged[t] for t in self.tau], dtype=float)

    def q(self, s: float) -> float:
        st = s * self.tau
        return self.E_inf + self.eta_inf * s + float(np.sum(self.mu * st / (1.0 + st)))

    def dq(self, s: float) -> float:
        return self.eta_inf + float(np.sum(self.mu * self.tau / (1.0 + s * self.tau) ** 2))

    def zeros(self) -> list[float]:
        """The zeros of Q on (−∞, 0], ascending (0 included for a fluid)."""
        poles = sorted(-1.0 / self.tau)  # ascending: most negative first
        out: list[float] = []
        intervals = list(zip(poles[:-1], poles[1:]))
        if self.eta_inf > 0:
            intervals.insert(0, (-math.inf, poles[0] if poles else 0.0))
        if poles:
            intervals.append((poles[-1], 0.0))
        for a, b in intervals:
            if b == 0.0 and self.E_inf == 0.0:
                out.append(0.0)
                continue
            if not poles and a == -math.inf:  # Kelvin–Voigt: one zero, in closed form
                out.append(-self.E_inf / self.eta_inf)
                continue
            out.append(_root(self.q, a, b, increasing=True))
        return out


def _root(f, a: float, b: float, increasing: bool) -> float:
    """The single zero of a monotone ``f`` on the open interval (a, b), a < b ≤ 0.

    Searches in u = log(−s); infinite or zero ends are replaced by far points.
    """
    sign = 1.0 if increasing else -1.0
    lo = math.log(-b) if b < 0 else None  # u of the right end (small |s|)
    hi = math.log(-a) if a > -math.inf else None  # u of the left end (large |s|)
    g = lambda u: sign * f(-math.exp(u))  # noqa: E731 - increasing in s = decreasing in u
    # g(u) decreases in u (s more negative); find u_l with g > 0 and u_h with g < 0.
    step = 1e-12
    if lo is None:
        u_l = (hi if hi is not None else 0.0) - 1.0
        while g(u_l) <= 0:
            u_l -= 2.0 * (1.0 + abs(u_l))
            if u_l < -800:
                raise ArithmeticError("in_series: no sign change found toward s = 0")
    else:
        u_l = lo + step * max(1.0, abs(lo))
    if hi is None:
        u_h = u_l + 1.0
        while g(u_h) >= 0:
            u_h += 2.0 * (1.0 + abs(u_h))
            if u_h > 800:
                raise ArithmeticError("in_series: no sign change found toward s = -inf")
    else:
        u_h = hi - step * max(1.0, abs(hi))
    if not (g(u_l) > 0 > g(u_h)):
        raise ArithmeticError("in_series: a zero is within round-off of a pole")
    u = brentq(g, u_l, u_h, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=500)
    return -math.exp(u)


def operational_modulus(law: GeneralizedMaxwell, s: np.ndarray) -> np.ndarray:
    """Q(s) of a constant-parameter law at the (real or complex) values ``s``."""
    e = ElementQ(law)
    s = np.asarray(s)
    out = e.E_inf + e.eta_inf * s
    for m, t in zip(e.mu, e.tau):
        out = out + m * s * t / (1.0 + s * t)
    return out


def in_series(*laws: GeneralizedMaxwell, check_tol: float = 1e-8) -> GeneralizedMaxwell:
    """One generalized-Maxwell law equivalent to ``laws`` in series (exact).

    Args:
        laws: elements with constant parameters and a common Poisson ratio.
        check_tol: relative mismatch of the reconstructed Q above which a
            :class:`ConditioningWarning` is issued.

    Returns:
        The law with the series relaxation function (named ``"series"``).

    Raises:
        ValueError: no laws, different Poisson ratios, or non-constant parameters.
    """
    if not laws:
        raise ValueError("in_series needs at least one law")
    nu = laws[0].nu
    for i, law in enumerate(laws):
        if law.nu != nu:
            raise ValueError(
                f"in_series: all laws need one Poisson ratio, got laws[{i}].nu={law.nu}"
            )
    elems = [ElementQ(law) for law in laws]

    def C(s: float) -> float:
        return sum(1.0 / e.q(s) for e in elems)

    def dC(s: float) -> float:
        return -sum(e.dq(s) / e.q(s) ** 2 for e in elems)

    poles = sorted({z for e in elems for z in e.zeros()})  # poles of C on (−∞, 0]
    intervals = list(zip(poles[:-1], poles[1:]))
    all_dashpots = all(e.eta_inf > 0 for e in elems)
    if not all_dashpots and poles:
        intervals.insert(0, (-math.inf, poles[0]))
    rates = [_root(C, a, b, increasing=False) for a, b in intervals]
    E_inf = 1.0 / C(0.0) if all(e.E_inf > 0 for e in elems) else 0.0
    eta_inf = 1.0 / sum(1.0 / e.eta_inf for e in elems) if all_dashpots else 0.0
    branches = []
    for p in rates:
        mu = 1.0 / (p * dC(p))
        branches.append(Branch(mu, -1.0 / p))
    out = GeneralizedMaxwell(nu=nu, E_inf=E_inf, branches=tuple(branches), eta_inf=eta_inf,
                             name="series")
    _check(out, C, rates, check_tol)
    return out


def _check(out: GeneralizedMaxwell, C, rates: Sequence[float], tol: float) -> None:
    """Warn if the reduced Q differs from 1/C at positive probe points s = −p_k·{0.1, 1, 10}."""
    probes = [f * -p for p in rates for f in (0.1, 1.0, 10.0)] + [1.0]
    worst = 0.0
    for s in probes:
        ref = 1.0 / C(s)
        got = float(operational_modulus(out, np.array(s)))
        worst = max(worst, abs(got - ref) / max(abs(ref), 1e-300))
    if worst > tol:
        warnings.warn(
            f"in_series: reconstructed modulus differs from the exact series by {worst:.1e} "
            "(parameters too far apart for double precision)",
            ConditioningWarning, stacklevel=3,
        )
