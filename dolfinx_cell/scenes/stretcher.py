"""The optical stretcher of thesis chapter 4: a suspended fibroblast under σ0 cosⁿθ.

The cell is a sphere of radius R, axisymmetric about the laser axis z, with the
equatorial symmetry plane: a quarter disk in (r, z) with ``axis`` (u_r = 0) and
``equator`` (u_z = 0) symmetries. The mesh has an interface at ρc = 1 − cortex fraction
(and at the nucleus radius if there is one), so the kink of the material profile lies on
element edges.

Every point is a three-parameter fluid (k, η1, η2; ν = 0.49) whose parameters follow
the cortex-to-cytoplasm profile of eq. 80–83 (:class:`~dolfinx_cell.fields.RadialProfile`,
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

import argparse
import math
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mpi4py import MPI

from meshes import MeshSpec

from ..fields import Field, RadialProfile, Regionwise, Scaled, delayed_ramp, step
from ..loads import NormalTraction, Symmetry, cos_power_profile
from ..materials import GeneralizedMaxwell, fluid3
from ..scene import Discretization, Geometry, Outputs, Scene, TimeGrid
from ..validation import check_even_n, check_nu

__all__ = [
    "PARAMETER_SETS",
    "StretcherParams",
    "add_arguments",
    "main",
    "run_stretcher",
    "stretcher_material",
    "stretcher_scene",
]

#: name -> {"cortex": (k, η1, η2), "cyto": (k, η1, η2), "remodel": None | (η1 cortex final,
#: η1 cyto final, τ1, τ2)}; Pa and Pa·s.
PARAMETER_SETS: dict[str, dict[str, Any]] = {
    "table42-0.2s": {"cortex": (135.0, 60.0, 8.0), "cyto": (20.0, 120.0, 65.0), "remodel": None},
    "table42-2.5s": {"cortex": (150.0, 1500.0, 7.5), "cyto": (30.0, 3000.0, 75.0),
                     "remodel": None},
    "table43": {"cortex": (150.0, 150.0, 7.5), "cyto": (30.0, 300.0, 75.0),
                "remodel": (3000.0, 6000.0, 0.2, 0.2)},
}
FORMS = ("exp", "linear", "log")


@dataclass(frozen=True)
class StretcherParams:
    """Parameters of the optical-stretcher scene (physical units: µm, s, Pa)."""

    n: int = 18  # exponent of σ0 cosⁿθ; even, >= 0 (Fig. 4.8 uses 18)
    t_load: float = 2.5  # the load is on for 0 <= t < t_load (s)
    cortex: float = 0.2  # cortical thickness as a fraction of the radius, in (0, 1)
    alpha: float = 2.5  # steepness α of the profile (eq. 80-83), >= 0
    profile: str = "exp"  # exp | linear | log
    params: str = "table43"  # table42-0.2s | table42-2.5s | table43
    sigma0: float = 7.5  # peak normal stress on the laser axis (Pa), > 0
    radius: float = 13.75  # cell radius (µm)
    nucleus: float | None = None  # nucleus radius as a fraction of R (None: no nucleus)
    nucleus_material: tuple[float, float, float] = (600.0, 1.0e5, 75.0)  # nucleus (k, η1, η2)
    nu: float = 0.49  # Poisson ratio of every region
    t_end: float = 6.0  # total simulated time (s)
    dt: float = 0.05  # time step (s)
    h: float = 0.2  # interior mesh size / R
    h_surface: float | None = None  # mesh size at the surface / R (None: h)
    degree: int = 2  # Lagrange degree of the displacement
    vm_time: float | None = None  # time of the von Mises map and maximum (None: t_load)
    xdmf_times: tuple[float, ...] | None = None  # field output times (None: 0, vm_time, t_end)

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (before any mesh or solve)."""
        check_even_n(self.n)
        if not 0.0 < self.cortex < 1.0:
            raise ValueError(f"cortex fraction must lie in (0, 1), got cortex={self.cortex}")
        if not (math.isfinite(self.t_load) and self.t_load > 0):
            raise ValueError(f"t_load must be > 0, got t_load={self.t_load}")
        if not (math.isfinite(self.t_end) and self.t_end > self.t_load):
            raise ValueError(f"t_end must be > t_load={self.t_load}, got t_end={self.t_end}")
        if not (math.isfinite(self.dt) and 0 < self.dt <= self.t_load):
            raise ValueError(f"dt must lie in (0, t_load={self.t_load}], got dt={self.dt}")
        if not (math.isfinite(self.alpha) and self.alpha >= 0):
            raise ValueError(f"alpha must be >= 0, got alpha={self.alpha}")
        if self.profile not in FORMS:
            raise ValueError(f"profile must be one of {FORMS}, got profile={self.profile!r}")
        if self.params not in PARAMETER_SETS:
            raise ValueError(
                f"params must be one of {tuple(PARAMETER_SETS)}, got params={self.params!r}")
        if not (math.isfinite(self.sigma0) and self.sigma0 > 0):
            raise ValueError(f"sigma0 must be > 0, got sigma0={self.sigma0}")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"radius must be > 0, got radius={self.radius}")
        check_nu(self.nu)
        if not 0 < self.h <= 1.0:
            raise ValueError(f"h must lie in (0, 1] (a fraction of the radius), got h={self.h}")
        if self.h_surface is not None and not 0 < self.h_surface <= self.h:
            raise ValueError(
                f"h_surface must lie in (0, h={self.h}], got h_surface={self.h_surface}")
        if isinstance(self.degree, bool) or not isinstance(self.degree, int) or self.degree < 1:
            raise ValueError(f"degree must be an integer >= 1, got degree={self.degree}")
        if self.nucleus is not None:
            if not 0.0 < self.nucleus < self.rho_c:
                raise ValueError(
                    f"the nucleus must fit inside the cytoplasm: need 0 < nucleus < "
                    f"1 - cortex = {self.rho_c:g}, got nucleus={self.nucleus}")
            if len(self.nucleus_material) != 3 or not all(
                    math.isfinite(v) and v > 0 for v in self.nucleus_material):
                raise ValueError("nucleus_material must be three positive numbers (k, eta1, eta2), "
                                 f"got nucleus_material={self.nucleus_material}")
        for name in ("vm_time",):
            v = getattr(self, name)
            if v is not None and not 0 <= v <= self.t_end:
                raise ValueError(f"{name} must lie in [0, t_end={self.t_end}], got {name}={v}")
        for v in self.xdmf_times or ():
            if not 0 <= v <= self.t_end:
                raise ValueError(f"xdmf_times must lie in [0, t_end={self.t_end}], got {v}")

    @property
    def rho_c(self) -> float:
        """Inner radius of the cortex over R."""
        return 1.0 - self.cortex

    @property
    def map_time(self) -> float:
        """Time of the von Mises maximum (the load's last instant by default)."""
        return self.t_load if self.vm_time is None else float(self.vm_time)


