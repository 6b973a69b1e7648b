# # Tapered micropipette, thesis chapter 5 (Tables 5.2–5.4)
#
# A neutrophil is pushed into a tapered glass micropipette by a pressure difference ΔP on
# its trailing surface: 25 dyn/cm² (2.5 Pa) for 30 s, then a step to 50 or 75 dyn/cm² held
# for another 30 s (thesis Fig. 5.4). The thesis measured two quantities at the end of each
# level (Fig. 5.5): the *displacement*, the trailing edge's travel from its undeformed
# position, and the *deformed length* D, trailing to leading edge in the deformed cell.
# It modelled the cell as a homogeneous Kelvin–Voigt solid (E = 30.3 Pa, η = 407.8 Pa·s,
# ν = 0.49, Table 5.1) — the *passive* model — and as a *temporal* model in which E drops
# by 50 % and η by 35 % linearly over τ = 10, 15 or 20 s after loading, mimicking
# cytoskeletal softening (Tables 5.3/5.4).
#
# This demo regenerates those tables with the axisymmetric small-strain model of
# `dolfinx_cell`: a half disk of radius R = 4 µm in the (r, z) plane, P2 on curved cells,
# sliding without friction on the rigid cone of the taper. It then varies the taper
# half-angle, which the thesis took from a paper we do not have, and compares the two
# contact methods.
#
# Run it with `python3 demos/demo_pipette.py` (from any folder) or under `mpirun -n 2`.
# Outputs: `$DOLFINX_CELL_OUT/demo_pipette/` (default `results/`): `tables.md`,
# `tables.json` and, in `run_dp75/`, the files of one full run (CSV/JSON series, XDMF of
# the displacement, PNG of the deformed shapes). `DOLFINX_CELL_QUICK=1` or `CI=true`: a
# coarse mesh (h = 0.5 R, 0.25 R at the surface), steps of 5 s, τ = 10 s only, one taper
# angle (3°) besides the default and one row per convergence study (seconds instead of
# minutes; the numbers are then those of that coarse discretization).

# +
from __future__ import annotations

import json
import time
from dataclasses import replace

from mpi4py import MPI

from dolfinx_cell import demo_support
from dolfinx_cell.scenes.pipette import PipetteParams, ValidityStop, run_pipette

demo_support.quiet()
comm = MPI.COMM_WORLD
quick = demo_support.quick()
out = demo_support.out_dir("demo_pipette", comm)
base = replace(PipetteParams(dt=5.0, h=0.5, h_surface=0.25) if quick else PipetteParams(dt=0.5),
               kinematics="small-strain")  # the finite-strain default comes later
t0 = time.perf_counter()
# -

# ## The measurements and the thesis's numbers
#
# Experiment and thesis model at the end of each pressure level, in µm (Tables 5.2–5.4;
# also restated in the reference notes). The thesis's passive model is 7–11 % low in
# displacement; its temporal model comes within 0.3–5 %.

# +
EXP = {"disp": {25: 35.12, 50: 43.7, 75: 48.7}, "D": {25: 13.0, 50: 15.5, 75: 17.7}}
THESIS = {  # Tables 5.2–5.4
    "passive": {"disp": {25: 31.30, 50: 40.13, 75: 45.15}, "D": {25: 12.31, 50: 14.44, 75: 16.11}},
    10.0: {"disp": {25: 35.24, 50: 45.69, 75: 51.05}, "D": {25: 13.15, 50: 16.25, 75: 18.66}},
    15.0: {"disp": {25: 34.27, 50: 44.99, 75: 50.55}, "D": {25: 12.93, 50: 15.97, 75: 18.39}},
    20.0: {"disp": {25: 33.62, 50: 44.55, 75: 50.21}, "D": {25: 12.78, 50: 15.82, 75: 18.22}},
}
# -

