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
from ..observables import AxisStrains
from ..scene import Discretization, Geometry, Outputs, Scene
from ..validation import check_even_n, check_nu

__all__ = [
    "SphereParams",
    "add_arguments",
    "analytic_strains",
    "main",
    "run_sphere",
    "sphere_scene",
    "sphere_strains",
]


@dataclass(frozen=True)
class SphereParams:
    """Parameters of the Appendix 1 benchmark."""

    n: int = 2  # exponent of cosⁿθ; even, >= 0
    nu: float = 0.49  # Poisson ratio
    G: float = 1.0  # shear modulus (nondimensional)
    sigma0: float = 0.1355  # peak normal stress at the pole (σ0/G of Table 4.5)
    radius: float = 1.0  # sphere radius
    h: float = 0.25  # interior mesh size
    h_surface: float | None = 0.05  # mesh size at the surface (None or >= h: uniform h)
    degree: int = 3  # Lagrange degree (P3 default: see docs/validation.md)
    order: int = 2  # geometric order (2: curved surface)
    formulation: str = "displacement"  # displacement | mixed

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        check_even_n(self.n)
        check_nu(self.nu)
        if not self.G > 0:
            raise ValueError(f"G must be > 0, got G={self.G}")
        if not self.radius > 0:
            raise ValueError(f"radius must be > 0, got radius={self.radius}")
        if not self.sigma0 == self.sigma0:  # NaN
            raise ValueError(f"sigma0 must be a number, got sigma0={self.sigma0}")
        if not 0 < self.h <= self.radius:
            raise ValueError(f"mesh size h must lie in (0, radius={self.radius}], got h={self.h}")
        if self.h_surface is not None and not self.h_surface > 0:
            raise ValueError(f"h_surface must be > 0, got h_surface={self.h_surface}")
        if not isinstance(self.degree, (int, np.integer)) or self.degree < 1:
            raise ValueError(f"degree must be an integer >= 1, got degree={self.degree}")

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
    return AxisStrains(sim, radius)()


def analytic_strains(p: SphereParams) -> tuple[float, float]:
    """Lur'e's (axial, equatorial) strains for ``p``."""
    sol = sphere_solution(p.n, p.nu, sigma0=p.sigma0, G=p.G, r0=p.radius)
    return sol.strain_axis, sol.strain_equator


def run_sphere(p: SphereParams, comm=None, out=None, body=None) -> dict:
    """Solve the sphere for ``p`` and return the JSON-ready summary.

    Args:
        p: parameters (validated before anything is built).
        comm: MPI communicator (default: COMM_WORLD).
        out: folder for ``summary.json`` and ``sphere.xdmf`` (None: write nothing); checked
            for writability before the solve.
        body: a prebuilt mesh (:class:`meshes.TaggedMesh`) to reuse.

    Returns:
        Strains (FE and analytic), relative errors, dofs, timings (s) and versions.
        ``assembly_seconds`` is the matrix plus right-hand-side assembly, ``solve_seconds``
        the linear solve (LU factorization and back-substitution), ``total_seconds``
        mesh + forms (including any JIT) + assembly + solve.
    """
    import time

    from mpi4py import MPI

    from .. import compat
    from ..io import XDMFWriter, check_writable, write_json
    from ..problem import Simulation

    comm = MPI.COMM_WORLD if comm is None else comm
    scene = sphere_scene(p)
    scene.validate()
    folder = check_writable(out, comm) if out is not None else None
    t_start = time.perf_counter()
    sim_class: type = Simulation
    if p.formulation == "mixed":
        from ..mixed import MixedSimulation

        sim_class = MixedSimulation
    sim = sim_class(scene, comm=comm, body=body)
    t0 = time.perf_counter()
    sim.solve_static()
    t_static = time.perf_counter() - t0
    t_total = time.perf_counter() - t_start
    # The assembly share of the static solve, measured by repeating it on the same forms;
    # the factorization and back-substitution are repeated too, so u is unchanged.
    t0 = time.perf_counter()
    sim.solver.assemble_matrix()
    sim.solver.assemble_rhs()
    t_asm = time.perf_counter() - t0
    sim.solver.back_substitute()
    ax, eq = sphere_strains(sim, p.radius)
    aax, aeq = analytic_strains(p)
    result = {
        "scene": "sphere",
        "n": int(p.n),
        "nu": float(p.nu),
        "E": float(p.E),
        "G": float(p.G),
        "sigma0": float(p.sigma0),
        "h": float(p.h),
        "h_surface": None if p.h_surface is None else float(p.h_surface),
        "degree": int(p.degree),
        "formulation": p.formulation,
        "strain_axis": ax,
        "strain_equator": eq,
        "analytic_axis": aax,
        "analytic_equator": aeq,
        "rel_error_axis": abs(ax - aax) / abs(aax),
        "rel_error_equator": abs(eq - aeq) / abs(aeq),
        "dofs": sim.num_dofs(),
        "cells": int(comm.allreduce(sim.mesh.topology.index_map(2).size_local)),
        "assembly_seconds": comm.allreduce(t_asm, op=MPI.MAX),
        "solve_seconds": comm.allreduce(max(t_static - t_asm, 0.0), op=MPI.MAX),
        "total_seconds": comm.allreduce(t_total, op=MPI.MAX),
        "mpi_size": comm.size,
        "dolfinx_version": compat.DOLFINX_VERSION,
    }
    if folder is not None:
        with XDMFWriter(folder / "sphere.xdmf", sim.mesh) as xw:
            xw.write(0.0, sim.u, stress=sim.stress())
        write_json(folder / "summary.json", result, comm)
    return result


