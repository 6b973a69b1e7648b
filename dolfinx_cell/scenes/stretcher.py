"""The optical stretcher of thesis chapter 4: a suspended fibroblast under σ0 cosⁿθ.

The cell is a sphere of radius R, axisymmetric about the laser axis z, with the
equatorial symmetry plane: a quarter disk in (r, z) with ``axis`` (u_r = 0) and
``equator`` (u_z = 0) symmetries. The mesh has an interface at ρc = 1 − cortex fraction
(and at the nucleus radius if there is one), so the kink of the material profile lies on
element edges.

Every point is a three-parameter fluid (k, η1, η2; ν = 0.49) whose parameters follow
the cortex-to-cytoplasm profile of eq. 80–83
(:class:`~dolfinx_cell.constitutive.fields.RadialProfile`,
forms exp | linear | log, steepness α). Parameter sets: Table 4.2 (separate fits to the
0.2 s and 2.5 s loadings) and Table 4.3 (remodeling: η1 ramps linearly ×20 between τ1 and
τ1 + τ2, eq. 85, τ1 = τ2 = 0.2 s). The load is σ0 cosⁿθ normal to the surface, on from
0 to t_load, over a total time of 6 s by default.

Units: physical (µm, s, Pa). In this linear small-strain model the strains do not depend
on R (all lengths scale out), only the displacements do; R defaults to 13.75 µm (the
mid-range NIH/3T3 radius of Table 4.4). Mesh sizes are fractions of R.

σ0 is not given by the thesis. The default σ0 = 7.5 Pa gives a peak axial strain of about
3 % for the default run (Table 4.3 remodeling set, n = 18, 20 % cortex, 2.5 s load),
inside the "< 6 % up to 2.5 s" the thesis states; strains are linear in σ0.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from .. import runner
from ..constitutive.fields import Field, RadialProfile, Regionwise, Scaled, delayed_ramp, step
from ..constitutive.kinematics import kinematics_reason
from ..constitutive.materials import GeneralizedMaxwell, fluid3
from ..discrete.observables import AxisStrains, SpringVonMises
from ..param_groups import flat_dict
from ..runner import Record
from ..scene import Discretization, Geometry, Outputs, Scene, TimeGrid
from ..scene.loads import NormalTraction, Symmetry, cos_power_profile
from .stretcher_params import FORMS, PARAMETER_SETS, REFINE_WIDTH, REMODEL_FIELDS, StretcherParams

__all__ = [
    "FORMS",
    "OBSERVABLES",
    "PARAMETER_SETS",
    "REMODEL_FIELDS",
    "TANGENT_FIELDS",
    "Params",
    "StretcherObserver",
    "StretcherParams",
    "linear_observable",
    "material_of",
    "plot_strains",
    "run",
    "run_stretcher",
    "simulate",
    "stretcher_material",
    "stretcher_scene",
    "summarize",
    "adapt_observable", "decisive_end",
]


def _profile(p: StretcherParams, cortex: float, cyto: float) -> RadialProfile:
    return RadialProfile(cortex, cyto, p.rho_c, p.alpha, p.profile, p.radius)


def stretcher_material(p: StretcherParams) -> GeneralizedMaxwell:
    """The 3pF with profiled parameters (and a nucleus region if asked for)."""
    (k_co, e1_co, e2_co), (k_cy, e1_cy, e2_cy) = p.region_material("cortex"), \
        p.region_material("cyto")
    k: Field = _profile(p, k_co, k_cy)
    eta2: Field = _profile(p, e2_co, e2_cy)
    if p.remodel is None:
        eta1: Field = _profile(p, e1_co, e1_cy)
    else:  # eq. 85: each region's η1 ramps on its own schedule, the profile weight fixed
        f_co, f_cy, tau1, tau2 = p.remodel
        eta1 = (Scaled(_profile(p, 1.0, 0.0), delayed_ramp(e1_co, f_co, tau1, tau2))
                + Scaled(_profile(p, 0.0, 1.0), delayed_ramp(e1_cy, f_cy, tau1, tau2)))
    if p.nucleus is not None:
        kn, e1n, e2n = p.nucleus_material
        k, eta1, eta2 = (Regionwise({"region0": v, "region1": f, "region2": f})
                         for v, f in ((kn, k), (e1n, eta1), (e2n, eta2)))
    return fluid3(k, eta1, eta2, p.nu)


def stretcher_scene(p: StretcherParams = StretcherParams(), outputs: Outputs | None = None,
                    material: GeneralizedMaxwell | None = None) -> Scene:
    """The optical-stretcher scene; ``material`` overrides the 3pF (e.g. an elastic check).

    Fields are written at ``p.xdmf_times`` (default: 0, ``vm_time`` and ``t_end``).
    """
    if outputs is None:
        times = p.xdmf_times if p.xdmf_times is not None else (0.0, p.map_time, p.t_end)
        outputs = Outputs(xdmf_times=tuple(sorted(set(times))))
    R = p.radius
    radii = (p.rho_c * R,) if p.nucleus is None else (p.nucleus * R, p.rho_c * R)
    return Scene(
        name="stretcher",
        geometry=Geometry("quarter_disk", {"radius": R},
                          p.mesh.spec(R, REFINE_WIDTH, interfaces=radii)),
        material=material if material is not None else stretcher_material(p),
        loads=(NormalTraction(("surface",), cos_power_profile(p.sigma0, p.n),
                              history=step(0.0, p.t_load), label="σ0 cosⁿθ"),),
        constraints=(Symmetry("axis", 0), Symmetry("equator", 1)),
        time=p.stepping.grid(p.t_end, stops=(p.map_time, *(outputs.xdmf_times or ()))),
        discretization=Discretization(degree=p.degree, quadrature_degree=p.quadrature_degree,
                                      kinematics=p.kinematics),
        outputs=outputs,
        units="physical",
    )


class StretcherObserver:
    """Observer: axis strains and the spring von Mises maximum; the map at ``vm_time``."""

    def __init__(self, p: StretcherParams, keep_map: bool = False):
        self.p, self.keep_map = p, keep_map
        self.found: dict[str, Any] = {}
        self.tol = 1e-9 * (p.dt if p.dt is not None else p.t_end)

    def start(self, sim: Any) -> None:
        self.strains = AxisStrains(sim, self.p.radius)
        self.vm = SpringVonMises(sim, self.p.radius)

    def __call__(self, sim: Any) -> dict[str, float]:
        ea, ep = self.strains()
        m = self.vm.maximum()
        if "vm" not in self.found and abs(sim.t - self.p.map_time) <= self.tol:
            self.found["vm"] = m  # first visit: before any jump there
            if self.keep_map:
                parts = sim.comm.allgather((self.vm.coords.copy(), self.vm.values().copy()))
                self.found["map"] = {"r": np.concatenate([c[:, 0] for c, _ in parts]),
                                     "z": np.concatenate([c[:, 1] for c, _ in parts]),
                                     "vm": np.concatenate([v for _, v in parts])}
        return {"strain_axis": ea, "strain_perp": ep, "vm_max_series": m.value}


def summarize(p: StretcherParams, obs: StretcherObserver, rec: Record) -> dict[str, Any]:
    """Peak and residual strains, the von Mises maximum at ``vm_time`` and the series."""
    m = obs.found.get("vm")
    if m is None:
        raise ValueError(f"vm_time={p.map_time} is not a time of the grid (dt={p.dt})")
    ax = rec.column("strain_axis")
    ipk = int(np.argmax(ax))
    cols = rec.columns()
    return {
        "peak_strain_axis": float(ax[ipk]),
        "t_peak": cols["t"][ipk],
        "residual_strain_axis": float(ax[-1]),
        "residual_strain_perp": float(cols["strain_perp"][-1]),
        "vm_max": m.value,
        "vm_max_rho": m.rho,
        "vm_max_theta": m.theta,
        "vm_max_theta_deg": math.degrees(m.theta),
        "vm_time": p.map_time,
        "times": cols["t"],
        "strain_axis": cols["strain_axis"],
        "strain_perp": cols["strain_perp"],
        "vm_max_series": cols["vm_max_series"],
        "params": flat_dict(p),
        "kinematics": p.kinematics,
        "kinematics_reason": kinematics_reason(p.kinematics, "small-strain",
                                               "the cell strains stay below 6 %"),
        "num_dofs": rec.simulation.num_dofs(),
        "num_ranks": rec.simulation.comm.size,
        "wall_time": rec.wall_time,
    }


def run_stretcher(p: StretcherParams = StretcherParams(), out: str | Path | None = None,
                  comm: MPI.Comm = MPI.COMM_WORLD, *,
                  material: GeneralizedMaxwell | None = None,
                  keep_map: bool = False) -> dict[str, Any]:
    """Run the scene and return its observables (identical on every rank).

    With ``keep_map``, ``result["vm_map"]`` holds the spring von Mises values at every
    quadrature point at ``vm_time`` with their (r, z), gathered on every rank (for plots;
    not written to the JSON file).

    With ``out``, writes ``stretcher.json``, ``stretcher.csv``, ``stretcher.png`` and
    ``stretcher.xdmf`` (displacement, spring von Mises and k, η1, η2 at the output times).

    Returns:
        A JSON-ready dict: ``peak_strain_axis``, ``t_peak``, ``residual_strain_axis``,
        ``residual_strain_perp``, ``vm_max``, ``vm_max_rho``, ``vm_max_theta`` (radians),
        ``vm_time`` and the time series ``times``, ``strain_axis``, ``strain_perp``,
        ``vm_max_series``, plus ``params``, ``num_dofs`` and ``wall_time``.
    """
    scene = stretcher_scene(p, material=material)
    obs = StretcherObserver(p, keep_map)
    fields: dict[str, Any] = {"von_mises_spring": lambda s: obs.vm.cell_average()}
    for name in ("k", "eta1", "eta2"):
        if name in scene.material.extra:  # with the mesh attached: a uniform field too
            fields[name] = lambda s, name=name: s.ctx.expression(scene.material.extra[name])
    rec = runner.run(scene, [obs], out, comm, fields=fields,
                     summarize=lambda r: summarize(p, obs, r),
                     finish=lambda r, folder, stem: plot_strains(folder, r.summary, stem))
    result = dict(rec.summary)
    if keep_map:
        result["vm_map"] = obs.found["map"]
    return result


def plot_strains(folder: Path, result: dict[str, Any], stem: str = "stretcher") -> None:
    """``<stem>.png``: the axis strains against time (rank 0 plots)."""
    from .. import io

    comm = MPI.COMM_WORLD
    if comm.rank == 0:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.plot(result["times"], result["strain_axis"], label="along laser axis")
        ax.plot(result["times"], result["strain_perp"], label="perpendicular")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("strain")
        ax.legend()
        io.save_figure(fig, folder / f"{stem}.png")
    comm.barrier()


def simulate(p: StretcherParams, grid: TimeGrid | None = None,
             comm: MPI.Comm = MPI.COMM_WORLD, previous: Any = None,
             extra: tuple = ()) -> Record:
    """The stretcher's record (its columns include :data:`OBSERVABLES`) on ``grid``
    (default: the grid of ``p``); what a fit evaluates. The mesh of a ``previous``
    simulation is reused when the geometry is the same; ``extra`` observers are added."""
    return runner.rerun(stretcher_scene(p, outputs=Outputs(xdmf=False)),
                        [StretcherObserver(p), *extra], grid, comm, previous)


def decisive_end(p: StretcherParams, summary: dict[str, Any]) -> StretcherParams | None:
    """The parameters of a run that ends once the spatial observables are decided, for
    the spatial estimate's companion (:mod:`dolfinx_cell.space_error`), given the run's
    ``summary``; None: they are decided at t_end. The strain's peak and the von Mises
    time decide them: the run ends one step (fixed steps; 1e-3 of what is left, adaptive)
    after the later of the two."""
    t = max(float(summary["t_peak"]), p.map_time, p.t_load)
    end = ((math.floor(t / p.dt + 1e-9) + 1) * p.dt if p.dt is not None
           else t + 1e-3 * (p.t_end - t))
    if end >= p.t_end * (1 - 1e-12):
        return None
    return dataclasses.replace(p, t_end=end, xdmf_times=None)


def adapt_observable(p: StretcherParams) -> tuple[str, str, tuple[float, float]]:
    """The record's column, its decisive state and where it is read that a mesh adapted
    to the run's error is refined for (:mod:`dolfinx_cell.tolerance`)."""
    return ("strain_axis", "peak", (0.0, p.radius))  # read at the pole