# ## Validity flags and stops
#
# The model is linear (small-strain) elasticity with the exact gap to the wall in the
# current configuration: the rigid slide along the pipette is exact, but the stiffness
# does not grow as the taper squeezes the cell. So every run watches itself. At each
# output time it computes the largest principal strain at quadrature points of all cells;
# once it exceeds 0.1 (where the linear strain is off the Green–Lagrange strain by about
# 5 %) the result is flagged *not small-strain valid* and marked † in the tables — still the
# exact solution of the small-strain problem, but not a prediction of the experiment.
# Worse, if the deformed mesh folds (det(I + ∇u) ≤ 0 somewhere, or D ≤ 0) or the leading
# edge reaches the cone apex, the run is *stopped*: `run_pipette` raises `ValidityStop`,
# which carries the result so far, and the table says "stopped" instead of a number.
#
# `levels` runs the 25 → 50 and 25 → 75 protocols; both share the first level, so the
# 25 dyn/cm² row is the end of that first level. The helpers below format one table cell
# as "value | error against experiment".

# +
def levels(base: PipetteParams, runs: list | None = None) -> dict[int, dict]:
    """{ΔP: level} at the end of each level, from the 50 and 75 runs.

    A level is {"disp", "D", "valid", "max_strain"}, or {"stopped": reason, "t": time} when
    the run stopped (inversion or apex) before the level's end. ``runs`` collects the
    validity summary of every run.
    """
    by_dp: dict[int, dict] = {}
    for dp in (50.0, 75.0):
        try:
            r = run_pipette(replace(base, dp=dp))
        except ValidityStop as stop:
            r = stop.result
        for lv in r["levels"]:
            by_dp[int(round(lv["dp_dyn_cm2"]))] = {
                "disp": lv["displacement_um"], "D": lv["deformed_length_um"],
                "valid": lv["small_strain_valid"], "max_strain": lv["max_strain"]}
        if r["stopped"]:
            why = "inverted" if "inverted" in r["stopped"] else "past the apex"
            by_dp[int(dp)] = {"stopped": why, "t": r["series"][-1]["t"]}
        if runs is not None:
            runs.append({"kinematics": base.kinematics, "model": base.model, "tau": base.tau,
                         "alpha": base.half_angle_deg,
                         "dp": dp, "max_strain": r["max_strain"],
                         "exceeded_at": r["strain_limit_exceeded_at_s"],
                         "stopped": r["stopped"], "run_time_s": r["run_time_s"]})
    return by_dp


def pct(a: float, b: float) -> str:
    """Relative deviation of ``a`` from ``b`` in percent."""
    return f"{100 * (a / b - 1):+.1f} %"


def cell(lv: dict, key: str, exp: float | None = None) -> str:
    """'value | err' (err only with ``exp``); † marks a result outside small strain."""
    if "stopped" in lv:
        txt = f"stopped, {lv['stopped']} at t = {lv['t']:g} s"
        return txt + (" | —" if exp is not None else "")
    v = lv[key]
    txt = f"{v:.2f}" + (" †" if lv["valid"] is False else "")  # None: finite strain
    return txt + (f" | {pct(v, exp)}" if exp is not None else "")


def angle_table(title: str, by_angle: dict[float, dict[int, dict]]) -> list[str]:
    """Markdown lines: displacement and D at each ΔP for each taper half-angle."""
    lines = [f"### {title}", "", "| α (°) | disp 25 | disp 50 | disp 75 | D 25 | D 50 | D 75 |",
             "|---|---|---|---|---|---|---|"]
    for a, v in by_angle.items():
        lines.append(f"| {a} | " + " | ".join(cell(v[dp], "disp") for dp in (25, 50, 75))
                     + " | " + " | ".join(cell(v[dp], "D") for dp in (25, 50, 75)) + " |")
    return lines