def _profile(p: StretcherParams, cortex: float, cyto: float) -> RadialProfile:
    return RadialProfile(cortex, cyto, p.rho_c, p.alpha, p.profile, p.radius)


def stretcher_material(p: StretcherParams) -> GeneralizedMaxwell:
    """The 3pF with profiled parameters (and a nucleus region if asked for)."""
    ps = PARAMETER_SETS[p.params]
    (k_co, e1_co, e2_co), (k_cy, e1_cy, e2_cy) = ps["cortex"], ps["cyto"]
    k: Field = _profile(p, k_co, k_cy)
    eta2: Field = _profile(p, e2_co, e2_cy)
    if ps["remodel"] is None:
        eta1: Field = _profile(p, e1_co, e1_cy)
    else:  # eq. 85: each region's η1 ramps on its own schedule, the profile weight fixed
        f_co, f_cy, tau1, tau2 = ps["remodel"]
        eta1 = (Scaled(_profile(p, 1.0, 0.0), delayed_ramp(e1_co, f_co, tau1, tau2))
                + Scaled(_profile(p, 0.0, 1.0), delayed_ramp(e1_cy, f_cy, tau1, tau2)))
    if p.nucleus is not None:
        kn, e1n, e2n = p.nucleus_material
        k, eta1, eta2 = (Regionwise({"region0": v, "region1": f, "region2": f})
                         for v, f in ((kn, k), (e1n, eta1), (e2n, eta2)))
    return fluid3(k, eta1, eta2, p.nu)


def stretcher_scene(p: StretcherParams = StretcherParams(), outputs: Outputs = Outputs(),
                    material: GeneralizedMaxwell | None = None) -> Scene:
    """The optical-stretcher scene; ``material`` overrides the 3pF (e.g. an elastic check)."""
    p.validate()
    R = p.radius
    radii = (p.rho_c * R,) if p.nucleus is None else (p.nucleus * R, p.rho_c * R)
    hs = p.h_surface * R if p.h_surface is not None and p.h_surface < p.h else None
    return Scene(
        name="stretcher",
        geometry=Geometry("quarter_disk", {"radius": R},
                          MeshSpec(h=p.h * R, h_surface=hs, refine_width=0.3 * R, order=2,
                                   interfaces=radii)),
        material=material if material is not None else stretcher_material(p),
        loads=(NormalTraction(("surface",), cos_power_profile(p.sigma0, p.n),
                              history=step(0.0, p.t_load), label="σ0 cosⁿθ"),),
        constraints=(Symmetry("axis", 0), Symmetry("equator", 1)),
        time=TimeGrid(p.t_end, p.dt),
        discretization=Discretization(degree=p.degree),
        outputs=outputs,
        units="physical",
    )


