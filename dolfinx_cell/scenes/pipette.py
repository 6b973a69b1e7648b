"""Chapter 5: a neutrophil driven into a tapered micropipette (frictionless rigid cone).

The cell is a half disk in (r, z) of radius ``radius`` (µm) centred at the origin, with
u_r = 0 on the axis and nothing else holding it: only contact with the conical wall
stops the rigid axial motion. The taper (half-angle α, entry radius) is placed so that
the undeformed cell just touches it (first contact). A driving pressure ΔP acts on the
trailing half (z < 0) pushing in +z: ``dp_initial`` for ``t_hold`` seconds, then, if
``dp`` differs, a step to ``dp`` held another ``t_hold`` seconds (Fig. 5.4).
1 dyn/cm² = 0.1 Pa. Units: µm, s, Pa.

Material: Kelvin–Voigt E = 30.3 Pa, η = 407.8 Pa·s, ν = 0.49 (Table 5.1). The temporal
model lowers E by ``drop_E`` and η by ``drop_eta`` linearly over [0, τ], then holds.

Observables (Fig. 5.5): *displacement*, the trailing edge's (0, −R) axial travel;
*deformed length* D = 2R + u_z(0, R) − u_z(0, −R); the contact length along the wall;
the peak contact pressure. Kinematics: finite strain by default (the neutrophil's
strains are of order one); ``kinematics="small-strain"`` (see docs/pipette.md for what it
means at these strains) and ``"updated"`` (the thesis's moving-mesh scheme) are the
alternatives.

Validity (:mod:`dolfinx_cell.discrete.deformation`): with small-strain kinematics, at every
output time the largest principal strain magnitude (``max_strain``) is compared with
``strain_limit`` (default 0.1, ~5 % from Green–Lagrange); ``small_strain_valid`` turns
false from the first time it is exceeded. An inverted cell (D ≤ 0 or det(I + ∇u) ≤ 0
at a quadrature point) or a leading edge past the cone apex stops the run with
:class:`ValidityStop` (one line naming the time); the files written so far stay
readable. Files and figure: :mod:`.pipette_output`.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np
from mpi4py import MPI

from .. import runner
from ..constitutive.fields import Constant, Scaled, TimeFunction, ramp
from ..constitutive.kinematics import kinematics_reason
from ..constitutive.materials import Branch, GeneralizedMaxwell, kelvin_voigt
from ..discrete.deformation import Deformation, StrainWatch, inversion
from ..errors import ValidityStop
from ..param_groups import ParamsBase, flat_dict, group, parameters
from ..params import choice
from ..runner import Record
from ..scene import (
    ContactSettings,
    Discretization,
    Geometry,
    Outputs,
    Scene,
    SurfaceTension,
    TimeGrid,
)
from ..scene.loads import NormalTraction, Symmetry
from ..scene.obstacles import Cone
from ..scene.parameters import ContactParams, KinematicsParams, MeshParams, SteppingParams
from ..validation import check_int, check_nu, check_unused
from .pipette_output import ShapeAlbum, deformed_triangles

__all__ = [
    "DYN_PER_CM2",
    "FLAGS",
    "OBSERVABLES",
    "Params",
    "PipetteObserver",
    "PipetteParams",
    "contact_settings",
    "deformed_triangles",
    "observe",
    "pipette_material",
    "pipette_scene",
    "run",
    "run_pipette",
    "simulate",
    "summarize",
    "TOL_MESH", "adapt_observable",
]

DYN_PER_CM2 = 0.1  # Pa
#: width of the band over which the mesh size grows from h_surface to h, / R
REFINE_WIDTH = 0.3


@parameters
class PipetteParams(ParamsBase):
    """Parameters of the tapered-micropipette scene (µm, s, Pa; pressures in dyn/cm²; mesh
    sizes are fractions of the radius R, as in every scene). Validated when built."""

    radius: float = 4.0  # cell radius R (µm)
    half_angle_deg: float = 2.0  # taper half-angle α (degrees), in [0.1, 45)
    entry_radius: float | None = None  # taper radius at its entry (µm); None: = radius
    E: float = 30.3  # Kelvin–Voigt spring (Pa)
    eta: float = 407.8  # Kelvin–Voigt dashpot (Pa·s)
    nu: float = 0.49  # Poisson ratio
    dp_initial: float = 25.0  # first pressure level (dyn/cm²), held t_hold
    dp: float = 25.0  # second (final) level (dyn/cm²); = dp_initial: one level only
    t_hold: float = 30.0  # duration of each level (s)
    model: str = choice("passive", ("passive", "temporal"))  # passive | temporal
    tau: float = 10.0  # temporal model: duration of the linear drop (s)
    drop_E: float = 0.5  # temporal model: relative drop of E
    drop_eta: float = 0.35  # temporal model: relative drop of η
    tension: float = 0.0  # cortical tension T0 (pN/µm = Pa·µm); > 0: the liquid-drop cortex
    area_modulus: float = 0.0  # the cortex's area-expansion modulus K_a (pN/µm)
    formulation: str = choice("displacement", ("displacement", "mixed"))  # u | u–p (ν → 0.5)
    contact_options: ContactParams = group(
        ContactParams(), offer=("contact", "penalty_factor", "dt_min", "max_iterations"))
    mesh: MeshParams = group(MeshParams(h=0.2, h_surface=0.1, degree=2, order=2),
                             offer=("h", "h_surface", "degree"))
    stepping: SteppingParams = group(SteppingParams(), offer=("dt", "rtol"))
    kinematics_options: KinematicsParams = group(KinematicsParams("finite-strain"),
                                                 offer=("strain_limit", "kinematics"))

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (the rules across fields), before
        anything is built."""
        names = {f.name for f in fields(self)}
        if self.model != "temporal":
            check_unused(self, names - {"tau", "drop_E", "drop_eta"}, f"model={self.model!r}")

        for name in ("radius", "E", "eta", "t_hold", "tau"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {name}={v}")
        self.cone()  # the cone checks its angle, in (0, 45), and its entry radius
        if not self.half_angle_deg >= 0.1:  # below 0.1° the apex is 2000 R away
            raise ValueError(f"half_angle must lie in [0.1, 45) degrees (below 0.1 the cone's "
                             f"apex is 2000 R away), got half_angle={self.half_angle_deg}")
        check_nu(self.nu)
        for name in ("dp_initial", "dp"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} (ΔP, dyn/cm²) must be > 0, got {name}={v}")
        for name in ("tension", "area_modulus"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} (pN/µm) must be >= 0, got {name}={v}")
        if self.tension > 0 and self.kinematics != "finite-strain":
            raise ValueError(f"tension={self.tension} acts on the current area: it needs "
                             f"kinematics='finite-strain', got kinematics={self.kinematics!r}")
        if self.area_modulus > 0 and self.tension == 0:
            raise ValueError(f"area_modulus={self.area_modulus} needs a tension > 0, got "
                             "tension=0.0")
        for name in ("drop_E", "drop_eta"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must lie in [0, 1), got {name}={v}")
        self.mesh.check_cells("half_disk", REFINE_WIDTH)
        self.stepping.check_dt_max(self.t_hold, " (t_hold)")
        if self.dt is not None and self.dt_min > self.dt:
            raise ValueError(f"need dt_min <= dt, got dt={self.dt}, dt_min={self.dt_min}")
        check_int("degree", self.degree, 1, 2)  # contact: P1 or P2 nodes

    @property
    def two_levels(self) -> bool:
        """True if ΔP steps from ``dp_initial`` to ``dp`` at ``t_hold``."""
        return self.dp != self.dp_initial

    @property
    def t_end(self) -> float:
        """End time: one or two holds of ``t_hold``."""
        return 2 * self.t_hold if self.two_levels else self.t_hold

    def cone(self) -> Cone:
        """The taper wall, placed at first contact with the undeformed cell."""
        er = self.radius if self.entry_radius is None else self.entry_radius
        return Cone.at_first_contact(self.radius, er, self.half_angle_deg)


def _pressure_history(p: PipetteParams) -> TimeFunction:
    ratio = p.dp / p.dp_initial
    th = p.t_hold

    def f(t: float) -> float:
        return 0.0 if t < 0 else (1.0 if t < th else ratio)

    bps = (0.0, th) if p.two_levels else (0.0,)
    return TimeFunction(f, bps, bps, f"ΔP levels {p.dp_initial}->{p.dp} dyn/cm²")


def contact_settings(p: PipetteParams) -> ContactSettings:
    """Contact on the whole surface; penalty κ = β S / (h_surface R), with S the cell's
    stiffness scale: E, or T/R for a drop whose tension is the stiffer of the two."""
    scale = max(p.E, p.tension / p.radius)
    return p.contact_options.settings(("surface_lower", "surface_upper"), scale,
                                      p.mesh.surface * p.radius, p.radius)


#: the thesis's emulation of the dashpot on the updated mesh: a Maxwell branch this many
#: times stiffer than E (τ = η / (EMULATION · E) ≈ 1.3 ms, so it is the dashpot η to 1e-4)
EMULATION = 1e4


def pipette_material(p: PipetteParams) -> GeneralizedMaxwell:
    """Kelvin–Voigt (E, η); the temporal model's E and η fall linearly over [0, τ]. On the
    updated mesh (the thesis's scheme) the dashpot is the thesis's stiff Maxwell branch."""
    E: Any = p.E
    tau_b: Any = p.eta / (EMULATION * p.E)
    eta: Any = p.eta
    if p.model == "temporal":
        E = Scaled(Constant(p.E), ramp(0.0, p.tau, 1.0, 1.0 - p.drop_E))
        eta = Scaled(Constant(p.eta), ramp(0.0, p.tau, 1.0, 1.0 - p.drop_eta))
        tau_b = Scaled(Constant(p.eta / (EMULATION * p.E)), ramp(0.0, p.tau, 1.0,
                                                                  1.0 - p.drop_eta))
    if p.kinematics == "updated":
        return GeneralizedMaxwell(nu=p.nu, E_inf=E, branches=(Branch(EMULATION * p.E, tau_b),),
                                  name="kv-emulated")
    return kelvin_voigt(E, eta, p.nu)


def pipette_scene(p: PipetteParams, outputs: Outputs = Outputs()) -> Scene:
    """The scene of parameters ``p``."""
    return Scene(
        name="pipette",
        geometry=Geometry("half_disk", {"radius": p.radius},
                          p.mesh.spec(p.radius, REFINE_WIDTH)),
        material=pipette_material(p),
        loads=(NormalTraction(("surface_lower",), -p.dp_initial * DYN_PER_CM2,
                              _pressure_history(p), label="driving pressure ΔP"),),
        constraints=(Symmetry("axis", 0),),
        obstacles=(p.cone(),),
        contact=contact_settings(p),
        time=p.stepping.grid(p.t_end),
        discretization=Discretization(degree=p.degree, kinematics=p.kinematics,
                                      formulation=p.formulation),
        tension=(SurfaceTension(("surface_lower", "surface_upper"), p.tension,
                                K_a=p.area_modulus) if p.tension > 0 else None),
        outputs=outputs,
        units="physical",
    )


def observe(sim: Any, p: PipetteParams) -> dict[str, float]:
    """Displacement, D, contact length and peak pressure at the current state."""
    R = p.radius
    ends = sim.point_values(np.array([[0.0, -R * (1 - 1e-12)], [0.0, R * (1 - 1e-12)]]))
    d_trail, d_lead = float(ends[0, 1]), float(ends[1, 1])
    nd = sim.contact_nodes()
    t = sim.obstacles[0].tangent
    s = nd["y"][nd["active"]] @ t
    pr = nd["pressure"][nd["active"]]
    return {
        "t": float(sim.t),
        "dp_dyn_cm2": sim.load_factors()[0] * p.dp_initial,
        "displacement_um": d_trail,
        "deformed_length_um": 2 * R + d_lead - d_trail,
        "leading_edge_z_um": R + d_lead,
        "contact_length_um": float(s.max() - s.min()) if len(s) else 0.0,
        "max_contact_pressure_pa": float(np.nanmax(pr)) if np.isfinite(pr).any() else 0.0,
        "max_penetration_um": sim.max_penetration(),
        "active_nodes": int(nd["active"].sum()),
        **({"tension_pn_um": sim.tension.tension(),
            "area_ratio": sim.tension.area() / sim.tension.A0} if sim.tension is not None
           else {}),
    }


def _inversion(ob: dict[str, Any], cone: Cone) -> str | None:
    """Why the state left the model's range for good (None: it did not)."""
    why = inversion(ob["min_jacobian"], ob["deformed_length_um"])
    if why is None and ob["leading_edge_z_um"] >= cone.apex_z:
        why = (f"the leading edge z = {ob['leading_edge_z_um']:.4g} µm passed the cone "
               f"apex z = {cone.apex_z:.4g} µm")
    return why


class PipetteObserver:
    """Observer: displacement, length, contact, strain validity and the level ends.

    :meth:`stop` ends the run when the cell inverts or passes the cone apex.
    """

    def __init__(self, p: PipetteParams):
        self.p, self.cone = p, p.cone()
        self.watch = StrainWatch(p.strain_limit)
        self.small = p.kinematics == "small-strain"  # the strain limit applies to it only
        self.levels: list[dict[str, Any]] = []
        self.ends = [p.t_hold, 2 * p.t_hold] if p.two_levels else [p.t_hold]
        self.why: str | None = None  # why the state left the model's range

    def start(self, sim: Any) -> None:
        self.deform = Deformation(sim)
        self.album = ShapeAlbum(sim)

    def __call__(self, sim: Any) -> dict[str, Any]:
        ob: dict[str, Any] = observe(sim, self.p)
        cells, e, jmin = self.deform.evaluate()
        self.watch.update(sim.t, e)
        ob.update(max_strain=e, min_jacobian=jmin, small_strain_valid=self.valid)
        if sim.t == 0.0 and not self.album.count:
            self.album.add("t = 0 s (undeformed)", cells)
        levels = self.levels
        if any(abs(sim.t - te) < 1e-9 for te in self.ends) and not (
                levels and levels[-1]["t"] == sim.t):
            levels.append({k: ob[k] for k in ("t", "dp_dyn_cm2", "displacement_um",
                                              "deformed_length_um", "contact_length_um")})
            levels[-1].update(max_strain=self.watch.max_strain, small_strain_valid=self.valid)
            self.album.add(f"end of ΔP = {ob['dp_dyn_cm2']:g} dyn/cm², t = {sim.t:g} s", cells)
        self.why = _inversion(ob, self.cone)
        if self.why is not None:
            self.album.add(f"stopped at t = {sim.t:g} s", cells)
        return ob

    @property
    def valid(self) -> bool | None:
        """Whether the small-strain model is within its strain limit (None: finite strain,
        to which the limit does not apply)."""
        return self.watch.valid if self.small else None

    def stop(self, row: dict[str, Any]) -> str | None:
        """Why the run must stop at ``row`` (None: it goes on)."""
        return None if self.why is None else f"run stopped at t={row['t']:.6g} s: {self.why}"


def summarize(p: PipetteParams, obs: PipetteObserver, rec: Record) -> dict[str, Any]:
    """Levels, final displacement and length, validity, iteration counts and the series."""
    last = obs.levels[-1] if obs.levels else {}
    c = rec.simulation.counters
    return {
        "params": flat_dict(p),
        "levels": obs.levels,
        "displacement_um": last.get("displacement_um"),
        "deformed_length_um": last.get("deformed_length_um"),
        "max_penetration": max(r["max_penetration_um"] for r in rec.rows) / p.radius,
        "max_strain": obs.watch.max_strain,
        "strain_limit": p.strain_limit,
        "small_strain_valid": obs.valid,
        "kinematics": p.kinematics,
        "kinematics_reason": kinematics_reason(
            p.kinematics, "finite-strain", "the neutrophil's strains are of order one"),
        "strain_limit_exceeded_at_s": obs.watch.exceeded_at,
        "newton_iterations_total": c.newton_iterations + c.active_set_iterations,
        "step_cuts": c.step_cuts,
        "num_dofs": rec.simulation.num_dofs(),
        "run_time_s": rec.wall_time,
        "series": rec.rows,
    }


def run_pipette(p: PipetteParams, out: str | None = None,
                comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Run the scene; returns the result dict (levels, series, validity, counters, timings).

    With ``out``: ``pipette.csv``/``pipette.json`` (time series), ``pipette.xdmf``
    (the displacement at every output time, flushed as it goes) and
    ``pipette_shapes.png`` (deformed meshes at the start and the end of each level).
    On a contact failure below ``dt_min`` the series so far is written and
    :class:`ContactError` is raised; on inversion or a leading edge past the apex the
    files so far are written and :class:`ValidityStop` (with ``.result``) is raised.
    """
    obs = PipetteObserver(p)
    rec = runner.run(pipette_scene(p), [obs], out, comm,
                     summarize=lambda r: summarize(p, obs, r),
                     finish=lambda r, folder, stem: obs.album.plot(
                         folder / f"{stem}_shapes.png", obs.cone, p.strain_limit))
    if rec.stopped is not None:
        raise ValidityStop(rec.stopped, rec.summary)
    return rec.summary


def simulate(p: PipetteParams, grid: TimeGrid | None = None,
             comm: MPI.Comm = MPI.COMM_WORLD, previous: Any = None,
             extra: tuple = ()) -> Record:
    """The pipette's record (its columns include :data:`OBSERVABLES`) on ``grid``
    (default: the grid of ``p``); what a fit evaluates. The mesh of a ``previous``
    simulation is reused when the geometry is the same; ``extra`` observers are added. A
    run that leaves the model's range raises :class:`ValidityStop`."""
    rec = runner.rerun(pipette_scene(p, outputs=Outputs(xdmf=False)),
                       [PipetteObserver(p), *extra], grid, comm, previous)
    if rec.stopped is not None:
        raise ValidityStop(rec.stopped, rec.summary)
    return rec


#: how --tol refines the mesh by default: uniformly, as measured at 1e-4
#: (uniform against adapted: 5 702 against 8 360 dofs, 485 against 2 282 s)
TOL_MESH = ("uniform", "its graded default mesh, refined uniformly, reached 1e-4 with "
            "fewer dofs and in less time than adapted meshes (benchmarks/bench_accuracy.py)")


def adapt_observable(p: PipetteParams) -> tuple[str, str, None]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("displacement_um", "end", None)  # at the end of the last level


#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("displacement_um", "deformed_length_um")
#: the record's columns a fit can compare with data (the first is the default)
OBSERVABLES = ("displacement_um", "deformed_length_um", "leading_edge_z_um")

#: the key results the CLI prints, and the time series (printed by --json only with --series)
REPORT = (("displacement_um", "displacement of the trailing edge", "µm"),
          ("deformed_length_um", "deformed length D", "µm"),
          ("max_strain", "largest principal strain", ""),
          ("small_strain_valid", "within --strain-limit", ""),
          ("max_penetration", "largest penetration / R", ""),
          ("newton_iterations_total", "contact iterations", ""),
          ("run_time_s", "run time", "s"))
SERIES = ("series",)
#: the CLI's parameters (``python -m dolfinx_cell pipette --help``), its run and the
#: options that are not ``--field-name``
Params = PipetteParams
run = run_pipette
FLAGS = {"half_angle_deg": "--half-angle"}
