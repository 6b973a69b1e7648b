"""The scalar coefficients of one time step: the Maxwell branches' exponential factors
and the dashpot's rate formula (BDF1, BDF2, or the fixed-leading-coefficient BDF2 of
adaptive and frozen grids)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["dashpot_rate", "relaxation_factors"]


def relaxation_factors(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Decay e^{-x} and increment weight g(x) = (1 − e^{-x})/x, accurate for all x ≥ 0."""
    x = np.asarray(x, dtype=float)
    decay = np.exp(-x)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(x > 0.0, -np.expm1(-x) / np.where(x > 0.0, x, 1.0), 1.0)
    return decay, g


def dashpot_rate(dt: float, restart: bool, dt_prev: float | None, dt_prev2: float | None,
                 fixed_leading: bool, has_dashpot: bool) -> tuple[float, float, float, int]:
    """(a, c, c₂, order) of the rate ε̇ ≈ a (ε − εⁿ) + c (εⁿ⁻¹ − εⁿ) + c₂ (εⁿ⁻² − εⁿ).

    Without a dashpot, or at a restart (after a jump, at the first step), the one-step
    rate 1/Δt; on uniform-step grids BDF2 on the last two steps (up to a step ratio of
    2.4, beyond which BDF2 loses zero-stability); with ``fixed_leading`` the
    fixed-leading-coefficient BDF2 (a = 3/(2Δt) on any grid, second order with three
    states). ``order`` is the formula's order (0 without a dashpot).
    """
    a_rate, c_rate, c2_rate = 1.0 / dt if dt > 0 else math.inf, 0.0, 0.0
    order = 1 if has_dashpot else 0
    if not has_dashpot or restart or dt_prev is None or dt_prev <= 0:
        return a_rate, c_rate, c2_rate, order
    if fixed_leading:
        a_rate = 1.5 / dt
        if dt_prev2 is not None and dt_prev2 > 0:
            h1, h2 = dt_prev, dt_prev2
            c_rate = dt * (h1 + h2 - dt) / (h1 * h2) / (2.0 * dt)
            c2_rate = dt * (dt - h1) / ((h1 + h2) * h2) / (2.0 * dt)
            return a_rate, c_rate, c2_rate, 2
        # two states: the linear predictor (second order when Δt = Δt_{n−1})
        c_rate = dt / dt_prev / (2.0 * dt)
        return a_rate, c_rate, c2_rate, 2 if dt == dt_prev else 1
    w = dt / dt_prev
    if w <= 2.4:
        a_rate = (1.0 + 2.0 * w) / (dt * (1.0 + w))
        c_rate = w * w / (dt * (1.0 + w))
        order = 2
    return a_rate, c_rate, c2_rate, order
