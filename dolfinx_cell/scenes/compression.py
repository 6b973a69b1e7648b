"""A cell compressed between two rigid parallel plates (a moving obstacle).

The cell is a sphere of radius R, axisymmetric about z, with the equatorial symmetry
plane: a quarter disk in (r, z) with ``axis`` (u_r = 0) and ``equator`` (u_z = 0). The
upper plate starts touching the pole, z = R, and moves down by d(t) = ``approach`` · R ·
min(t / t_ramp, 1): the plate travel per plate (the lower plate is the mirror image).
After the ramp it holds, so a viscoelastic cell relaxes at constant compression (a
stress-relaxation test). Contact is frictionless, by multipliers (exact, no
penetration) or by a penalty, and finite strain is the default (the compression is
tens of percent of R).

Observables: the plate force F (the wall's reaction, positive in compression), the
contact radius a (the largest current r of a node in contact) and the plate travel d.
The small-approach reference is Hertz's sphere on a rigid flat,
F_H = (4/3) E/(1 − ν²) √R d^{3/2}, a = √(R d), reported beside the computed force.
The summary reports the largest penetration, in µm and as a fraction of the full plate
travel (``penetration_of_travel``); above :data:`PENETRATION_LIMIT` (1 %) the command
line warns that the penalty is too soft (a small ``--penalty-factor``; the multipliers
leave round-off).

Units: µm, s, Pa; forces in nN (1 Pa·µm² = 1 pN). Mesh sizes are fractions of R.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields
from typing import Any

from mpi4py import MPI

from .. import runner
from ..constitutive.fields import PiecewiseLinear
from ..constitutive.kinematics import kinematics_reason
from ..constitutive.materials import SOLID_MODELS, GeneralizedMaxwell, solid
from ..param_groups import ParamsBase, flat_dict, group, parameters
from ..params import choice
from ..runner import Record
from ..scene import Discretization, Geometry, Outputs, Scene, TimeGrid
from ..scene.loads import Symmetry
from ..scene.obstacles import Moving, Plane
from ..scene.parameters import ContactParams, KinematicsParams, MeshParams, SteppingParams
from ..validation import check_int, check_nu, check_unused

__all__ = ["OBSERVABLES", "PENETRATION_LIMIT", "CompressionParams", "Params",
           "compression_material", "compression_scene", "hertz", "observe", "run",
           "run_compression", "simulate", "TOL_MESH", "adapt_observable", "decisive_end"]

PN_PER_NN = 1e3
#: width of the band over which the mesh size grows from h_surface to h, / R
REFINE_WIDTH = 0.3
#: the largest penetration, as a fraction of the plate travel, before a run warns
PENETRATION_LIMIT = 0.01
MODELS = SOLID_MODELS


@parameters
class CompressionParams(ParamsBase):
    """Parameters of the parallel-plate compression scene (µm, s, Pa; mesh sizes are
    fractions of R). Validated when built."""

    radius: float = 10.0  # cell radius R (µm)
    approach: float = 0.3  # plate travel per plate at the end of the ramp / R, in (0, 0.6]
    t_ramp: float = 1.0  # duration of the plates' ramp (s)
    t_end: float = 1.0  # total time (s), >= t_ramp (the plates hold after the ramp)
    model: str = choice("elastic", MODELS)  # elastic | kv | sls
    E: float = 1000.0  # Young's modulus (Pa; the SLS's equilibrium spring E0)
    nu: float = 0.3  # Poisson ratio
    eta: float = 1000.0  # kv: dashpot η; sls: the branch's η1 (Pa·s)
    E1: float = 1000.0  # sls: the Maxwell branch's spring (Pa)
    contact_options: ContactParams = group(ContactParams(),
                                           offer=("contact", "penalty_factor"))
    mesh: MeshParams = group(MeshParams(h=0.2, h_surface=0.05, degree=2, order=2),
                             offer=("h", "h_surface", "degree"))
    stepping: SteppingParams = group(SteppingParams(), offer=("dt", "rtol"))
    kinematics_options: KinematicsParams = group(KinematicsParams("finite-strain"),
                                                 offer=("kinematics",))

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (the rules across fields; before
        any mesh or solve)."""
        names = {f.name for f in fields(self)}
        unused = {"elastic": {"eta", "E1"}, "kv": {"E1"}, "sls": set()}[self.model]
        check_unused(self, names - unused, f"model={self.model!r}")
        for name in ("radius", "t_ramp", "E", "eta", "E1"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {name}={v}")
        if not 0.0 < self.approach <= 0.6:  # beyond, the cell flattens into a disk
            raise ValueError(f"approach must lie in (0, 0.6] (plate travel / R), got "
                             f"approach={self.approach}")
        if not (math.isfinite(self.t_end) and self.t_end >= self.t_ramp):
            raise ValueError(f"t_end must be >= t_ramp={self.t_ramp}, got t_end={self.t_end}")
        check_nu(self.nu)
        self.mesh.check_cells("quarter_disk", REFINE_WIDTH)
        check_int("degree", self.degree, 1, 2)  # contact: P1 or P2 nodes
        self.stepping.check_dt_max(self.t_ramp, " (t_ramp)")


def compression_material(p: CompressionParams) -> GeneralizedMaxwell:
    """The cell's law: elastic E, Kelvin–Voigt (E, η) or SLS (E, E1, η)."""
    return solid(p.model, p.E, p.nu, p.eta, p.E1)


def plate(p: CompressionParams) -> Moving:
    """The upper plate: z = R at t = 0, moving down by approach · R over the ramp."""
    R = p.radius
    path = PiecewiseLinear.of([0.0, p.t_ramp], [0.0, p.approach * R])
    return Moving(Plane((0.0, R), (0.0, -1.0)), path, (0.0, -1.0))


def compression_scene(p: CompressionParams, outputs: Outputs = Outputs()) -> Scene:
    """The scene of parameters ``p``."""
    R = p.radius
    return Scene(
        name="compression",
        geometry=Geometry("quarter_disk", {"radius": R}, p.mesh.spec(R, REFINE_WIDTH)),
        material=compression_material(p),
        loads=(),
        constraints=(Symmetry("axis", 0), Symmetry("equator", 1)),
        obstacles=(plate(p),),
        contact=p.contact_options.settings(("surface",), p.E, p.mesh.surface * R, R,
                                           dt_min=1e-3 * p.t_ramp),
        time=p.stepping.grid(p.t_end),
        discretization=Discretization(degree=p.degree, kinematics=p.kinematics),
        outputs=outputs,
        units="physical",
    )


def hertz(p: CompressionParams, d: float) -> tuple[float, float]:
    """Hertz's (force in nN, contact radius in µm) of the sphere on a flat at travel d."""
    Es = p.E / (1.0 - p.nu**2)
    return 4.0 / 3.0 * Es * math.sqrt(p.radius) * d**1.5 / PN_PER_NN, math.sqrt(p.radius * d)


def observe(sim: Any, p: CompressionParams) -> dict[str, float]:
    """Plate travel, force, contact radius, penetration and Hertz's values."""
    d = sim.obstacles[0].travel(sim.t)
    force = -float(sim.contact_force()[1]) / PN_PER_NN
    nd = sim.contact_nodes()
    r_act = nd["y"][nd["active"], 0]
    fh, ah = hertz(p, d)
    return {"t": float(sim.t), "travel_um": d, "force_nN": force,
            "contact_radius_um": float(r_act.max()) if len(r_act) else 0.0,
            "hertz_force_nN": fh, "hertz_radius_um": ah,
            "max_penetration_um": sim.max_penetration()}


def summarize(p: CompressionParams, rec: Record) -> dict[str, Any]:
    """The state at the end of the ramp and at the end, and the series."""
    rows = rec.rows
    at_ramp = next(r for r in rows if r["t"] >= p.t_ramp * (1 - 1e-12))
    c = rec.simulation.counters
    pen_um = max(r["max_penetration_um"] for r in rows)
    travel = max(r["travel_um"] for r in rows)  # the full travel, approach · R
    return {
        "params": flat_dict(p),
        "travel_um": at_ramp["travel_um"],
        "force_nN": at_ramp["force_nN"],
        "contact_radius_um": at_ramp["contact_radius_um"],
        "hertz_force_nN": at_ramp["hertz_force_nN"],
        "final_force_nN": rows[-1]["force_nN"],
        "max_penetration": pen_um / p.radius,
        "max_penetration_um": pen_um,
        "penetration_of_travel": pen_um / travel if travel > 0 else 0.0,
        "penetration_limit": PENETRATION_LIMIT,
        "kinematics": p.kinematics,
        "kinematics_reason": kinematics_reason(p.kinematics, "finite-strain",
                                               "the compression is tens of percent of R"),
        "newton_iterations_total": c.newton_iterations + c.active_set_iterations,
        "step_cuts": c.step_cuts,
        "num_dofs": rec.simulation.num_dofs(),
        "run_time_s": rec.wall_time,
        "series": rows,
    }


class CompressionObserver:
    """Observer: :func:`observe` at every output time."""

    def __init__(self, p: CompressionParams):
        self.p = p

    def __call__(self, sim: Any) -> dict[str, float]:
        return observe(sim, self.p)


def run_compression(p: CompressionParams = CompressionParams(), out: str | None = None,
                    comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Run the scene; returns the result (force at the end of the ramp, series, counters).

    With ``out``: ``compression.csv``/``compression.json`` and ``compression.xdmf``.
    """
    rec = runner.run(compression_scene(p), [CompressionObserver(p)], out, comm,
                     summarize=lambda r: summarize(p, r))
    return rec.summary


def simulate(p: CompressionParams, grid: TimeGrid | None = None,
             comm: MPI.Comm = MPI.COMM_WORLD, previous: Any = None,
             extra: tuple = ()) -> Record:
    """The scene's record (its columns include :data:`OBSERVABLES`) on ``grid``; what a
    fit evaluates (e.g. E and η from a force-relaxation curve). ``extra`` observers are
    added."""
    return runner.rerun(compression_scene(p, outputs=Outputs(xdmf=False)),
                        [CompressionObserver(p), *extra], grid, comm, previous)


def decisive_end(p: CompressionParams, summary: dict[str, Any]) -> CompressionParams | None:
    """The parameters of a run that ends once the spatial observables are decided, for
    the spatial estimate's companion (:mod:`dolfinx_cell.space_error`), given the run's
    ``summary``; None: they are decided at t_end. The force at the end of the ramp is
    the observable: the hold after it is not run."""
    return None if p.t_end <= p.t_ramp else dataclasses.replace(p, t_end=p.t_ramp)


#: how --tol refines the mesh by default: uniformly, as measured at 1e-4
#: (uniform against adapted: 1 440 against 4 344 dofs, 16 against 147 s)
TOL_MESH = ("uniform", "its graded default mesh, refined uniformly, reached 1e-4 with "
            "fewer dofs and in less time than adapted meshes (benchmarks/bench_accuracy.py)")


def adapt_observable(p: CompressionParams) -> tuple[str, str, None]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("force_nN", "peak", None)  # the force at the end of the ramp: its peak


#: the record's columns a fit can compare with data (the first is the default)
OBSERVABLES = ("force_nN", "contact_radius_um")
#: the key results the CLI prints, and the time series (printed by --json only with --series)
REPORT = (("travel_um", "plate travel at the end of the ramp", "µm"),
          ("force_nN", "plate force there", "nN"),
          ("hertz_force_nN", "  Hertz with E, ν (elastic, small approach)", "nN"),
          ("contact_radius_um", "contact radius", "µm"),
          ("final_force_nN", "plate force at t_end", "nN"),
          ("max_penetration", "largest penetration / R", ""),
          ("penetration_of_travel", "  / plate travel", ""),
          ("run_time_s", "run time", "s"))
SERIES = ("series",)
#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("force_nN",)
Params = CompressionParams
run = run_compression
