"""The elastic sphere of Appendix 1: normal surface stress σ0 cosⁿθ on a homogeneous sphere.

Modelled as a quarter disk in (r, z) with the axis (u_r = 0) and the equatorial plane
(u_z = 0) as symmetries. Nondimensional: radius 1, shear modulus G (default 1).
The strains are the change of length along the axis (2 u_z(pole) / 2R) and across it
(2 u_r(equator) / 2R), compared with Lur'e's series solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meshes import MeshSpec

from ..analytic.sphere import sphere_solution
from ..loads import NormalTraction, Symmetry, cos_power_profile
from ..materials import elastic
from ..scene import Discretization, Geometry, Outputs, Scene

__all__ = ["SphereParams", "sphere_scene", "sphere_strains"]


@dataclass(frozen=True)
class SphereParams:
    """Parameters of the Appendix 1 benchmark."""

    n: int = 2  # exponent of cosⁿθ; even, >= 0
    nu: float = 0.49  # Poisson ratio
    G: float = 1.0  # shear modulus (nondimensional)
    sigma0: float = 0.1355  # peak normal stress at the pole (σ0/G of Table 4.5)
    radius: float = 1.0  # sphere radius
    h: float = 0.25  # interior mesh size
    h_surface: float | None = 0.05  # mesh size at the surface (None: uniform h)
    degree: int = 2  # Lagrange degree
    order: int = 2  # geometric order (2: curved surface)
    formulation: str = "displacement"  # displacement | mixed

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        if not isinstance(self.n, (int, np.integer)) or self.n < 0 or self.n % 2:
            raise ValueError(f"n must be an even integer >= 0, got n={self.n}")
        if not -1.0 < self.nu < 0.5:
            raise ValueError(f"nu must lie in (-1, 0.5), got nu={self.nu}")
        if not self.G > 0:
            raise ValueError(f"G must be > 0, got G={self.G}")
        if not self.radius > 0:
            raise ValueError(f"radius must be > 0, got radius={self.radius}")

    @property
    def E(self) -> float:
        return 2.0 * self.G * (1.0 + self.nu)


def sphere_scene(p: SphereParams = SphereParams(), outputs: Outputs = Outputs()) -> Scene:
    """The Appendix 1 scene for parameters ``p``."""
    p.validate()
    hs = p.h_surface if p.h_surface is not None and p.h_surface < p.h else None
    return Scene(
        name="sphere",
        geometry=Geometry("quarter_disk", {"radius": p.radius},
                          MeshSpec(h=p.h, h_surface=hs, refine_width=0.5 * p.radius,
                                   order=p.order)),
        material=elastic(p.E, p.nu),
        loads=(NormalTraction(("surface",), cos_power_profile(p.sigma0, p.n), label="σ0 cosⁿθ"),),
        constraints=(Symmetry("axis", 0), Symmetry("equator", 1)),
        discretization=Discretization(degree=p.degree, formulation=p.formulation),
        outputs=outputs,
    )


def sphere_strains(sim, radius: float = 1.0) -> tuple[float, float]:
    """(axial, equatorial) strain: u_z at the pole and u_r at the equator over the radius."""
    vals = sim.point_values(np.array([[0.0, radius], [radius, 0.0]]))
    return float(vals[0, 1] / radius), float(vals[1, 0] / radius)


def analytic_strains(p: SphereParams) -> tuple[float, float]:
    """Lur'e's (axial, equatorial) strains for ``p``."""
    sol = sphere_solution(p.n, p.nu, sigma0=p.sigma0, G=p.G, r0=p.radius)
    return sol.strain_axis, sol.strain_equator
