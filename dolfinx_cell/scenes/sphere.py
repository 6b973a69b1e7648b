"""The elastic sphere of Appendix 1: normal surface stress σ0 cosⁿθ on a homogeneous sphere.

Modelled as a quarter disk in (r, z) with the axis (u_r = 0) and the equatorial plane
(u_z = 0) as symmetries. Nondimensional: radius 1, shear modulus G (default 1).
The strains are the change of length along the axis (2 u_z(pole) / 2R) and across it
(2 u_r(equator) / 2R), compared with Lur'e's series solution.
"""

from __future__ import annotations

import time
from typing import Any

from mpi4py import MPI

from .. import compat, runner
from ..analytic.sphere import sphere_solution
from ..constitutive.kinematics import check_finite_strain_nu, kinematics_reason, von_mises
from ..constitutive.materials import elastic
from ..discrete.observables import AxisStrains
from ..param_groups import ParamsBase, flat_dict, group, parameters
from ..params import choice
from ..runner import Record
from ..scene import Discretization, Geometry, Outputs, Scene
from ..scene.loads import NormalTraction, Symmetry, cos_power_profile
from ..scene.parameters import KinematicsParams, MeshParams
from ..validation import check_even_n, check_finite, check_nu, check_positive

FORMULATIONS = ("displacement", "mixed")
#: width of the band over which the mesh size grows from h_surface to h, / R
REFINE_WIDTH = 0.5
#: the sphere is one static solve, so it offers no ``updated`` (the thesis's scheme moves
#: the mesh step by step, which needs a time-dependent scene)
KINEMATICS = ("small-strain", "finite-strain")

__all__ = [
    "Params",
    "SphereParams",
    "SphereStrains",
    "analytic_strains",
    "run",
    "run_sphere",
    "sphere_scene",
    "simulate",
    "summarize",
    "adapt_observable",
]