def table(title: str, cols: dict[str, dict[int, dict]], thesis: dict) -> str:
    """Markdown table of displacement and D: experiment, ours and the thesis's, per column."""
    lines = [f"### {title}", ""]
    for q, key in (("displacement (µm)", "disp"), ("deformed length D (µm)", "D")):
        hdr = "| ΔP | experiment | " + " | ".join(
            f"{c} | err | thesis {c} | err" for c in cols) + " |"
        lines += [f"**{q}**", "", hdr, "|" + "---|" * (2 + 4 * len(cols))]
        for dp in (25, 50, 75):
            e = EXP[key][dp]
            row = f"| {dp} | {e:.2f} | "
            row += " | ".join(f"{cell(v[dp], key, e)} | {thesis[c][key][dp]:.2f} | "
                              f"{pct(thesis[c][key][dp], e)}" for c, v in cols.items())
            lines.append(row + " |")
        lines.append("")
    if any("†" in ln for ln in lines):
        lines.append("† the largest principal strain exceeded the small-strain limit 0.1 "
                     "before the end of the level: exact for the small-strain model, not a "
                     "prediction.")
        lines.append("")
    return "\n".join(lines)
# -

# ## One run with all its files
#
# The passive model, 25 → 75 dyn/cm², writing its time series, the XDMF displacement (open
# it in ParaView) and `pipette_shapes.png`: the deformed cell mirrored about the axis,
# coloured by the largest principal strain, with the cone. The cell starts at first
# contact, tangent to the cone. Contact is frictionless and exact: node-wise
# non-penetration g ≥ 0 with compressive multipliers λ ≥ 0, solved by a primal–dual
# active-set method in which nodes enter and leave contact freely. The thesis instead
# projected penetrating nodes back onto the wall (its sect. 5.3.3), a heuristic. This run
# folds in the full setting, so it stops; its files are written up to the stop.

# +
try:
    run_pipette(replace(base, dp=75.0), str(out / "run_dp75"), comm)
except ValidityStop:
    pass  # its files are written up to the stop
# -

# ## Table 5.2, the passive model, and Tables 5.3/5.4, the temporal model
#
# `res` collects the table columns and `runs` the validity summary of every run. The
# temporal model softens E and η with a `Scaled` field over τ.

# +
res: dict = {"params": base.__dict__.copy(), "quick": quick}
runs: list = []
res["passive"] = levels(base, runs)
taus = (10.0,) if quick else (10.0, 15.0, 20.0)
for tau in taus:
    res[tau] = levels(replace(base, model="temporal", tau=tau), runs)
# -

# ## The taper angle is not known
#
# The thesis took the pipette geometry from He et al. (2007), which we do not have. By
# volume conservation against the measured bolus lengths we estimate a half-angle of about
# 2° for a cell radius near 4 µm (the default). The displacement depends on it strongly:
# to reach a given squeeze the cell must travel about Δr / tan α, so the displacement scales
# roughly as 1/tan α. Treat this sweep as the error bar on every displacement in the tables.

# +
angles = (3.0,) if quick else (1.5, 2.0, 2.5, 3.0, 4.0)
res["half_angle"] = {a: levels(replace(base, half_angle_deg=a), runs) for a in angles}
res["runs"] = runs
# -

# ## Penalty against multipliers
#
# The alternative contact method adds a penalty term κ⟨−g⟩₊ (κ = 10³ E / (h_surface R))
# solved by a semi-smooth Newton method; it leaves a small penetration of about p/κ. Both
# solve the passive model at 25 dyn/cm² only (30 s). The displacement difference should
# be within about 2δ / sin α, δ being the penalty's penetration.

# +
pen = run_pipette(replace(base, contact="penalty"))  # passive, 25 dyn/cm² only
lag = run_pipette(base)
res["penalty_25"] = {m: {"disp": r["displacement_um"], "D": r["deformed_length_um"],
                         "max_penetration": r["max_penetration"],
                         "run_time_s": r["run_time_s"]}
                     for m, r in (("lagrange", lag), ("penalty", pen))}
