"""The generalized-Maxwell law: the one representation every material of the package uses.

An equilibrium spring of modulus ``E_inf`` (≥ 0), N Maxwell branches (modulus µ_j,
relaxation time τ_j) and an optional parallel dashpot ``eta_inf``, all sharing one Poisson
ratio ν (thesis eq. 36/69). The moduli are Young's-type moduli, so a uniaxial bar obeys
the 1D model with the same numbers. The constructors of the classical models are in
:mod:`dolfinx_cell.constitutive.materials`, the series reduction in
:mod:`dolfinx_cell.constitutive.series`.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any, Union

from ..validation import check_nu, check_positive
from .fields import Field, as_field

__all__ = ["Branch", "GeneralizedMaxwell", "Param", "check_param", "is_zero"]

#: A material parameter: a positive number or a field of space and time.
Param = Union[float, Field]


def check_param(name: str, value: Any, allow_zero: bool = False) -> None:
    """Check a number (finite, > 0 or >= 0) or a field (its lower bound) named ``name``."""
    if isinstance(value, numbers.Real):
        check_positive(name, value, allow_zero)
    elif isinstance(value, Field):
        low = value.positive_bound()
        if low is not None and (low < 0 or (low == 0 and not allow_zero)):
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(
                f"{name} must be {bound} everywhere, got a field whose minimum is {low}"
            )
    else:
        raise TypeError(f"{name} must be a number or a Field, got {type(value).__name__}")


@dataclass(frozen=True)
class Branch:
    """One Maxwell branch: a spring µ in series with a dashpot η = µ τ."""

    modulus: Param  # spring modulus µ_j (Young's-type)
    tau: Param  # relaxation time τ_j = η_j / µ_j

    def validate(self, index: int) -> None:
        check_param(f"branches[{index}].modulus", self.modulus)
        check_param(f"branches[{index}].tau", self.tau)


@dataclass(frozen=True)
class GeneralizedMaxwell:
    """µ∞ spring ∥ N Maxwell branches ∥ η∞ dashpot, all with Poisson ratio ν."""

    nu: float  # Poisson ratio shared by every part
    E_inf: Param = 0.0  # equilibrium (long-time) modulus; 0 for a fluid
    branches: tuple[Branch, ...] = ()  # Maxwell branches
    eta_inf: Param = 0.0  # parallel dashpot viscosity (Kelvin–Voigt part); 0 for none
    name: str = "generalized-maxwell"  # label for output
    extra: dict = field(default_factory=dict, compare=False)  # the model's physical parameters
    # (a, b): the springs carry the branch stresses times 1 + a/b, plus σ∞ (3pF: (η2, η1));
    # None: the springs carry σ∞ + Σ h_j (see :mod:`dolfinx_cell.discrete.observables`)
    spring_ratio: tuple[Param, Param] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        check_nu(self.nu)
        check_param("E_inf", self.E_inf, allow_zero=True)
        check_param("eta_inf", self.eta_inf, allow_zero=True)
        for i, b in enumerate(self.branches):
            b.validate(i)
        if is_zero(self.E_inf) and not self.branches and is_zero(self.eta_inf):
            raise ValueError(
                "the material has no stiffness: E_inf, branches and eta_inf are all 0"
            )

    @property
    def has_history(self) -> bool:
        """Whether internal stress variables are needed (any Maxwell branch)."""
        return bool(self.branches)

    @property
    def has_dashpot(self) -> bool:
        """Whether a parallel dashpot is present."""
        return not is_zero(self.eta_inf)

    @property
    def is_elastic(self) -> bool:
        """True when the response does not depend on time."""
        return not self.has_history and not self.has_dashpot

    def parameters(self) -> dict[str, Param]:
        """All parameters by name: ``E_inf``, ``eta_inf``, ``E_<j>``, ``tau_<j>``."""
        out: dict[str, Param] = {"E_inf": self.E_inf, "eta_inf": self.eta_inf}
        for j, b in enumerate(self.branches):
            out[f"E_{j}"] = b.modulus
            out[f"tau_{j}"] = b.tau
        return out

    @property
    def time_dependent(self) -> bool:
        """Whether any parameter changes in time (remodeling)."""
        return any(as_field(p).time_dependent for p in self.parameters().values())


def is_zero(p: Param) -> bool:
    return isinstance(p, numbers.Real) and p == 0
