"""Micropipette aspiration: a cell sucked into a straight pipette with a rounded mouth.

The pipette (:func:`~dolfinx_cell.scene.shapes.pipette`) is a rigid, frictionless glass
tube of inner radius Rp and wall thickness w whose mouth faces −z; both edges of its end
face are rounded with radius ρ (``fillet``). The cell (:data:`CELLS`) is

* ``sphere``: a round cell of radius Rc centred at the origin, touching the inner fillet
  at t = 0 (the end face at z_m = √((Rc + ρ)² − (Rp + ρ)²) − ρ), held only by the contact:
  the suction pulls it into the bore and the mouth holds it back (no point of it is
  fixed; the multipliers start from the node nearest the wall, the penalty from a rigid
  shift, see :mod:`dolfinx_cell.discrete.contact`);
* ``layer``: a flat block of thickness and radius R (``radius``) whose top is flush with
  the end face (z_m = R) and whose bottom is bonded: Theret's half-space, far larger than
  the pipette.

A suction ΔP(t) = ``dp`` · min(t / t_ramp, 1), then held for ``t_hold``, acts on the part
of the surface inside the pipette (:class:`Suction`). With finite strain it is a
follower load evaluated at the current position x = X + u, so it moves with the surface
as the cell enters; with small strain at the reference position. The sucked part is
bounded by the *seal line*: the line through the fillet's centre C and the point of
first contact (towards the sphere's centre, or straight down for the layer), with a
smooth band of half-width ρ/2 across it. That line lies in the contact zone, where a
frictionless wall carries any normal traction by its contact pressure: suction applied
there changes the wall's force, not the deformation, so the band's position and width
do not matter while the zone covers it (docs/aspiration.md measures it).

The law is elastic, Kelvin–Voigt or SLS (:func:`~dolfinx_cell.constitutive.materials.solid`);
with ``T0`` > 0 a cortical tension acts on the sphere's current surface
(:class:`~dolfinx_cell.scene.SurfaceTension`, prestressed so the rest state is an
equilibrium). A liquid drop is a Kelvin–Voigt law with a tiny spring E ≪ T0/Rc, its
viscosity η, ν near 1/2 and ``formulation='mixed'`` (u–p, no locking).

Observables: the projection Lp = (tip's current z) − z_m (the tip is the material pole
on the axis), Lp / Rp, the cell's outer radius, the wall's axial force on the cell,
the contact nodes (count, innermost and outermost current r), the largest penetration,
the smallest det F, the tension and the area. References: Theret's half-space
projection 3ΦΔP Rp/(2πE) (Φ = 2.1) and, with a tension, the liquid drop at the rounded
mouth (:mod:`.aspiration_reference`). The run stops with one line when the cell inverts,
when a sphere loses every contact (it moved away as a rigid body, out of the suction's
reach: a spurious equilibrium a soft penalty can reach) or when Lp reaches
``stop_length`` · Rp.

Units: µm, s, Pa; tension pN/µm (= Pa·µm); forces nN (1 Pa·µm² = 1 pN). Mesh sizes are
fractions of the cell's size R (its radius, or the block's thickness).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import ufl

from ..analytic.tension import (
    THERET_PHI_TYPICAL,
    drop_aspiration_threshold,
    theret_projection,
)
from ..constitutive.fields import PiecewiseLinear
from ..constitutive.materials import SOLID_MODELS, GeneralizedMaxwell, solid
from ..discrete.deformation import Deformation, inversion
from ..param_groups import ParamsBase, group, parameters
from ..params import choice
from ..scene import Discretization, Geometry, Outputs, Scene, SurfaceTension
from ..scene.loads import NormalTraction, Symmetry
from ..scene.parameters import ContactParams, KinematicsParams, MeshParams, SteppingParams
from ..scene.shapes import pipette
from ..validation import check_int, check_nu, check_unused
from . import aspiration_reference as ref
from .aspiration_output import OBSERVABLES, REPORT, SERIES, summarize

#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("Lp_um",)

__all__ = ["CELLS", "CORE", "OBSERVABLES", "PHI", "REPORT", "SEAL_BAND", "SERIES",
           "SPACE_OBSERVABLES",
           "AspirationObserver", "AspirationParams", "Params", "Suction", "aspiration_material",
           "drop_threshold", "geometry", "observe", "observers", "pipette_of", "scene",
           "suction", "suction_force", "summarize", "tip_point", "adapt_observable"]

PN_PER_NN = 1e3
CELLS = ("sphere", "layer")
FORMULATIONS = ("displacement", "mixed")
PHI = THERET_PHI_TYPICAL  # Theret's wall function for a wall of about Rp or more
#: the refined zone around the mouth: CORE · (Rp + w) from the pole (the block's top)
CORE = 1.3
#: width of the band over which the mesh size grows from h_surface to h, / R
REFINE_WIDTH = 0.5
#: half-width of the suction's band across the seal line, / ρ
SEAL_BAND = 0.5


@parameters
class AspirationParams(ParamsBase):
    """Parameters of the aspiration scene (µm, s, Pa; mesh sizes are fractions of the
    cell's size R). Validated when built."""

    cell: str = choice("sphere", CELLS)  # sphere (a round cell) | layer (Theret's half-space)
    radius: float = 4.0  # sphere: cell radius Rc; layer: the block's thickness and radius (µm)
    pipette_radius: float = 1.0  # inner radius Rp of the pipette (µm)
    wall: float = 1.0  # wall thickness w of the pipette (µm)
    fillet: float = 0.1  # radius ρ of the mouth's rounded inner and outer edges (µm), ≤ w/2
    dp: float = 50.0  # suction ΔP (Pa), ramped from 0 over t_ramp, then held
    t_ramp: float = 1.0  # duration of the ramp (s)
    t_hold: float = 0.0  # duration of the hold after it (s)
    model: str = choice("elastic", SOLID_MODELS)  # elastic | kv | sls
    E: float = 500.0  # Young's modulus (Pa; the spring of kv, the equilibrium spring of sls)
    nu: float = 0.49  # Poisson ratio
    eta: float = 500.0  # kv: dashpot η; sls: the branch's η1 (Pa·s)
    E1: float = 500.0  # sls: the Maxwell branch's spring (Pa)
    T0: float = 0.0  # cortical tension on the sphere's surface (pN/µm); 0: none
    formulation: str = choice("displacement", FORMULATIONS)  # displacement | mixed (u-p)
    stop_length: float = 3.0  # stop the run once Lp >= stop_length * Rp
    contact_options: ContactParams = group(
        ContactParams(), offer=("contact", "penalty_factor", "dt_min", "max_iterations"))
    mesh: MeshParams = group(MeshParams(h=0.2, h_surface=0.025, degree=2, order=2),
                             offer=("h", "h_surface", "degree"))
    stepping: SteppingParams = group(SteppingParams(dt=0.25), offer=("dt", "rtol"))
    kinematics_options: KinematicsParams = group(
        KinematicsParams("finite-strain"), offer=("kinematics",),
        choices={"kinematics": ("small-strain", "finite-strain")},
        why="the updated-mesh emulation is not offered for aspiration")

    @property
    def t_end(self) -> float:
        """The end of the run, t_ramp + t_hold (s)."""
        return self.t_ramp + self.t_hold

    @property
    def z_mouth(self) -> float:
        """The end face's height z_m (µm)."""
        if self.cell == "layer":
            return self.radius
        return ref.first_contact_mouth(self.radius, self.pipette_radius, self.fillet)

    @property
    def rest_projection(self) -> float:
        """Lp at rest (µm): the sphere's cap above z_m, 0 for the layer."""
        return self.radius - self.z_mouth if self.cell == "sphere" else 0.0

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (the rules across fields; before
        any mesh or solve)."""
        names = {f.name for f in fields(self)}
        check_unused(self, names - {"elastic": {"eta", "E1"}, "kv": {"E1"},
                                    "sls": set()}[self.model], f"model={self.model!r}")
        for name in ("radius", "pipette_radius", "wall", "fillet", "dp", "t_ramp", "E", "eta",
                     "E1", "stop_length"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {name}={v}")
        for name in ("t_hold", "T0"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0, got {name}={v}")
        check_nu(self.nu)
        if self.fillet > 0.5 * self.wall:  # the inner and the outer edge share the face
            raise ValueError(f"fillet must be at most wall/2 = {0.5 * self.wall:g} µm (both "
                             f"edges of the end face are rounded), got fillet={self.fillet}")
        Rp, R = self.pipette_radius, self.radius
        if self.cell == "sphere" and not Rp + self.fillet < R:
            raise ValueError(f"pipette_radius + fillet must be smaller than the cell's radius "
                             f"{R:g} µm, got pipette_radius={Rp}")
        if self.cell == "layer" and not CORE * (Rp + self.wall) <= 0.5 * R:
            raise ValueError(f"the layer must be large against the pipette: radius >= "
                             f"{2 * CORE * (Rp + self.wall):.3g} µm (2 x {CORE} x "
                             f"(pipette_radius + wall)), got radius={R}")
        self._validate_law()
        kind, size = geometry(self)
        self.mesh.check_cells(kind, REFINE_WIDTH, **{k: v / R for k, v in size.items()})
        check_int("degree", self.degree, 1, 2)  # contact: P1 or P2 nodes
        self.stepping.check_dt_max(self.t_ramp, " (t_ramp)")
        if self.stop_length * Rp <= self.rest_projection:
            raise ValueError(f"stop_length must exceed the rest projection / Rp = "
                             f"{self.rest_projection / Rp:.3g}, got stop_length="
                             f"{self.stop_length}")

    def _validate_law(self) -> None:
        if self.formulation == "mixed" and self.model == "sls":
            raise ValueError("formulation='mixed' takes model 'elastic' or 'kv' (no Maxwell "
                             "branch), got model='sls'")
        if self.T0 == 0:
            return
        if self.cell != "sphere":
            raise ValueError(f"T0={self.T0:g} needs cell='sphere' (a closed cortex), got "
                             f"cell={self.cell!r}")
        if self.kinematics != "finite-strain":
            raise ValueError(f"T0={self.T0:g} acts on the current area: it needs "
                             f"kinematics='finite-strain', got kinematics={self.kinematics!r}")
        bulk3 = self.E / (1.0 - 2.0 * self.nu)  # 3K, K = E κ₁ the spring's bulk modulus
        if not 2.0 * self.T0 / self.radius < bulk3:
            raise ValueError(
                f"T0={self.T0:g} pN/µm is too large for the cell's bulk modulus: the "
                f"prestressed rest state is unstable unless 2 T0/Rc = "
                f"{2 * self.T0 / self.radius:.3g} Pa < 3K = E/(1 - 2 nu) = {bulk3:.3g} Pa "
                f"(raise E or nu; nu near 0.5 with formulation='mixed')")


Params = AspirationParams


def geometry(p: AspirationParams) -> tuple[str, dict[str, float]]:
    """The mesh kind and its sizes (µm), refined around the top (the mouth)."""
    core = CORE * (p.pipette_radius + (p.wall if p.cell == "layer" else 2.0 * p.fillet))
    if p.cell == "layer":
        return "layer", {"width": p.radius, "height": p.radius, "core": core}
    return "half_disk_poles", {"radius": p.radius, "core": core}


def aspiration_material(p: AspirationParams) -> GeneralizedMaxwell:
    """The cell's law: elastic E, Kelvin–Voigt (E, η) or SLS (E, E1, η)."""
    return solid(p.model, p.E, p.nu, p.eta, p.E1)


def pipette_of(p: AspirationParams) -> Any:
    """The pipette, its end face at z_m, both edges rounded by ρ, drawn far above the
    longest projection."""
    length = (p.stop_length + 2.0) * p.pipette_radius + p.radius
    return pipette(p.pipette_radius, p.wall, p.fillet, p.z_mouth, length,
                   outer_fillet_radius=p.fillet)


@dataclass(frozen=True)
class Suction:
    """ΔP on the sucked side of the seal line, a profile of position (UFL or numpy).

    The seal line passes through the fillet's centre C along the unit direction d (from
    C to the point of first contact); s(x) = d_r (x_z − C_z) − d_z (x_r − C_r) is the
    signed distance from it, negative inside. The indicator is 1 for s ≤ −b, 0 for
    s ≥ b and the smoothstep t²(3 − 2t), t = (b − s)/(2b), between (b = ``band``): C¹,
    with a bounded derivative everywhere (the load's Jacobian at the current position).
    """

    amplitude: float  # ΔP (Pa); positive pulls the surface outwards
    center: tuple[float, float]  # the fillet's centre C
    direction: tuple[float, float]  # d, unit, from C to the point of first contact
    band: float  # half-width b of the band (µm)

    def side(self, x: Any) -> Any:
        """s(x) (UFL for a UFL vector; numpy for an (m, 2) array)."""
        (dr, dz), (cr, cz) = self.direction, self.center
        if isinstance(x, np.ndarray):
            return dr * (x[:, 1] - cz) - dz * (x[:, 0] - cr)
        return dr * (x[1] - cz) - dz * (x[0] - cr)

    def shape(self, x: Any) -> Any:
        """The indicator of the sucked side (module docstring)."""
        s = self.side(x)
        if isinstance(x, np.ndarray):
            t = np.clip((self.band - s) / (2.0 * self.band), 0.0, 1.0)
        else:
            t = ufl.max_value(ufl.min_value((self.band - s) / (2.0 * self.band), 1.0), 0.0)
        return t * t * (3.0 - 2.0 * t)

    def __call__(self, x: Any) -> Any:
        return self.amplitude * self.shape(x)


def suction(p: AspirationParams) -> Suction:
    """The suction profile of ``p``: the seal line through C towards the sphere's centre
    (the origin), or straight down (the layer's flat top)."""
    C = np.array([p.pipette_radius + p.fillet, p.z_mouth + p.fillet])
    d = -C / np.linalg.norm(C) if p.cell == "sphere" else np.array([0.0, -1.0])
    return Suction(float(p.dp), (float(C[0]), float(C[1])), (float(d[0]), float(d[1])),
                   SEAL_BAND * p.fillet)


def _surfaces(p: AspirationParams) -> tuple[str, ...]:
    return ("top",) if p.cell == "layer" else ("surface_lower", "surface_upper")


def scene(p: AspirationParams, outputs: Outputs = Outputs()) -> Scene:
    """The scene of parameters ``p``."""
    kind, size = geometry(p)
    surfaces = _surfaces(p)
    finite = p.kinematics == "finite-strain"
    load = NormalTraction(surfaces, suction(p), PiecewiseLinear.of([0.0, p.t_ramp], [0.0, 1.0]),
                          label="suction ΔP", follower=True, current=finite)
    constraints: tuple[Symmetry, ...] = (Symmetry("axis", 0),)
    if p.cell == "layer":
        constraints += (Symmetry("bottom", 0), Symmetry("bottom", 1))
    # the penalty's scale: the spring, or the tension's Laplace pressure where it dominates
    modulus = p.E + p.T0 / p.radius
    return Scene(
        name="aspiration",
        geometry=Geometry(kind, size, p.mesh.spec(p.radius, REFINE_WIDTH)),
        material=aspiration_material(p),
        loads=(load,),
        constraints=constraints,
        obstacles=(pipette_of(p),),
        contact=p.contact_options.settings(surfaces, modulus, p.mesh.surface * p.radius,
                                           p.radius),
        time=p.stepping.grid(p.t_end),
        tension=SurfaceTension(surfaces, p.T0) if p.T0 > 0 else None,
        discretization=Discretization(degree=p.degree, kinematics=p.kinematics,
                                      formulation=p.formulation),
        outputs=outputs,
        units="physical",
    )


def tip_point(p: AspirationParams) -> np.ndarray:
    """The material point of the tip: the sphere's pole, the block's top on the axis."""
    return np.array([[0.0, p.radius * (1.0 - 1e-12)]])


def observe(sim: Any, p: AspirationParams) -> dict[str, float]:
    """The projection, the outer radius, the wall's force and the contact state."""
    tip = float(p.radius + sim.point_values(tip_point(p))[0, 1])
    Lp = tip - p.z_mouth
    nd = sim.contact_nodes()
    act = nd["y"][nd["active"]]
    dp = float(sim.load_factors()[0]) * p.dp
    row = {"t": float(sim.t), "dp_pa": dp, "Lp_um": Lp, "Lp_over_Rp": Lp / p.pipette_radius,
           "aspirated_um": Lp - p.rest_projection,
           "theret_um": theret_projection(dp, p.E, p.pipette_radius, PHI),
           "outer_radius_um": float(nd["y"][:, 0].max()),
           "wall_force_nN": -float(sim.contact_force()[1]) / PN_PER_NN,
           "active_nodes": int(len(act)),
           "seal_inner_um": float(act[:, 0].min()) if len(act) else 0.0,
           "seal_outer_um": float(act[:, 0].max()) if len(act) else 0.0,
           "max_penetration_um": sim.max_penetration() if sim.t > 0 else 0.0}
    if sim.tension is not None:
        row.update(tension=sim.tension.tension(), area_ratio=sim.tension.area() / sim.tension.A0)
    return row


class AspirationObserver:
    """Observer: :func:`observe`, the smallest det F; :meth:`stop` ends the run when the
    cell inverts, a sphere loses contact (no node touches the wall: it moved away as a
    rigid body, out of the suction's reach), or the projection reaches ``stop_length`` ·
    Rp."""

    def __init__(self, p: AspirationParams):
        self.p = p
        self.deform: Any = None

    def start(self, sim: Any) -> None:
        self.deform = Deformation(sim)

    def __call__(self, sim: Any) -> dict[str, float]:
        row = observe(sim, self.p)
        row["min_jacobian"] = self.deform.evaluate()[2]
        return row

    def stop(self, row: dict[str, Any]) -> str | None:
        """Why the run ends at ``row`` (None: it goes on)."""
        why = inversion(row["min_jacobian"])
        if why is not None:
            return f"run stopped at t={row['t']:.6g} s: {why}"
        if self.p.cell == "sphere" and row["t"] > 0 and row["active_nodes"] == 0:
            # nothing else holds a sphere: without contact it moved away from the mouth
            # as a rigid body, out of the suction's reach (an equilibrium, but not this one)
            return (f"run stopped at t={row['t']:.6g} s: the cell lost contact with the "
                    f"pipette (Lp = {row['Lp_um']:.4g} µm; a penalty too soft to hold it?)")
        if row["Lp_over_Rp"] >= self.p.stop_length:
            return (f"run stopped at t={row['t']:.6g} s: the projection reached Lp = "
                    f"{row['Lp_over_Rp']:.4g} Rp >= stop_length = {self.p.stop_length:g} Rp "
                    f"(at dp = {row['dp_pa']:.4g} Pa)")
        return None


def observers(p: AspirationParams) -> list[AspirationObserver]:
    """The observers of a run (the contract derives run and simulate from them)."""
    return [AspirationObserver(p)]


def adapt_observable(p: AspirationParams) -> tuple[str, str, None]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("Lp_um", "end", None)  # the projection at the end


def suction_force(sim: Any, p: AspirationParams) -> float:
    """The suction's axial resultant on the cell (nN, towards the pipette) at the current
    state: ∫ ΔP(t) I(x) n_z da over the current surface, with the load's own quadrature
    (one form; the JIT cache serves later calls). With the cell held only by the wall it
    balances ``wall_force_nN``."""
    from dolfinx import fem
    from mpi4py import MPI

    u, x, N = sim.u, ufl.SpatialCoordinate(sim.mesh), ufl.FacetNormal(sim.mesh)
    finite = p.kinematics == "finite-strain"
    at, n = (x + u, sim.kin.nanson(u, N)) if finite else (x, N)
    ids = tuple(sim.facet_id(b) for b in _surfaces(p))
    prof = suction(p)
    form = fem.form(prof.shape(at) * n[1] * sim.kin.weight() * sim.ds(ids))
    value = sim.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)
    return float(sim.load_factors()[0]) * p.dp * float(value) / PN_PER_NN


def drop_threshold(p: AspirationParams) -> dict[str, float]:
    """The liquid drop's thresholds (Pa): at the rounded mouth and at a sharp edge."""
    Rp, Rc = p.pipette_radius, p.radius
    return {"threshold_pa": ref.fillet_threshold(Rp, Rc, p.fillet, p.T0).dP,
            "threshold_sharp_pa": drop_aspiration_threshold(Rp, Rc, p.T0)}
