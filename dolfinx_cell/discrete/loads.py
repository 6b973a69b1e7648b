"""Loads and constraints of a scene.

Loads are surface tractions on named boundaries, each a spatial profile (a UFL
expression of position, or a number) times a
:class:`~dolfinx_cell.constitutive.fields.TimeFunction`.
Constraints are zero-displacement symmetry conditions on named boundaries.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Union

import ufl

from ..constitutive.fields import TimeFunction, step

__all__ = ["NormalTraction", "Symmetry", "cos_power_profile"]

#: A spatial profile: a number, or a function of the SpatialCoordinate returning UFL.
Profile = Union[float, Callable[[Any], Any]]

_ALWAYS = step(0.0)


def _profile(p: Profile, x: Any) -> Any:
    return p(x) if callable(p) else ufl.as_ufl(float(p))


@dataclass(frozen=True)
class NormalTraction:
    """Traction t = magnitude(x) · history(t) · n along the outward normal n.

    Positive magnitude pulls outwards (tension); a pressure p pushing on the surface is
    ``magnitude = -p``.

    Where the configuration changes (finite strain, the updated mesh), a *follower* load
    (the default) acts on the deformed surface with its current normal and area, as a
    pressure does; a *dead* one (``follower=False``) keeps its reference normal and its
    force per reference area (a force fixed at its initial value). In small strain both
    are the same load.
    """

    boundaries: tuple[str, ...]  # names of the loaded boundaries
    magnitude: Profile = 1.0  # spatial profile (Pa or nondimensional)
    history: TimeFunction = _ALWAYS  # dimensionless factor of time
    label: str = "normal traction"  # for output
    follower: bool = True  # follows the deformed surface (else dead, per reference area)

    def traction(self, x: Any, n: Any) -> Any:
        """The traction vector at unit history."""
        return _profile(self.magnitude, x) * n


@dataclass(frozen=True)
class Symmetry:
    """u[component] = 0 on a boundary: the axis (component 0) or a symmetry plane."""

    boundary: str  # name of the boundary
    component: int  # 0 = u_r, 1 = u_z


def cos_power_profile(sigma0: float, n: int, center: tuple[float, float] = (0.0, 0.0)):
    """σ0 cosⁿθ, with θ the polar angle from the z axis about ``center`` (thesis eq. 84)."""

    def profile(x: Any) -> Any:
        dz = x[1] - center[1]
        dr = x[0] - center[0]
        c = dz / ufl.sqrt(dr * dr + dz * dz)
        return sigma0 * c**n if n > 0 else ufl.as_ufl(float(sigma0))

    return profile
