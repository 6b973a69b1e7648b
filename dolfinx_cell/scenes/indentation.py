"""AFM indentation of a cell: a rigid bead or cone pushed in by a ramp-and-hold depth.

The tip (:data:`TIPS`) is a spherical bead of radius R_b
(:class:`~dolfinx_cell.scene.obstacles.Sphere`) or a cone of half-angle α ending in a
spherical cap of radius R_t (:func:`~dolfinx_cell.scene.shapes.conical_tip`); it first
touches the cell on the axis at t = 0 and moves down by δ(t) = depth · min(t / t_ramp, 1),
then holds until t_ramp + t_hold (a force-relaxation test). The cell (:data:`CELLS`) is

* ``layer``: a spread cell, a flat layer of thickness h and radius ``width`` (free at its
  rim) on a rigid substrate, ``bonded`` to it (u = 0 at the bottom) or ``frictionless``
  (u_z = 0 there, free to slide);
* ``sphere``: a round cell of radius R_c resting on a rigid flat substrate (a
  frictionless :class:`~dolfinx_cell.scene.obstacles.Plane` at its lower pole), held only
  by the two contacts.

The meshes are refined around the points of contact (:mod:`dolfinx_cell.meshes.point_refined`):
the size is ``h_surface`` within :data:`CORE` times the reference contact radius there,
and grows to ``h`` over :data:`REFINE_WIDTH`. Contact is frictionless, by multipliers
(exact) or by a penalty, with the gap and normal of the curved tip exact in the current
configuration. Small strain is the default (the closed-form references are linear
theory); ``kinematics=finite-strain`` for deep indentations.

Observables: the force on the tip F (positive when it pushes), its depth δ, the tip's
contact radius a (the largest current r of a node in contact with it: it is short of the
true radius by less than one node spacing), and the force–depth curve (the series of
(δ, F)). Each row also has the closed-form reference of :mod:`.indentation_reference`.

Units: µm, s, Pa; forces in nN (1 Pa·µm² = 1 pN). Mesh sizes are fractions of the cell's
size L: the layer's thickness, or the sphere's radius.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields
from typing import Any

import numpy as np

from ..constitutive.fields import PiecewiseLinear
from ..constitutive.kinematics import kinematics_reason
from ..constitutive.materials import SOLID_MODELS, GeneralizedMaxwell, solid
from ..param_groups import ParamsBase, flat_dict, group, parameters
from ..params import choice
from ..runner import Record
from ..scene import Discretization, Geometry, Outputs, Scene
from ..scene.loads import Symmetry
from ..scene.obstacles import Moving, Plane, Sphere
from ..scene.parameters import ContactParams, KinematicsParams, MeshParams, SteppingParams
from ..scene.shapes import conical_tip
from ..validation import check_int, check_nu, check_unused
from . import indentation_reference as ref

__all__ = ["CELLS", "CORE", "OBSERVABLES", "REPORT", "SERIES", "IndentationParams", "Params",
           "geometry", "indentation_material", "observe", "observers", "scene", "summarize",
           "tip", "adapt_observable", "decisive_end"]

PN_PER_NN = 1e3
TIPS = ("sphere", "cone")
CELLS = ("layer", "sphere")
SUBSTRATES = ("frictionless", "bonded")
MODELS = SOLID_MODELS
#: the uniformly refined zone's radius over the reference contact radius
CORE = 1.6
#: width of the band over which the mesh size grows from h_surface to h, / L
REFINE_WIDTH = 0.5
#: the deepest indentation, as a fraction of the bead radius and of the cell's size L
DEPTH_MAX = 0.5


@parameters
class IndentationParams(ParamsBase):
    """Parameters of the indentation scene (µm, s, Pa; mesh sizes are fractions of the
    cell's size L, the layer's thickness or the sphere's radius). Validated when built."""

    tip: str = choice("sphere", TIPS)  # sphere (a bead) | cone (with a rounded end)
    bead_radius: float = 2.5  # sphere tip: bead radius R_b (µm)
    half_angle: float = 70.0  # cone tip: half-angle α between the axis and the flank (deg)
    tip_radius: float = 0.2  # cone tip: radius R_t of its rounded end (µm)
    cell: str = choice("layer", CELLS)  # layer (a spread cell) | sphere (a round cell)
    thickness: float = 5.0  # layer: thickness h (µm)
    width: float = 50.0  # layer: radius of the modelled layer, free at its rim (µm)
    radius: float = 5.0  # sphere cell: its radius R_c (µm)
    substrate: str = choice("frictionless", SUBSTRATES)  # layer's base: frictionless | bonded
    depth: float = 0.5  # indentation depth at the end of the ramp (µm)
    t_ramp: float = 1.0  # duration of the ramp (s)
    t_hold: float = 0.0  # duration of the hold after it (s)
    model: str = choice("elastic", MODELS)  # elastic | kv | sls
    E: float = 1000.0  # Young's modulus (Pa; the SLS's equilibrium spring E0)
    nu: float = 0.49  # Poisson ratio (every branch's)
    eta: float = 1000.0  # kv: dashpot η; sls: the branch's η1 (Pa·s)
    E1: float = 1000.0  # sls: the Maxwell branch's spring (Pa)
    contact_options: ContactParams = group(ContactParams(),
                                           offer=("contact", "penalty_factor"))
    mesh: MeshParams = group(MeshParams(h=0.1, h_surface=0.02, degree=2, order=2),
                             offer=("h", "h_surface", "degree"))
    stepping: SteppingParams = group(SteppingParams(), offer=("dt", "rtol"))
    kinematics_options: KinematicsParams = group(
        KinematicsParams("small-strain"), offer=("kinematics",),
        choices={"kinematics": ("small-strain", "finite-strain")},
        why="the updated-mesh emulation is not offered for indentation")

    @property
    def t_end(self) -> float:
        """The end of the run, t_ramp + t_hold (s)."""
        return self.t_ramp + self.t_hold

    @property
    def size(self) -> float:
        """The cell's size L (µm): the layer's thickness or the sphere's radius."""
        return self.thickness if self.cell == "layer" else self.radius

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (the rules across fields; before
        any mesh or solve)."""
        names = {f.name for f in fields(self)}
        for unused, reason in (
                ({"elastic": {"eta", "E1"}, "kv": {"E1"}, "sls": set()}[self.model],
                 f"model={self.model!r}"),
                ({"half_angle", "tip_radius"} if self.tip == "sphere" else {"bead_radius"},
                 f"tip={self.tip!r}"),
                ({"radius"} if self.cell == "layer" else {"thickness", "width", "substrate"},
                 f"cell={self.cell!r}")):
            check_unused(self, names - unused, reason)
        for name in ("bead_radius", "thickness", "width", "radius", "depth", "t_ramp", "E",
                     "eta", "E1"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {name}={v}")
        if not 5.0 <= self.half_angle <= 85.0:  # beyond: a needle, or a flat punch's edge
            raise ValueError(f"half_angle must lie in [5, 85] degrees, got "
                             f"half_angle={self.half_angle}")
        if not (math.isfinite(self.tip_radius) and self.tip_radius > 0):
            raise ValueError(f"tip_radius must be > 0 (a sharp apex has no normal), got "
                             f"tip_radius={self.tip_radius}")
        if not (math.isfinite(self.t_hold) and self.t_hold >= 0):
            raise ValueError(f"t_hold must be >= 0, got t_hold={self.t_hold}")
        check_nu(self.nu)
        limit, of = DEPTH_MAX * self.size, (
            f"the layer's thickness {self.size:g}" if self.cell == "layer" else
            f"the cell's radius {self.size:g}")
        if self.tip == "sphere" and self.bead_radius < self.size:
            limit, of = DEPTH_MAX * self.bead_radius, f"the bead radius {self.bead_radius:g}"
        if self.depth > limit:
            raise ValueError(f"depth must be at most {limit:g} µm ({DEPTH_MAX:g} x {of} µm), "
                             f"got depth={self.depth}")
        if self.cell == "layer" and self.width < max(self.thickness, 4 * core_radius(self)):
            raise ValueError(f"width must be at least the thickness and 4x the refined "
                             f"zone's radius ({max(self.thickness, 4 * core_radius(self)):.3g}"
                             f" µm), got width={self.width}")
        kind, size = geometry(self)
        self.mesh.check_cells(kind, REFINE_WIDTH, **{k: v / self.size for k, v in size.items()})
        check_int("degree", self.degree, 1, 2)  # contact: P1 or P2 nodes
        self.stepping.check_dt_max(self.t_ramp, " (t_ramp)")


def core_radius(p: IndentationParams) -> float:
    """The radius (µm) of the uniformly refined zone around each point of contact."""
    return CORE * max(ref.contact_radii(p, p.depth))


def geometry(p: IndentationParams) -> tuple[str, dict[str, float]]:
    """The mesh kind and its sizes (µm)."""
    if p.cell == "layer":
        return "layer", {"width": p.width, "height": p.thickness, "core": core_radius(p)}
    return "half_disk_poles", {"radius": p.radius, "core": core_radius(p)}


def indentation_material(p: IndentationParams) -> GeneralizedMaxwell:
    """The cell's law: elastic E, Kelvin–Voigt (E, η) or SLS (E, E1, η)."""
    return solid(p.model, p.E, p.nu, p.eta, p.E1)


def tip(p: IndentationParams) -> Moving:
    """The tip, touching the cell's top (z = h, or z = R_c) at t = 0, moving down."""
    top = p.thickness if p.cell == "layer" else p.radius
    body = (Sphere(top + p.bead_radius, p.bead_radius) if p.tip == "sphere"
            else conical_tip(top, p.half_angle, p.tip_radius))
    path = PiecewiseLinear.of([0.0, p.t_ramp], [0.0, p.depth])
    return Moving(body, path, (0.0, -1.0))


def scene(p: IndentationParams, outputs: Outputs = Outputs()) -> Scene:
    """The scene of parameters ``p``."""
    L = p.size
    kind, size = geometry(p)
    obstacles: tuple[Any, ...]
    contact_on: tuple[str, ...]
    if p.cell == "layer":
        bottom = (Symmetry("bottom", 0), Symmetry("bottom", 1)) if p.substrate == "bonded" \
            else (Symmetry("bottom", 1),)
        constraints, obstacles, contact_on = (Symmetry("axis", 0), *bottom), (tip(p),), ("top",)
    else:
        substrate = Plane((0.0, -p.radius), (0.0, 1.0))
        constraints, obstacles = (Symmetry("axis", 0),), (tip(p), substrate)
        contact_on = ("surface_upper", "surface_lower")
    return Scene(
        name="indentation",
        geometry=Geometry(kind, size, p.mesh.spec(L, REFINE_WIDTH)),
        material=indentation_material(p),
        loads=(),
        constraints=constraints,
        obstacles=obstacles,
        contact=p.contact_options.settings(contact_on, p.E, p.mesh.surface * L, L,
                                           dt_min=1e-3 * p.t_ramp),
        time=p.stepping.grid(p.t_end),
        discretization=Discretization(degree=p.degree, kinematics=p.kinematics),
        outputs=outputs,
        units="physical",
    )


def observe(sim: Any, p: IndentationParams) -> dict[str, float]:
    """Depth, the tip's force and contact radius, the substrate's force (a sphere cell),
    the largest penetration and the closed-form reference force.

    The forces are the walls' reactions, the balance's nodal residual at the contact
    nodes (what the solve applied: the tip's and the substrate's balance to round-off).
    """
    d = sim.obstacles[0].travel(sim.t)
    nd = sim.contact_nodes()
    # the tip acts on the layer's top, or on the sphere's upper half (the substrate below)
    upper = np.ones(len(nd["y"]), dtype=bool) if p.cell == "layer" else nd["y"][:, 1] > 0
    touching = nd["y"][upper & nd["active"]]
    row = {"t": float(sim.t), "depth_um": d,
           "force_nN": -float(np.sum(nd["reaction"][upper, 1])) / PN_PER_NN,
           "contact_radius_um": float(touching[:, 0].max()) if len(touching) else 0.0,
           "reference_force_nN": float(ref.reference_forces(p, sim.t)[0]) / PN_PER_NN,
           "max_penetration_um": sim.max_penetration()}
    if p.cell == "sphere":
        row["substrate_force_nN"] = float(np.sum(nd["reaction"][~upper, 1])) / PN_PER_NN
    return row


def summarize(p: IndentationParams, rec: Record) -> dict[str, Any]:
    """The state at the end of the ramp and at the end, and the series."""
    rows = rec.rows
    at_ramp = next(r for r in rows if r["t"] >= p.t_ramp * (1 - 1e-12))
    c = rec.simulation.counters
    pen_um = max(r["max_penetration_um"] for r in rows)
    ref_f = at_ramp["reference_force_nN"]
    return {
        "params": flat_dict(p),
        "depth_um": at_ramp["depth_um"],
        "force_nN": at_ramp["force_nN"],
        "contact_radius_um": at_ramp["contact_radius_um"],
        "reference_force_nN": ref_f,
        "reference": ref.reference_name(p),
        "force_over_reference": at_ramp["force_nN"] / ref_f if ref_f else math.nan,
        "final_force_nN": rows[-1]["force_nN"],
        "max_penetration": pen_um / p.size,
        "max_penetration_um": pen_um,
        "penetration_of_depth": pen_um / p.depth,
        "kinematics": p.kinematics,
        "kinematics_reason": kinematics_reason(
            p.kinematics, "small-strain", "the closed-form references are linear theory "
            "(the strain under the tip is of order a/R: finite-strain for deep indentation)"),
        "newton_iterations_total": c.newton_iterations + c.active_set_iterations,
        "step_cuts": c.step_cuts,
        "num_dofs": rec.simulation.num_dofs(),
        "run_time_s": rec.wall_time,
        "series": rows,
        "force_depth": [[r["depth_um"], r["force_nN"]] for r in rows],
    }


class IndentationObserver:
    """Observer: :func:`observe` at every output time."""

    def __init__(self, p: IndentationParams):
        self.p = p

    def __call__(self, sim: Any) -> dict[str, float]:
        return observe(sim, self.p)


def observers(p: IndentationParams) -> list[IndentationObserver]:
    """The observers of a run (the contract's run and simulate are derived from them:
    ``contract.load("indentation").run(p)``, ``.simulate(p, grid)``)."""
    return [IndentationObserver(p)]


def decisive_end(p: IndentationParams, summary: dict[str, Any]) -> IndentationParams | None:
    """The parameters of a run that ends once the spatial observables are decided, for
    the spatial estimate's companion (:mod:`dolfinx_cell.space_error`), given the run's
    ``summary``; None: they are decided at t_end. The force at the end of the ramp is
    the observable: the hold after it is not run."""
    return None if p.t_hold == 0 else dataclasses.replace(p, t_hold=0.0)


def adapt_observable(p: IndentationParams) -> tuple[str, str, None]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("force_nN", "peak", None)  # the force at the end of the ramp: its peak


#: the record's columns a fit can compare with data (the first is the default)
OBSERVABLES = ("force_nN", "contact_radius_um")
#: the key results the CLI prints, and the time series (printed by --json only with --series)
REPORT = (("depth_um", "depth at the end of the ramp", "µm"),
          ("force_nN", "force on the tip there", "nN"),
          ("reference_force_nN", "  closed-form reference (see 'reference')", "nN"),
          ("force_over_reference", "  ratio", ""),
          ("contact_radius_um", "contact radius", "µm"),
          ("final_force_nN", "force at the end of the hold", "nN"),
          ("max_penetration", "largest penetration / L", ""),
          ("run_time_s", "run time", "s"))
SERIES = ("series", "force_depth")
#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("force_nN",)
Params = IndentationParams
