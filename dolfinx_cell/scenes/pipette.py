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
the peak contact pressure. Small-strain kinematics: see docs/pipette.md for what that
means at the large strains of this experiment.

Validity (:mod:`dolfinx_cell.deformation`): at every output time the largest principal
strain magnitude (``max_strain``) is compared with ``strain_limit`` (default 0.1, ~5 %
from Green–Lagrange); ``small_strain_valid`` turns false from the first time it is
exceeded. An inverted cell (D ≤ 0 or det(I + ∇u) ≤ 0 at a quadrature point) or a leading
edge past the cone apex stops the run with :class:`ValidityStop` (one line naming the
time); the files written so far stay readable. Files and figure: :mod:`.pipette_output`.
"""

from __future__ import annotations

import argparse
import math
import time as _time
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from mpi4py import MPI

from meshes import MeshSpec

from ..contact import ContactError, ContactSettings, ContactSimulation
from ..deformation import Deformation, StrainWatch, ValidityStop, inversion
from ..fields import Constant, Scaled, TimeFunction, ramp
from ..loads import NormalTraction, Symmetry
from ..materials import kelvin_voigt
from ..obstacles import Cone
from ..scene import Discretization, Geometry, Outputs, Scene, TimeGrid
from ..validation import check_nu
from .pipette_output import RunFiles, deformed_triangles

__all__ = ["DYN_PER_CM2", "Deformation", "PipetteParams", "ValidityStop", "add_arguments",
           "contact_settings", "deformed_triangles", "main", "observe", "params_from_args",
           "pipette_scene", "run_pipette"]

DYN_PER_CM2 = 0.1  # Pa


@dataclass(frozen=True)
class PipetteParams:
    """Parameters of the tapered-micropipette scene (µm, s, Pa; pressures in dyn/cm²)."""

    radius: float = 4.0  # cell radius R (µm)
    half_angle_deg: float = 2.0  # taper half-angle α (degrees), in (0, 45)
    entry_radius: float | None = None  # taper radius at its entry (µm); None: = radius
    E: float = 30.3  # Kelvin–Voigt spring (Pa)
    eta: float = 407.8  # Kelvin–Voigt dashpot (Pa·s)
    nu: float = 0.49  # Poisson ratio
    dp_initial: float = 25.0  # first pressure level (dyn/cm²), held t_hold
    dp: float = 25.0  # second (final) level (dyn/cm²); = dp_initial: one level only
    t_hold: float = 30.0  # duration of each level (s)
    model: str = "passive"  # passive | temporal
    tau: float = 10.0  # temporal model: duration of the linear drop (s)
    drop_E: float = 0.5  # temporal model: relative drop of E
    drop_eta: float = 0.35  # temporal model: relative drop of η
    contact: str = "lagrange"  # lagrange | penalty
    penalty: float = 1e3  # penalty factor β: κ = β E / h_surface
    h: float = 0.8  # interior mesh size (µm)
    h_surface: float = 0.4  # mesh size at the cell surface (µm)
    degree: int = 2  # Lagrange degree
    dt: float = 0.5  # time step (s)
    dt_min: float = 1e-3  # smallest step after halving (s)
    max_iterations: int = 50  # active-set / Newton iterations per step
    strain_limit: float = 0.1  # small-strain validity: max principal |ε| allowed

    def validate(self) -> None:
        """Raise ValueError naming the first bad field, before anything is built."""
        def pos(name: str) -> None:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {name}={v}")

        for name in ("radius", "E", "eta", "t_hold", "tau", "h", "h_surface", "dt", "dt_min",
                     "penalty", "strain_limit"):
            pos(name)
        if not 0.0 < self.half_angle_deg < 45.0:
            raise ValueError(f"half_angle must lie in (0, 45) degrees, got {self.half_angle_deg}")
        if self.entry_radius is not None and self.entry_radius < self.radius:
            raise ValueError(f"entry_radius={self.entry_radius} is smaller than the cell radius "
                             f"{self.radius}: the cell cannot start at first contact")
        check_nu(self.nu)
        for name in ("dp_initial", "dp"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} (ΔP, dyn/cm²) must be > 0, got {name}={v}")
        if self.model not in ("passive", "temporal"):
            raise ValueError(f"model must be 'passive' or 'temporal', got model={self.model!r}")
        for name in ("drop_E", "drop_eta"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must lie in [0, 1), got {name}={v}")
        if self.contact not in ("lagrange", "penalty"):
            raise ValueError(f"contact must be 'lagrange' or 'penalty', got {self.contact!r}")
        if self.h > self.radius or self.h_surface > self.h:
            raise ValueError(f"need h_surface <= h <= radius, got h={self.h}, "
                             f"h_surface={self.h_surface}, radius={self.radius}")
        if self.dt > self.t_hold or self.dt_min > self.dt:
            raise ValueError(f"need dt_min <= dt <= t_hold, got dt={self.dt}, "
                             f"dt_min={self.dt_min}, t_hold={self.t_hold}")
        if not isinstance(self.degree, int) or self.degree not in (1, 2):
            raise ValueError(f"degree must be 1 or 2, got degree={self.degree}")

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


def pipette_scene(p: PipetteParams, outputs: Outputs = Outputs()) -> Scene:
    """The scene of parameters ``p`` (validated first)."""
    p.validate()
    if p.model == "temporal":
        E = Scaled(Constant(p.E), ramp(0.0, p.tau, 1.0, 1.0 - p.drop_E))
        eta = Scaled(Constant(p.eta), ramp(0.0, p.tau, 1.0, 1.0 - p.drop_eta))
        mat = kelvin_voigt(E, eta, p.nu)
    else:
        mat = kelvin_voigt(p.E, p.eta, p.nu)
    return Scene(
        name="pipette",
        geometry=Geometry("half_disk", {"radius": p.radius},
                          MeshSpec(h=p.h, h_surface=p.h_surface if p.h_surface < p.h else None,
                                   refine_width=0.3 * p.radius, order=2)),
        material=mat,
        loads=(NormalTraction(("surface_lower",), -p.dp_initial * DYN_PER_CM2,
                              _pressure_history(p), label="driving pressure ΔP"),),
        constraints=(Symmetry("axis", 0),),
        obstacles=(p.cone(),),
        time=TimeGrid(p.t_end, p.dt),
        discretization=Discretization(degree=p.degree),
        outputs=outputs,
        units="physical",
    )


def contact_settings(p: PipetteParams) -> ContactSettings:
    """Contact on the whole surface; penalty κ = β E / h_surface."""
    return ContactSettings(method=p.contact, boundaries=("surface_lower", "surface_upper"),
                           penalty=p.penalty * p.E / p.h_surface, length_scale=p.radius,
                           dt_min=p.dt_min, max_iterations=p.max_iterations)


def observe(sim: ContactSimulation, p: PipetteParams) -> dict[str, float]:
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
        "dp_dyn_cm2": float(sim._load_constants[0][0].value) * p.dp_initial,
        "displacement_um": d_trail,
        "deformed_length_um": 2 * R + d_lead - d_trail,
        "leading_edge_z_um": R + d_lead,
        "contact_length_um": float(s.max() - s.min()) if len(s) else 0.0,
        "max_contact_pressure_pa": float(np.nanmax(pr)) if np.isfinite(pr).any() else 0.0,
        "max_penetration_um": sim.max_penetration(),
        "active_nodes": int(nd["active"].sum()),
    }


def _inversion(ob: dict[str, Any], cone: Cone) -> str | None:
    """Why the state left the model's range for good (None: it did not)."""
    why = inversion(ob["min_jacobian"], ob["deformed_length_um"])
    if why is None and ob["leading_edge_z_um"] >= cone.apex_z:
        why = (f"the leading edge z = {ob['leading_edge_z_um']:.4g} µm passed the cone "
               f"apex z = {cone.apex_z:.4g} µm")
    return why