def run_stretcher(p: StretcherParams = StretcherParams(), comm: MPI.Comm = MPI.COMM_WORLD,
                  folder: str | Path | None = None,
                  material: GeneralizedMaxwell | None = None,
                  keep_map: bool = False) -> dict[str, Any]:
    """Run the scene and return its observables (identical on every rank).

    With ``keep_map``, ``result["vm_map"]`` holds the spring von Mises values at every
    quadrature point at ``vm_time`` with their (r, z), gathered on every rank (for plots;
    not written to the JSON file).

    With ``folder``, writes ``stretcher.json``, ``stretcher.csv``, ``stretcher.png`` and
    ``stretcher.xdmf`` (displacement, spring von Mises and k, η1, η2 at the output times).

    Returns:
        A JSON-ready dict: ``peak_strain_axis``, ``t_peak``, ``residual_strain_axis``,
        ``residual_strain_perp``, ``vm_max``, ``vm_max_rho``, ``vm_max_theta`` (radians),
        ``vm_time`` and the time series ``times``, ``strain_axis``, ``strain_perp``,
        ``vm_max_series``, plus ``params``, ``num_dofs`` and ``wall_time``.
    """
    from .. import io
    from ..observables import AxisStrains, SpringVonMises
    from ..problem import Simulation

    p.validate()
    if folder is not None:
        folder = io.check_writable(folder, comm)
    t0 = _time.perf_counter()
    sim = Simulation(stretcher_scene(p, material=material), comm)
    strains = AxisStrains(sim, p.radius)
    vm = SpringVonMises(sim, p.radius)
    t_map = p.map_time
    out_times = sorted(set(p.xdmf_times if p.xdmf_times is not None else (0.0, t_map, p.t_end)))
    xw = None
    if folder is not None:
        xw = io.XDMFWriter(Path(folder) / "stretcher.xdmf", sim.mesh)
        mat = sim.scene.material
        extras = {name: _as_ufl(mat.extra[name], sim) for name in ("k", "eta1", "eta2")
                  if name in mat.extra}
    rec: dict[str, list[float]] = {"times": [], "strain_axis": [], "strain_perp": [],
                                   "vm_max_series": []}
    found: dict[str, Any] = {}
    written: set[float] = set()
    tol = 1e-9 * p.dt

    def callback(s: Any) -> None:
        ea, ep = strains()
        m = vm.maximum()
        rec["times"].append(float(s.t))
        rec["strain_axis"].append(ea)
        rec["strain_perp"].append(ep)
        rec["vm_max_series"].append(m.value)
        if "vm" not in found and abs(s.t - t_map) <= tol:  # first visit: before any jump
            found["vm"] = m
            if keep_map:
                parts = s.comm.allgather((vm.coords.copy(), vm.values().copy()))
                found["map"] = {"r": np.concatenate([c[:, 0] for c, _ in parts]),
                                "z": np.concatenate([c[:, 1] for c, _ in parts]),
                                "vm": np.concatenate([v for _, v in parts])}
        if xw is not None:
            for t_out in out_times:
                if abs(s.t - t_out) <= tol and t_out not in written:
                    written.add(t_out)
                    s.ctx.update(s.t)
                    xw.write(s.t, s.u, extra={"von_mises_spring": vm.cell_average(), **extras})

    try:
        sim.run(callback)
    except BaseException:
        if xw is not None:
            xw.abandon()
        raise
    if xw is not None:
        xw.close()
    m = found.get("vm")
    if m is None:  # vm_time not on the grid: take the nearest recorded time's maximum
        raise ValueError(f"vm_time={t_map} is not a time of the grid (dt={p.dt})")
    ax = np.asarray(rec["strain_axis"])
    ipk = int(np.argmax(ax))
    result: dict[str, Any] = {
        "peak_strain_axis": float(ax[ipk]),
        "t_peak": rec["times"][ipk],
        "residual_strain_axis": float(ax[-1]),
        "residual_strain_perp": float(rec["strain_perp"][-1]),
        "vm_max": m.value,
        "vm_max_rho": m.rho,
        "vm_max_theta": m.theta,
        "vm_max_theta_deg": math.degrees(m.theta),
        "vm_time": t_map,
        **rec,
        "params": asdict(p),
        "num_dofs": sim.num_dofs(),
        "num_ranks": comm.size,
        "wall_time": _time.perf_counter() - t0,
    }
    if folder is not None:
        write_outputs(Path(folder), result, comm)
    if keep_map:
        result["vm_map"] = found["map"]
    return result


