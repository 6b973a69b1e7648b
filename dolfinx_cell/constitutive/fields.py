"""Parameter fields of space and time, and scalar time histories.

A :class:`Field` is a lazy description of a scalar parameter: a constant, a value per
region, a radial cortex-to-cytoplasm profile, or any of these scaled by a
:class:`TimeFunction` (remodeling). ``Field.build(ctx)`` turns it into a UFL expression
on a particular mesh; time enters through constants that ``ctx.update(t)`` sets, so one
compiled expression serves every step. The solver samples the expressions at the
quadrature points of the ``dx`` measure, never at nodes.

Every kind accepts constant values: an expression that reduces to a bare number (UFL
folds ``c + 0·w`` to ``c``, which has no mesh) is sampled as that number, and
:meth:`FieldContext.expression` gives it the mesh for an output field.

The time histories (:class:`TimeFunction` and its shapes) live in
:mod:`dolfinx_cell.constitutive.timefunctions` and are re-exported here.
"""

from __future__ import annotations

import abc
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc
from ufl.domain import extract_domains

from .timefunctions import PiecewiseLinear, TimeFunction, delayed_ramp, load_step, ramp, step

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

    def number(self, value: float) -> Any:
        """A Constant of the mesh holding ``value``. A field's numbers enter its compiled
        expression as data, not as literals, so one kernel serves every value (a fit's
        trial parameters, a parameter sweep) instead of one compile per value."""
        return fem.Constant(self.mesh, PETSc.ScalarType(value))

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
        expr = f.build(self)
        number = _number(expr)
        if number is not None:  # reduced to a number (e.g. equal values per region)
            return lambda t: np.array([number])
        compiled = rule.compile(expr)

        def sample(t: float) -> np.ndarray:
            self.update(t)
            return compiled().reshape(-1)

        return sample

    def expression(self, f: Any) -> Any:
        """``f.build(self)`` (f a Field or a number), a Constant of the mesh if that is a
        bare number: forms accept one, an Expression compiled on its own cannot."""
        f = as_field(f)
        if f.uniform and not f.time_dependent:  # one value: a Constant, nothing to compile
            return self.number(f.value(0.0))
        expr = f.build(self)
        number = _number(expr)
        if number is None:
            return expr
        return fem.Constant(self.mesh, PETSc.ScalarType(number))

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


def _number(expr: Any) -> float | None:
    """The value of a UFL expression that is a bare number (no mesh), else None."""
    if extract_domains(expr):
        return None
    return float(expr)  # a domain-less scalar: literals only (time constants carry the mesh)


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
        return ctx.number(float(self.constant))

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

    @property
    def uniform(self) -> bool:  # type: ignore[override]
        """Equal values, or α = 0 (w = 1 in every form): the cortex value holds everywhere."""
        return self.cortex == self.cyto or self.alpha == 0.0

    def value(self, t: float) -> float:
        if not self.uniform:
            return super().value(t)
        return float(self.cortex)

    def __post_init__(self) -> None:
        if self.form not in ("exp", "linear", "log"):
            raise ValueError(f"profile form must be exp, linear or log, got form={self.form!r}")
        if not 0.0 < self.rho_c < 1.0:
            raise ValueError(f"rho_c must lie in (0, 1), got rho_c={self.rho_c}")
        if self.alpha < 0:
            raise ValueError(f"alpha must be >= 0, got alpha={self.alpha}")

    def weight(self, rho: Any, lib: Any = np, alpha: Any = None, rho_c: Any = None) -> Any:
        """w(ρ) evaluated with ``lib`` (numpy for plots and tests, ufl for the solver,
        which passes ``alpha`` and ``rho_c`` as Constants)."""
        alpha = self.alpha if alpha is None else alpha
        rho_c = self.rho_c if rho_c is None else rho_c
        s = (rho_c - rho) / rho_c
        if self.form == "exp":
            w = lib.exp(-alpha * s)
        elif self.form == "linear":
            w = 1.0 - (1.0 - lib.exp(-alpha)) * s
        else:
            log = ufl.ln if lib is ufl else np.log
            w = 1.0 - (1.0 - lib.exp(-alpha)) * log(1.0 + (math.e - 1.0) * s)
        return w

    def evaluate(self, rho: np.ndarray) -> np.ndarray:
        """The profile at polar radii ``rho`` (numpy)."""
        rho = np.asarray(rho, dtype=float)
        w = np.where(rho < self.rho_c, self.weight(np.minimum(rho, self.rho_c)), 1.0)
        return self.cyto + (self.cortex - self.cyto) * w

    def build(self, ctx: FieldContext) -> Any:
        x, c = ctx.x, ctx.number
        cortex, cyto, rho_c, alpha = c(self.cortex), c(self.cyto), c(self.rho_c), c(self.alpha)
        dr, dz = x[0] - c(self.center[0]), x[1] - c(self.center[1])
        rho = ufl.sqrt(dr**2 + dz**2) / c(self.radius)
        w = ufl.conditional(ufl.lt(rho, rho_c), self.weight(rho, ufl, alpha, rho_c), 1.0)
        return cyto + (cortex - cyto) * w

    def positive_bound(self) -> float | None:
        return min(self.cortex, self.cyto)


def as_field(value: Any) -> Field:
    """Wrap a number as a :class:`Constant`; pass a Field through."""
    if isinstance(value, Field):
        return value
    if isinstance(value, numbers.Real):
        return Constant(float(value))
    raise TypeError(f"expected a number or a Field, got {type(value).__name__}")