# -

# ## Finite strain
#
# The same scenes with `kinematics="finite-strain"`: a total-Lagrangian balance with the
# neo-Hookean base law (W = µ/2 (Ī₁ − 3) + κ/2 (J − 1)², µ and κ from the same E, ν), the
# Kelvin–Voigt dashpot as an objective Newtonian stress of the rate of deformation, the
# driving pressure following the surface, and the multipliers' active set inside Newton
# (the gap to a straight wall is exact at any strain). Every row must run to its end;
# the strain limit does not apply. A mesh and Δt study of the 25 dyn/cm² displacement
# follows, and the deformed shapes of the 25 → 75 run are written beside the
# small-strain ones.

# +
fin = replace(base, kinematics="finite-strain")
res["finite"] = {"passive": levels(fin, runs)}
for tau in taus:
    res["finite"][tau] = levels(replace(fin, model="temporal", tau=tau), runs)
res["finite_half_angle"] = {a: levels(replace(fin, half_angle_deg=a), runs) for a in angles}
run_pipette(replace(fin, dp=75.0), str(out / "run_dp75_finite"), comm)
studies = {"mesh": [(base.h, base.h_surface, base.dt)] if quick else
           [(0.2, 0.1, 0.5), (0.1, 0.05, 0.5), (0.05, 0.025, 0.5)],
           "dt": [(base.h, base.h_surface, 2 * base.dt)] if quick else
           [(0.2, 0.1, 1.0), (0.2, 0.1, 0.5), (0.2, 0.1, 0.25)]}
res["finite_convergence"] = {
    k: [dict(h=h, h_surface=hs, dt=dt, **{q: r[q] for q in ("displacement_um",
                                                           "deformed_length_um",
                                                           "num_dofs", "run_time_s")})
        for h, hs, dt in rows
        for r in [run_pipette(replace(fin, h=h, h_surface=hs, dt=dt))]]
    for k, rows in studies.items()}
# -

# ## The thesis's own scheme: small-strain increments on a moving mesh
#
# The thesis did not solve a fixed-mesh problem: it evaluated each step's small-strain
# increment on the mesh moved by the steps before (its eq. 24–26), with the Kelvin–Voigt
# dashpot emulated by a stiff Maxwell branch. `kinematics="updated"` is that scheme, with
# the exact multipliers' contact in place of its node projection: each increment solves
# the active set from the current nodes (n · Δu = −g(x_n)), then the nodes move. The
# same rows, beside the other two kinematics.

# +
upd = replace(base, kinematics="updated")
res["updated"] = {"passive": levels(upd, runs)}
run_pipette(replace(upd, dp=75.0), str(out / "run_dp75_updated"), comm)
for tau in taus:
    res["updated"][tau] = levels(replace(upd, model="temporal", tau=tau), runs)
res["run_time_s"] = time.perf_counter() - t0
# -

# ## The tables, and where they disagree with the thesis
#
# Rank 0 writes `tables.md` and `tables.json` and prints the tables. In the full run
# (docs/pipette.md) every run leaves small-strain validity within 0.5–1.5 s (the maximum
# principal strain reaches 1–2.3): the thesis's cells stretch from an 8 µm sphere to
# 13–18 µm boluses. At α = 2° and 25 dyn/cm², D is within 3 % of the experiment, but the
# displacement is about 41 % too large (49.4 against 35.1 µm; the thesis had 31.3): the
# linear model does not stiffen under the squeeze, so it slides too far. At 75 dyn/cm², and
# for the softened temporal model already at 50, the cell folds 3–15 s after the
# pressure step and the run stops: no number. The thesis's closer agreement came from its
# pseudo-updated-Lagrangian kinematics and the projection heuristic; no parameter has
# been tuned here. Contact is not the limit (penetration ≈ 1e-16 R with multipliers;
# penalty and multipliers agree to 0.01 µm). At finite strain every row runs to its end;
# the cell stiffens as it is squeezed and travels less (docs/pipette.md reads the tables).