def run_pipette(p: PipetteParams, folder: str | None = None,
                comm: MPI.Comm = MPI.COMM_WORLD) -> dict[str, Any]:
    """Run the scene; returns the result dict (levels, series, validity, counters, timings).

    With ``folder``: ``pipette.csv``/``pipette.json`` (time series), ``pipette.xdmf``
    (the displacement at every output time, flushed as it goes) and
    ``pipette_shapes.png`` (deformed meshes at the start and the end of each level).
    On a contact failure below ``dt_min`` the series so far is written and
    :class:`ContactError` is raised; on inversion or a leading edge past the apex the
    files so far are written and :class:`ValidityStop` (with ``.result``) is raised.
    """
    t0 = _time.perf_counter()
    sim = ContactSimulation(pipette_scene(p), contact_settings(p), comm=comm)
    cone = p.cone()
    deform, watch = Deformation(sim), StrainWatch(p.strain_limit)
    series: list[dict[str, Any]] = []
    levels: list[dict[str, Any]] = []
    state: dict[str, Any] = {"stopped": None}
    ends = [p.t_hold, 2 * p.t_hold] if p.two_levels else [p.t_hold]
    files = RunFiles(folder, sim, comm)
    album = files.album

    def record(s: ContactSimulation) -> None:
        ob: dict[str, Any] = observe(s, p)
        cells, e, jmin = deform.evaluate()
        watch.update(s.t, e)
        ob.update(max_strain=e, min_jacobian=jmin, small_strain_valid=watch.valid)
        series.append(ob)
        if len(series) == 1 or s.t > series[-2]["t"]:
            files.frame(s.t, s.u)  # one frame per time (a jump step repeats its time)
        if s.t == 0.0 and not album.count:
            album.add("t = 0 s (undeformed)", cells)
        if any(abs(s.t - te) < 1e-9 for te in ends) and not (levels and levels[-1]["t"] == s.t):
            levels.append({k: ob[k] for k in ("t", "dp_dyn_cm2", "displacement_um",
                                              "deformed_length_um", "contact_length_um")})
            levels[-1].update(max_strain=watch.max_strain, small_strain_valid=watch.valid)
            album.add(f"end of ΔP = {ob['dp_dyn_cm2']:g} dyn/cm², t = {s.t:g} s", cells)
        why = _inversion(ob, cone)
        if why is not None:
            state["stopped"] = f"run stopped at t={s.t:.6g} s: {why}"
            album.add(f"stopped at t = {s.t:g} s", cells)
            raise ValidityStop(state["stopped"], {})

    def result() -> dict[str, Any]:
        last = levels[-1] if levels else {}
        return {
            "params": asdict(p),
            "levels": levels,
            "displacement_um": last.get("displacement_um"),
            "deformed_length_um": last.get("deformed_length_um"),
            "max_penetration": max(r["max_penetration_um"] for r in series) / p.radius,
            "max_strain": watch.max_strain,
            "strain_limit": p.strain_limit,
            "small_strain_valid": watch.valid,
            "strain_limit_exceeded_at_s": watch.exceeded_at,
            "stopped": state["stopped"],
            "newton_iterations_total": sim.stats["newton_iterations"]
            + sim.stats["active_set_iterations"],
            "step_cuts": sim.stats["step_cuts"],
            "num_dofs": sim.num_dofs(),
            "run_time_s": _time.perf_counter() - t0,
            "series": series,
        }

    try:
        sim.run(record)
    except ContactError:
        files.finish(series, result, cone, p.strain_limit, complete=False)
        raise
    except ValidityStop as stop:
        files.finish(series, result, cone, p.strain_limit)  # a complete record up to the stop
        raise ValidityStop(str(stop), result()) from None
    files.finish(series, result, cone, p.strain_limit)
    return result()


