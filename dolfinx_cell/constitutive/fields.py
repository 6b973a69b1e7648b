"""Parameter fields of space and time, and scalar time histories.

A :class:`Field` is a lazy description of a scalar parameter: a constant, a value per
region, a radial cortex-to-cytoplasm profile, or any of these scaled by a
:class:`TimeFunction` (remodeling). ``Field.build(ctx)`` turns it into a UFL expression
on a particular mesh; time enters through constants that ``ctx.update(t)`` sets, so one
compiled expression serves every step. The solver samples the expressions at the
quadrature points of the ``dx`` measure, never at nodes.

A :class:`TimeFunction` is a plain scalar function of time with known breakpoints
(where it has a kink or a jump). Loads use the same class for their histories.
"""

from __future__ import annotations

import abc
import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

__all__ = [
    "Constant",
    "Field",
    "FieldContext",
    "PiecewiseLinear",
    "RadialProfile",
    "Regionwise",
    "Scaled",
    "TimeFunction",
    "as_field",
    "delayed_ramp",
    "load_step",
    "ramp",
    "step",
]


# --------------------------------------------------------------------------- time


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


# --------------------------------------------------------------------------- space


@dataclass
class FieldContext:
    """Where fields are built: a mesh, its region tags and the time constants."""

    mesh: Any  # dolfinx mesh
    cell_tags: Any = None  # MeshTags of the regions, or None
    regions: dict[str, int] = field(default_factory=dict)  # region name -> tag
    _updaters: list = field(default_factory=list, repr=False)  # (Constant, TimeFunction)
    _indicators: dict = field(default_factory=dict, repr=False)

    @property
    def x(self) -> Any:
        return ufl.SpatialCoordinate(self.mesh)

    def time_constant(self, fn: TimeFunction) -> Any:
        """A Constant that :meth:`update` keeps equal to fn(t)."""
        c = fem.Constant(self.mesh, PETSc.ScalarType(fn(0.0)))
        self._updaters.append((c, fn))
        return c

    def sampler(self, f: Field, rule: Any) -> Callable[[float], np.ndarray]:
        """A function t -> values of ``f`` at the quadrature points of ``rule``.

        A spatially uniform field gives an array of one value (it broadcasts); any other
        is compiled once and evaluated at every quadrature point of every local cell.
        """
        if f.uniform:
            return lambda t: np.array([f.value(t)])
        compiled = rule.compile(f.build(self))

        def sample(t: float) -> np.ndarray:
            self.update(t)
            return compiled().reshape(-1)

        return sample

    def update(self, t: float) -> None:
        """Set every time-dependent constant to its value at ``t``."""
        for c, fn in self._updaters:
            c.value = fn(t)

    def indicator(self, name: str) -> Any:
        """DG0 function equal to 1 on region ``name`` and 0 elsewhere."""
        if name not in self._indicators:
            if self.cell_tags is None or name not in self.regions:
                raise ValueError(
                    f"unknown region {name!r}; the mesh has regions {sorted(self.regions)}"
                )
            from .. import compat

            V0 = compat.create_scalar_space(self.mesh, "DG", 0)
            ind = fem.Function(V0, name=f"in_{name}")
            cells = self.cell_tags.find(self.regions[name])
            dofs = np.asarray([V0.dofmap.cell_dofs(c)[0] for c in cells], dtype=np.int32)
            ind.x.array[dofs] = 1.0
            ind.x.scatter_forward()
            self._indicators[name] = ind
        return self._indicators[name]


class Field(abc.ABC):
    """A scalar parameter as a lazy expression of position and time."""

    #: True when the value changes in time.
    time_dependent: bool = False
    #: True when the value is the same everywhere in space (then :meth:`value` works).
    uniform: bool = False

    def value(self, t: float) -> float:
        """The value at time ``t`` of a spatially uniform field."""
        raise TypeError(f"{type(self).__name__} varies in space; it has no single value")

    def histories(self) -> list[TimeFunction]:
        """The time histories this field depends on."""
        return []

    @abc.abstractmethod
    def build(self, ctx: FieldContext) -> Any:
        """The UFL expression of this field on ``ctx.mesh``."""

    def positive_bound(self) -> float | None:
        """A lower bound of the field if known (used to validate), else None."""
        return None

    def __mul__(self, other: Any) -> Field:
        return _Binary("*", self, as_field(other))

    __rmul__ = __mul__

    def __add__(self, other: Any) -> Field:
        return _Binary("+", self, as_field(other))

    __radd__ = __add__

    def __truediv__(self, other: Any) -> Field:
        return _Binary("/", self, as_field(other))

    def __rtruediv__(self, other: Any) -> Field:
        return _Binary("/", as_field(other), self)


@dataclass(frozen=True, eq=False)
class Constant(Field):
    """A constant value."""

    constant: float

    uniform = True

    def value(self, t: float) -> float:
        return float(self.constant)

    def build(self, ctx: FieldContext) -> Any:
        return ufl.as_ufl(float(self.constant))

    def positive_bound(self) -> float | None:
        return float(self.constant)