def _as_ufl(value: Any, sim: Any) -> Any:
    from ..fields import as_field

    return as_field(value).build(sim.ctx)


def write_outputs(folder: Path, result: dict[str, Any], comm: MPI.Comm = MPI.COMM_WORLD,
                  stem: str = "stretcher") -> None:
    """JSON, CSV of the time series and a PNG of the strains (rank 0 plots)."""
    from .. import io

    io.write_json(folder / f"{stem}.json", result, comm)
    cols = ("times", "strain_axis", "strain_perp", "vm_max_series")
    io.write_csv(folder / f"{stem}.csv", ("t", "strain_axis", "strain_perp", "vm_max_spring"),
                 zip(*(result[c] for c in cols)), comm)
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


# --------------------------------------------------------------------------- CLI


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``python -m dolfinx_cell stretcher`` (cli.py adds ``--out`` and ``--json``)."""
    d = StretcherParams()
    a = parser.add_argument
    a("--n", type=int, default=d.n, help="exponent of σ0 cosⁿθ (even, >= 0)")
    a("--t-load", type=float, default=d.t_load, help="loading time (s)")
    a("--cortex", type=float, default=d.cortex, help="cortical thickness fraction in (0, 1)")
    a("--alpha", type=float, default=d.alpha, help="profile steepness α >= 0")
    a("--profile", default=d.profile, help="profile form: exp | linear | log")
    a("--params", default=d.params, help="table42-0.2s | table42-2.5s | table43")
    a("--sigma0", type=float, default=d.sigma0, help="peak surface stress (Pa)")
    a("--radius", type=float, default=d.radius, help="cell radius (µm)")
    a("--nucleus", type=float, default=None, help="nucleus radius as a fraction of R")
    a("--nucleus-material", type=_floats, default=d.nucleus_material,
      help="nucleus k,eta1,eta2 (Pa, Pa s)")
    a("--t-end", type=float, default=d.t_end, help="total time (s)")
    a("--dt", type=float, default=d.dt, help="time step (s)")
    a("--h", type=float, default=d.h, help="mesh size / R")
    a("--h-surface", type=float, default=None, help="mesh size at the surface / R")
    a("--degree", type=int, default=d.degree, help="Lagrange degree")
    a("--vm-time", type=float, default=None, help="time of the von Mises maximum (default t_load)")
    a("--xdmf-times", type=_floats, default=None, help="comma-separated field output times")


def params_from_args(args: argparse.Namespace) -> StretcherParams:
    """The :class:`StretcherParams` of parsed CLI options (validated)."""
    p = StretcherParams(
        n=args.n, t_load=args.t_load, cortex=args.cortex, alpha=args.alpha, profile=args.profile,
        params=args.params, sigma0=args.sigma0, radius=args.radius, nucleus=args.nucleus,
        nucleus_material=tuple(args.nucleus_material), t_end=args.t_end, dt=args.dt, h=args.h,
        h_surface=args.h_surface, degree=args.degree, vm_time=args.vm_time,
        xdmf_times=args.xdmf_times)
    p.validate()
    return p


def main(args: argparse.Namespace) -> dict[str, Any]:
    """Run the scene from parsed options; return the JSON result (ValueError on bad input)."""
    p = params_from_args(args)
    return run_stretcher(p, MPI.COMM_WORLD, folder=getattr(args, "out", None))


def _standalone() -> None:  # python -m dolfinx_cell.scenes.stretcher
    import json
    import sys

    parser = argparse.ArgumentParser(prog="dolfinx_cell stretcher")
    add_arguments(parser)
    parser.add_argument("--out", default=None, help="output folder")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args()
    try:
        res = main(args)
    except ValueError as exc:
        if MPI.COMM_WORLD.rank == 0:
            print(f"dolfinx_cell: error: {exc}", file=sys.stderr)
        sys.exit(2)
    if MPI.COMM_WORLD.rank == 0 and args.json:
        print(json.dumps(res))


if __name__ == "__main__":
    _standalone()