#: the record's columns a fit can compare with data (the first is the default)
OBSERVABLES = ("strain_axis", "strain_perp")
#: the parameters that change only the material (tangent sensitivities apply)
TANGENT_FIELDS = ("k_cortex", "eta1_cortex", "eta2_cortex", "k_cyto", "eta1_cyto",
                  "eta2_cyto", "alpha", "eta1_cortex_final", "eta1_cyto_final")
#: the scene's material law of given parameters (for tangent sensitivities)
material_of = stretcher_material


def linear_observable(p: StretcherParams, name: str) -> Any:
    """``(sim, u) -> value`` of an observable linear in the displacement ``u``."""
    index = OBSERVABLES.index(name)
    made: dict[str, AxisStrains] = {}

    def value(sim: Any, u: Any) -> float:
        if "axis" not in made:
            made["axis"] = AxisStrains(sim, p.radius)
        return made["axis"](u)[index]
    return value

#: the key results the CLI prints, and the time series (printed by --json only with --series)
REPORT = (("peak_strain_axis", "peak strain along the laser axis", ""),
          ("t_peak", "  at", "s"), ("residual_strain_axis", "residual strain at t_end", ""),
          ("vm_max", "max von Mises of the spring", "Pa"), ("vm_max_rho", "  at ρ/R", ""),
          ("vm_max_theta_deg", "  at θ from the axis", "°"), ("vm_time", "  at t", "s"),
          ("num_dofs", "degrees of freedom", ""), ("wall_time", "run time", "s"))
SERIES = ("times", "strain_axis", "strain_perp", "vm_max_series")
#: the summary's values whose spatial error a run estimates (dolfinx_cell.space_error)
SPACE_OBSERVABLES = ("peak_strain_axis", "vm_max")
#: the CLI's parameters (``python -m dolfinx_cell stretcher --help``) and its run
Params = StretcherParams
run = run_stretcher