@dataclass(frozen=True, eq=False)
class _Binary(Field):
    op: str
    a: Field
    b: Field

    @property
    def time_dependent(self) -> bool:  # type: ignore[override]
        return self.a.time_dependent or self.b.time_dependent

    @property
    def uniform(self) -> bool:  # type: ignore[override]
        return self.a.uniform and self.b.uniform

    def histories(self) -> list[TimeFunction]:
        return self.a.histories() + self.b.histories()

    @staticmethod
    def _apply(op: str, a: Any, b: Any) -> Any:
        return a * b if op == "*" else a + b if op == "+" else a / b

    def value(self, t: float) -> float:
        return float(self._apply(self.op, self.a.value(t), self.b.value(t)))

    def build(self, ctx: FieldContext) -> Any:
        return self._apply(self.op, self.a.build(ctx), self.b.build(ctx))


@dataclass(frozen=True, eq=False)
class Scaled(Field):
    """``base`` multiplied by a time history: a remodeling parameter."""

    base: Field  # the field at reference time
    history: TimeFunction  # dimensionless factor of time

    time_dependent = True

    @property
    def uniform(self) -> bool:  # type: ignore[override]
        return self.base.uniform

    def value(self, t: float) -> float:
        return self.base.value(t) * self.history(t)

    def histories(self) -> list[TimeFunction]:
        return self.base.histories() + [self.history]

    def build(self, ctx: FieldContext) -> Any:
        return self.base.build(ctx) * ctx.time_constant(self.history)


@dataclass(frozen=True, eq=False)
class Regionwise(Field):
    """A value per named region of the mesh (cortex, cytoplasm, nucleus...)."""

    values: dict  # region name -> number or Field

    @property
    def time_dependent(self) -> bool:  # type: ignore[override]
        return any(as_field(v).time_dependent for v in self.values.values())

    def histories(self) -> list[TimeFunction]:
        return [h for v in self.values.values() for h in as_field(v).histories()]

    def positive_bound(self) -> float | None:
        lows = [as_field(v).positive_bound() for v in self.values.values()]
        return None if any(low is None for low in lows) else min(lows)  # type: ignore[type-var]

    def build(self, ctx: FieldContext) -> Any:
        terms = [ctx.indicator(k) * as_field(v).build(ctx) for k, v in self.values.items()]
        return sum(terms[1:], terms[0])


@dataclass(frozen=True, eq=False)
class RadialProfile(Field):
    """Cortex-to-cytoplasm profile of the polar radius ρ = |x − center| / radius.

    value(ρ) = cyto + (cortex − cyto) · w(ρ), with w = 1 for ρ ≥ ρc and, for ρ < ρc,
    ``exp``: w = e^{−α(ρc−ρ)/ρc} (thesis eq. 80–83; the viscosities follow the same
    formula written the other way round); ``linear``: w = 1 − (1 − e^{−α})(ρc−ρ)/ρc,
    which meets the exponential at ρ = 0 and ρc; ``log``: w = 1 − (1 − e^{−α})
    ln(1 + (e − 1)(ρc−ρ)/ρc), with the same end values. The thesis does not state its
    linear and logarithmic forms; these are this package's choice, documented here.
    """

    cortex: float  # value for ρ >= ρc
    cyto: float  # asymptotic cytoplasm value (reached at ρ = 0 only as α → ∞)
    rho_c: float  # 1 - cortical thickness fraction
    alpha: float = 2.5  # steepness α of the transition
    form: str = "exp"  # exp | linear | log
    radius: float = 1.0  # cell radius that scales ρ
    center: tuple[float, float] = (0.0, 0.0)  # sphere centre in (r, z)

    def __post_init__(self) -> None:
        if self.form not in ("exp", "linear", "log"):
            raise ValueError(f"profile form must be exp, linear or log, got form={self.form!r}")
        if not 0.0 < self.rho_c < 1.0:
            raise ValueError(f"rho_c must lie in (0, 1), got rho_c={self.rho_c}")
        if self.alpha < 0:
            raise ValueError(f"alpha must be >= 0, got alpha={self.alpha}")

    def weight(self, rho: Any, lib: Any = np) -> Any:
        """w(ρ) evaluated with ``lib`` (numpy for plots and tests)."""
        s = (self.rho_c - rho) / self.rho_c
        if self.form == "exp":
            w = lib.exp(-self.alpha * s)
        elif self.form == "linear":
            w = 1.0 - (1.0 - math.exp(-self.alpha)) * s
        else:
            log = ufl.ln if lib is ufl else np.log
            w = 1.0 - (1.0 - math.exp(-self.alpha)) * log(1.0 + (math.e - 1.0) * s)
        return w

    def evaluate(self, rho: np.ndarray) -> np.ndarray:
        """The profile at polar radii ``rho`` (numpy)."""
        rho = np.asarray(rho, dtype=float)
        w = np.where(rho < self.rho_c, self.weight(np.minimum(rho, self.rho_c)), 1.0)
        return self.cyto + (self.cortex - self.cyto) * w

    def build(self, ctx: FieldContext) -> Any:
        x = ctx.x
        rho = ufl.sqrt((x[0] - self.center[0]) ** 2 + (x[1] - self.center[1]) ** 2) / self.radius
        w = ufl.conditional(ufl.lt(rho, self.rho_c), self.weight(rho, ufl), 1.0)
        return self.cyto + (self.cortex - self.cyto) * w

    def positive_bound(self) -> float | None:
        return min(self.cortex, self.cyto)


def as_field(value: Any) -> Field:
    """Wrap a number as a :class:`Constant`; pass a Field through."""
    if isinstance(value, Field):
        return value
    if isinstance(value, numbers.Real):
        return Constant(float(value))
    raise TypeError(f"expected a number or a Field, got {type(value).__name__}")