@parameters
class SphereParams(ParamsBase):
    """Parameters of the Appendix 1 benchmark (nondimensional; validated when built).

    Mesh sizes are fractions of the radius R, as in every scene. The default P3 mesh:
    see docs/validation.md.
    """

    n: int = 2  # exponent of cosⁿθ; even, >= 0
    nu: float = 0.49  # Poisson ratio, in (-1, 0.5)
    G: float = 1.0  # shear modulus (nondimensional; Young's E = 2G(1 + ν))
    sigma0: float = 0.1355  # peak normal stress at the pole (σ0/G of Table 4.5)
    radius: float = 1.0  # sphere radius R
    mesh: MeshParams = group(MeshParams(h=0.25, h_surface=0.05, degree=3, order=2),
                             offer=("h", "h_surface", "degree", "order"))
    formulation: str = choice("displacement", FORMULATIONS)  # displacement | mixed (u–p)
    kinematics_options: KinematicsParams = group(
        KinematicsParams(), offer=("kinematics",), choices={"kinematics": KINEMATICS},
        why="the sphere is one static solve; the updated-mesh scheme needs a time-dependent "
            "scene")

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (the rules across fields)."""
        check_even_n(self.n)
        check_nu(self.nu)
        check_positive("G", self.G)
        check_positive("radius", self.radius)
        if check_finite("sigma0", self.sigma0) == 0:
            raise ValueError("sigma0 must not be 0: the errors are relative to the analytical "
                             "strains, got sigma0=0.0")
        self.mesh.check_cells("quarter_disk", REFINE_WIDTH)
        check_finite_strain_nu(self.kinematics, self.nu, self.formulation,
                               "--formulation mixed")

    @property
    def E(self) -> float:
        return 2.0 * self.G * (1.0 + self.nu)


def sphere_scene(p: SphereParams = SphereParams(), outputs: Outputs = Outputs()) -> Scene:
    """The Appendix 1 scene for parameters ``p``."""
    R = p.radius
    return Scene(
        name="sphere",
        geometry=Geometry("quarter_disk", {"radius": R}, p.mesh.spec(R, REFINE_WIDTH)),
        material=elastic(p.E, p.nu),
        loads=(NormalTraction(("surface",), cos_power_profile(p.sigma0, p.n), label="σ0 cosⁿθ"),),
        constraints=(Symmetry("axis", 0), Symmetry("equator", 1)),
        discretization=Discretization(degree=p.degree, formulation=p.formulation,
                                      kinematics=p.kinematics),
        outputs=outputs,
    )


class SphereStrains:
    """Observer: the (axial, equatorial) strains u_z(pole)/R and u_r(equator)/R."""

    def __init__(self, radius: float):
        self.radius = radius
        self.strains: AxisStrains | None = None

    def start(self, sim: Any) -> None:
        self.strains = AxisStrains(sim, self.radius)

    def __call__(self, sim: Any) -> dict[str, float]:
        assert self.strains is not None, "start(sim) comes first"
        ax, eq = self.strains()
        return {"strain_axis": ax, "strain_equator": eq}


def analytic_strains(p: SphereParams) -> tuple[float, float]:
    """Lur'e's (axial, equatorial) strains for ``p``."""
    sol = sphere_solution(p.n, p.nu, sigma0=p.sigma0, G=p.G, r0=p.radius)
    return sol.strain_axis, sol.strain_equator


def _scale(own: float, other: float) -> float:
    """The strain a relative error refers to: its own exact value, or the other strain's
    where it vanishes (the equator at ν = 0 and n = 2, for instance)."""
    return abs(own) if abs(own) > 1e-12 * abs(other) else abs(other)


def summarize(p: SphereParams, rec: Record) -> dict[str, Any]:
    """Strains (FE and analytic), relative errors, dofs, timings (s) and versions.

    Each relative error refers to its own exact strain (to the other strain where that
    one vanishes). ``assembly_seconds`` is the matrix plus right-hand-side assembly and
    ``solve_seconds`` the LU factorization and back-substitution, both measured by
    repeating them on the solved system (u is unchanged); ``total_seconds`` is mesh +
    forms (including any JIT) + the solve + output.
    """
    sim, comm = rec.simulation, rec.simulation.comm
    t0 = time.perf_counter()
    sim.solver.assemble_matrix()
    sim.solver.assemble_rhs()
    t_asm = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim.solver.back_substitute()
    t_solve = time.perf_counter() - t0
    ax, eq = rec.rows[-1]["strain_axis"], rec.rows[-1]["strain_equator"]
    aax, aeq = analytic_strains(p)
    return {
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
        "kinematics": p.kinematics,
        "kinematics_reason": kinematics_reason(p.kinematics, "small-strain",
                                               "Appendix 1's solution is linear"),
        "params": flat_dict(p),
        "strain_axis": ax,
        "strain_equator": eq,
        "analytic_axis": aax,
        "analytic_equator": aeq,
        "rel_error_axis": abs(ax - aax) / _scale(aax, aeq),
        "rel_error_equator": abs(eq - aeq) / _scale(aeq, aax),
        "dofs": sim.num_dofs(),
        "cells": int(comm.allreduce(sim.mesh.topology.index_map(2).size_local)),
        "assembly_seconds": comm.allreduce(t_asm, op=MPI.MAX),
        "solve_seconds": comm.allreduce(t_solve, op=MPI.MAX),
        "total_seconds": rec.wall_time,
        "mpi_size": comm.size,
        "dolfinx_version": compat.DOLFINX_VERSION,
    }


def run_sphere(p: SphereParams, out: str | None = None, comm: MPI.Comm = MPI.COMM_WORLD, *,
               body: Any = None) -> dict[str, Any]:
    """Solve the sphere for ``p`` and return the summary of :func:`summarize`.

    Args:
        p: parameters (validated when they were made).
        out: folder for ``sphere.json``, ``sphere.csv`` and ``sphere.xdmf`` (displacement
            and von Mises stress); None: write nothing. Checked before anything is built.
        comm: MPI communicator.
        body: a prebuilt mesh (:class:`~dolfinx_cell.meshes.TaggedMesh`) to reuse.
    """
    rec = runner.run(sphere_scene(p), [SphereStrains(p.radius)], out, comm, body=body,
                     fields={"von_mises": lambda s: von_mises(s.stress())},
                     summarize=lambda r: summarize(p, r))
    return rec.summary


def simulate(p: SphereParams, grid: Any = None, comm: MPI.Comm = MPI.COMM_WORLD,
             previous: Any = None, extra: tuple = ()) -> Record:
    """The sphere's record (one row: the strains) without files, on the mesh of a
    ``previous`` simulation when the geometry is the same; ``extra`` observers are
    added."""
    return runner.rerun(sphere_scene(p, outputs=Outputs(xdmf=False)),
                        [SphereStrains(p.radius), *extra], grid, comm, previous)


def adapt_observable(p: SphereParams) -> tuple[str, str, None]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("strain_axis", "end", None)


#: the key results the CLI prints (result key, label, unit)
REPORT = (("strain_axis", "strain along the axis", ""),
          ("analytic_axis", "  exact (Lur'e)", ""), ("rel_error_axis", "  relative error", ""),
          ("strain_equator", "strain at the equator", ""),
          ("analytic_equator", "  exact (Lur'e)", ""),
          ("rel_error_equator", "  relative error", ""),
          ("dofs", "degrees of freedom", ""), ("total_seconds", "run time", "s"))
#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("strain_axis", "strain_equator")
#: the CLI's parameters (``python -m dolfinx_cell sphere --help``) and its run
Params = SphereParams
run = run_sphere