def add_arguments(parser) -> None:
    """The sphere's command-line options (``python -m dolfinx_cell sphere --help``)."""
    d = SphereParams()
    parser.add_argument("--n", type=int, default=d.n,
                        help=f"even exponent of cosⁿθ (default {d.n})")
    parser.add_argument("--nu", type=float, default=d.nu, help=f"Poisson ratio (default {d.nu})")
    parser.add_argument("--E", type=float, default=None,
                        help="Young's modulus (default: shear modulus G = 1)")
    parser.add_argument("--sigma0", type=float, default=d.sigma0,
                        help=f"peak normal stress at the pole (default {d.sigma0})")
    parser.add_argument("--h", type=float, default=d.h,
                        help=f"interior mesh size, sphere radius 1 (default {d.h})")
    parser.add_argument("--h-surface", type=float, default=None,
                        help=f"mesh size at the surface (default {d.h_surface}, or h if smaller)")
    parser.add_argument("--degree", type=int, default=d.degree,
                        help=f"Lagrange degree of the displacement (default {d.degree})")
    parser.add_argument("--formulation", default=d.formulation,
                        help="displacement (default) or mixed (Taylor–Hood u–p)")


def params_from_args(args) -> SphereParams:
    """SphereParams from parsed options, validated (ValueError names the bad field)."""
    import math

    if args.E is not None and not (math.isfinite(args.E) and args.E > 0):
        raise ValueError(f"E must be > 0, got E={args.E}")
    check_nu(args.nu)  # before G = E / (2(1 + nu)) is formed
    d = SphereParams()
    if args.h_surface is None:
        hs = d.h_surface
    else:
        if not 0 < args.h_surface <= args.h:
            raise ValueError(
                f"h_surface must lie in (0, h={args.h}], got h_surface={args.h_surface}"
            )
        hs = args.h_surface
    G = d.G if args.E is None else args.E / (2.0 * (1.0 + args.nu))
    p = SphereParams(n=args.n, nu=args.nu, G=G, sigma0=args.sigma0, h=args.h, h_surface=hs,
                     degree=args.degree, formulation=args.formulation)
    p.validate()
    if p.formulation not in ("displacement", "mixed"):
        raise ValueError(
            f"formulation must be 'displacement' or 'mixed', got formulation={p.formulation!r}"
        )
    return p


def main(args) -> dict:
    """Run the sphere from parsed command-line options; returns the JSON summary."""
    return run_sphere(params_from_args(args), out=args.out)