# ---------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Scene options of ``python -m dolfinx_cell pipette``."""
    d = PipetteParams()
    parser.add_argument("--dp", type=float, default=d.dp,
                        help="final ΔP in dyn/cm² (25: one level; 50, 75: step at t_hold)")
    parser.add_argument("--dp-initial", type=float, default=d.dp_initial,
                        help="first ΔP level in dyn/cm²")
    parser.add_argument("--model", choices=("passive", "temporal"), default=d.model)
    parser.add_argument("--tau", type=float, default=d.tau, help="temporal drop duration (s)")
    parser.add_argument("--contact", choices=("lagrange", "penalty"), default=d.contact)
    parser.add_argument("--penalty", type=float, default=d.penalty,
                        help="penalty factor β (κ = β E / h_surface)")
    parser.add_argument("--half-angle", type=float, default=d.half_angle_deg,
                        help="taper half-angle (degrees)")
    parser.add_argument("--radius", type=float, default=d.radius, help="cell radius (µm)")
    parser.add_argument("--entry-radius", type=float, default=None,
                        help="taper entry radius (µm, default: the cell radius)")
    parser.add_argument("--t-hold", type=float, default=d.t_hold, help="level duration (s)")
    parser.add_argument("--dt", type=float, default=d.dt, help="time step (s)")
    parser.add_argument("--h", type=float, default=d.h, help="interior mesh size (µm)")
    parser.add_argument("--h-surface", type=float, default=d.h_surface,
                        help="surface mesh size (µm)")
    parser.add_argument("--degree", type=int, default=d.degree, help="Lagrange degree")


def params_from_args(args: argparse.Namespace) -> PipetteParams:
    """The parameters of parsed CLI arguments (not yet validated)."""
    return replace(PipetteParams(), dp=args.dp, dp_initial=args.dp_initial, model=args.model,
                   tau=args.tau, contact=args.contact, penalty=args.penalty,
                   half_angle_deg=args.half_angle, radius=args.radius,
                   entry_radius=args.entry_radius, t_hold=args.t_hold, dt=args.dt,
                   h=args.h, h_surface=args.h_surface, degree=args.degree)


def main(args: argparse.Namespace) -> dict:
    """Run from parsed CLI arguments; the result dict is printed by the CLI."""
    p = params_from_args(args)
    p.validate()
    try:
        return run_pipette(p, getattr(args, "out", None))
    except ValidityStop as stop:
        raise SystemExit(f"dolfinx_cell: {stop}") from None
    except ContactError as err:
        msg = " ".join(str(err).split())
        raise SystemExit(f"dolfinx_cell: error: {msg}") from None
