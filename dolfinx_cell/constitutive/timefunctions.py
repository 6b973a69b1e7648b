"""Scalar time histories: a function of time with its breakpoints, and the usual shapes.

A :class:`TimeFunction` is a plain scalar function of time with known breakpoints
(where it has a kink or a jump). Loads, walls and remodeling parameters use it for their
histories; :mod:`dolfinx_cell.constitutive.fields` builds space-time fields on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["PiecewiseLinear", "TimeFunction", "delayed_ramp", "load_step", "ramp", "step"]


@dataclass(frozen=True)
class TimeFunction:
    """A scalar function of time f(t) with its breakpoints.

    ``breakpoints`` are the times where f has a kink or a jump; a time grid that steps
    exactly onto them keeps the schemes at their full order. ``jumps`` is the subset
    where f is discontinuous; there f(t) is the value just after the jump.
    """

    func: Callable[[float], float]  # t -> value, right-continuous at jumps
    breakpoints: tuple[float, ...] = ()  # kinks and jumps
    jumps: tuple[float, ...] = ()  # discontinuities (subset of breakpoints)
    label: str = ""  # description for output

    def __call__(self, t: float) -> float:
        return float(self.func(t))

    def left(self, t: float) -> float:
        """Value just before ``t`` (differs from ``self(t)`` only at a jump)."""
        if t in self.jumps:
            return float(self.func(math.nextafter(t, -math.inf)))
        return self(t)


@dataclass(frozen=True)
class PiecewiseLinear(TimeFunction):
    """Linear interpolation between (time, value) pairs, constant outside."""

    @classmethod
    def of(cls, times: Sequence[float], values: Sequence[float]) -> PiecewiseLinear:
        ts = np.asarray(times, dtype=float)
        vs = np.asarray(values, dtype=float)
        if ts.ndim != 1 or ts.shape != vs.shape or len(ts) < 1:
            raise ValueError("PiecewiseLinear: times and values must be 1D of equal length >= 1")
        if np.any(np.diff(ts) < 0):
            raise ValueError(f"PiecewiseLinear: times must be non-decreasing, got {list(ts)}")
        jumps = tuple(float(a) for a, b in zip(ts[:-1], ts[1:]) if a == b)

        def f(t: float) -> float:
            # right-continuous at repeated times: take the last value given at t
            idx = np.searchsorted(ts, t, side="right")
            if idx == 0:
                return float(vs[0])
            if idx == len(ts):
                return float(vs[-1])
            t0, t1 = ts[idx - 1], ts[idx]
            return float(vs[idx - 1] + (vs[idx] - vs[idx - 1]) * (t - t0) / (t1 - t0))

        return cls(f, tuple(float(t) for t in np.unique(ts)), jumps, "piecewise-linear")


def step(t_on: float = 0.0, t_off: float | None = None, value: float = 1.0) -> TimeFunction:
    """``value`` from ``t_on`` (inclusive) until ``t_off`` (exclusive), 0 otherwise."""
    bps = (t_on,) if t_off is None else (t_on, t_off)

    def f(t: float) -> float:
        return value if (t >= t_on and (t_off is None or t < t_off)) else 0.0

    return TimeFunction(f, bps, bps, f"step({t_on}, {t_off})")


def ramp(t0: float, t1: float, v0: float = 0.0, v1: float = 1.0) -> TimeFunction:
    """Hold ``v0`` until t0, linear to ``v1`` at t1, then hold."""
    if not t1 > t0:
        raise ValueError(f"ramp: t1 must be > t0, got t0={t0}, t1={t1}")
    return PiecewiseLinear.of([t0, t1], [v0, v1])


def delayed_ramp(v_initial: float, v_final: float, tau1: float, tau2: float) -> TimeFunction:
    """Thesis eq. 85: hold ``v_initial`` until τ1, ramp linearly over τ2 to ``v_final``."""
    if tau1 < 0 or not tau2 > 0:
        raise ValueError(f"delayed_ramp: need tau1 >= 0 and tau2 > 0, got {tau1}, {tau2}")
    return PiecewiseLinear.of([tau1, tau1 + tau2], [v_initial, v_final])


def load_step(t_on: float, t_off: float | None, dt: float, l_step: int = 1) -> TimeFunction:
    """The thesis's load step (sect. 3.2.5.1): the load rises linearly over ``l_step`` steps.

    ``l_step = 0`` is an ideal jump; ``l_step = 1`` (the thesis's value) reaches full
    load one step Δt after ``t_on``. Unloading, if ``t_off`` is given, mirrors it.
    """
    if l_step < 0:
        raise ValueError(f"load_step: l_step must be >= 0, got l_step={l_step}")
    if l_step == 0:
        return step(t_on, t_off)
    rise = l_step * dt
    ts = [t_on, t_on + rise]
    vs = [0.0, 1.0]
    if t_off is not None:
        ts += [t_off, t_off + rise]
        vs += [1.0, 0.0]
    return PiecewiseLinear.of(ts, vs)