# +
if comm.rank == 0:
    md = ["# Tables 5.2–5.4 regenerated (small strain, finite strain and the thesis's "
          "updated-mesh scheme, exact frictionless contact)",
          "",
          f"Defaults: R = {base.radius} µm, α = {base.half_angle_deg}°, dt = {base.dt} s, "
          f"h = {base.h * base.radius:g}/{base.h_surface * base.radius:g} µm, "
          f"P{base.degree}. Total run time "
          f"{res['run_time_s']:.0f} s.", ""]
    md.append(table("Table 5.2: passive model", {"passive": res["passive"]}, THESIS))
    md.append(table("Tables 5.3/5.4: temporal model", {t: res[t] for t in taus}, THESIS))
    md += angle_table("Half-angle sensitivity (passive model)", res["half_angle"])
    md.append(table("Table 5.2 at finite strain: passive model",
                    {"passive": res["finite"]["passive"]}, THESIS))
    md.append(table("Tables 5.3/5.4 at finite strain: temporal model",
                    {t: res["finite"][t] for t in taus}, THESIS))
    md += angle_table("Half-angle sensitivity at finite strain (passive model)",
                      res["finite_half_angle"])
    md.append(table("Table 5.2 with the thesis's updated-mesh scheme: passive model",
                    {"passive": res["updated"]["passive"]}, THESIS))
    md.append(table("Tables 5.3/5.4 with the thesis's updated-mesh scheme: temporal model",
                    {t: res["updated"][t] for t in taus}, THESIS))
    md += ["", "### Finite strain: mesh and Δt study (passive, 25 dyn/cm², t = 30 s)", "",
           "| study | h/R | h_surface/R | Δt (s) | dofs | displacement (µm) | D (µm) | "
           "run time (s) |", "|---|---|---|---|---|---|---|---|"]
    for k, rows in res["finite_convergence"].items():
        for r in rows:
            md.append(f"| {k} | {r['h']:g} | {r['h_surface']:g} | {r['dt']:g} | "
                      f"{r['num_dofs']} | {r['displacement_um']:.3f} | "
                      f"{r['deformed_length_um']:.3f} | {r['run_time_s']:.1f} |")
    md += ["", "### Validity per run (limit: max principal |ε| ≤ 0.1)", "",
           "| kinematics | model | τ | α (°) | final ΔP | max |ε| | limit first exceeded (s) | "
           "stopped | run time (s) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        tau = f"{r['tau']:g}" if r["model"] == "temporal" else "—"
        exc = "—" if r["exceeded_at"] is None else f"{r['exceeded_at']:g}"
        md.append(f"| {r['kinematics']} | {r['model']} | {tau} | {r['alpha']:g} | {r['dp']:g} | "
                  f"{r['max_strain']:.3g} | {exc} | {r['stopped'] or '—'} | "
                  f"{r['run_time_s']:.1f} |")
    md += ["", "### Penalty vs multipliers (passive, ΔP = 25 dyn/cm², t = 30 s)", "",
           "| method | displacement (µm) | D (µm) | max penetration / R | run time (s) |",
           "|---|---|---|---|---|"]
    for m, v in res["penalty_25"].items():
        md.append(f"| {m} | {v['disp']:.3f} | {v['D']:.3f} | {v['max_penetration']:.2e} | "
                  f"{v['run_time_s']:.1f} |")
    out.mkdir(parents=True, exist_ok=True)
    text = "\n".join(md) + "\n"
    tmp = out / "tables.md.tmp"
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out / "tables.md")
    tmpj = out / "tables.json.tmp"
    tmpj.write_text(json.dumps({str(k): v for k, v in res.items()}, indent=1, default=str))
    tmpj.replace(out / "tables.json")
    print(text)
# -
