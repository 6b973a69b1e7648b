# # Optical stretcher: how fine must mesh and time step be?
#
# The chapter-4 figures report two observables: the peak axial strain at the end of loading
# and the maximum of the spring von Mises stress at 2.5 s, with its location. This benchmark
# refines the mesh size h at fixed Δt and the time step Δt at fixed h for three runs: the
# remodeling set (Table 4.3, n = 18, 20 % cortex) and the two cells of Fig. 4.9.
#
# The thesis reports no such study. The finest setting of each study serves as the
# reference, so the change of the next-finest row estimates its error (for a sequence
# converging with order ≥ 1, the error of row i is at most about its change against the
# reference). The full run takes several minutes; `DOLFINX_CELL_QUICK=1` or `CI=true` keeps
# only two coarse levels per study. Prints tables; writes
# `$DOLFINX_CELL_OUT/stretcher_convergence/summary.json` (default `results/`).
# Runs as `python3 demos/demo_stretcher_convergence.py` from any folder, or under `mpirun -n 2`.

# +
from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.scenes.stretcher import StretcherParams, run_stretcher
from dolfinx_cell.scenes.stretcher_study import summary

quiet()
folder = out_dir("stretcher_convergence")
# -

# ## The three runs and the refinement levels
#
# All use a 2.5 s load, α = 2.5, σ0 = 7.5 Pa and P2 displacements, and take the von Mises map
# at 2.5 s. h is relative to the radius R; the full studies halve h from 0.2 R to 0.025 R
# (at Δt = 0.01 s) and Δt from 0.04 s to 0.005 s (at h = 0.1 R).

# +
CASES = {
    "remodeling": dict(params="table43", t_load=2.5, n=18, cortex=0.2),
    "fig49a": dict(params="table42-2.5s", t_load=2.5, n=24, cortex=0.2),
    "fig49b": dict(params="table42-2.5s", t_load=2.5, n=4, cortex=0.15),
}
if quick():
    HS, H_FIX, DTS, DT_FIX = (0.3, 0.15), 0.3, (0.1, 0.05), 0.1
else:
    HS, H_FIX, DTS, DT_FIX = (0.2, 0.1, 0.05, 0.025), 0.1, (0.04, 0.02, 0.01, 0.005), 0.01
# -


# ## One refinement study
#
# `study` runs one case at each value of `key` ("h" or "dt") and records the observables,
# the number of dofs and steps and the wall time; `d_peak` and `d_vm` are the relative
# changes against the last (finest) row.

# +
def study(case: dict, key: str, values: tuple, fixed: dict) -> list[dict]:
    rows = []
    for v in values:
        p = StretcherParams(vm_time=2.5, **case, **fixed, **{key: v})
        r = run_stretcher(p)
        rows.append({key: v, "peak_strain_axis": r["peak_strain_axis"], "vm_max": r["vm_max"],
                     "vm_max_rho": r["vm_max_rho"], "vm_max_theta_deg": r["vm_max_theta_deg"],
                     "num_dofs": r["num_dofs"], "steps": len(r["times"]) - 1,
                     "wall_time": r["wall_time"]})
    ref = rows[-1]
    for row in rows:
        row["d_peak"] = abs(row["peak_strain_axis"] / ref["peak_strain_axis"] - 1)
        row["d_vm"] = abs(row["vm_max"] / ref["vm_max"] - 1)
    return rows
# -


# ## Running the studies
#
# What to look for (full run, docs/stretcher.md has the tables): the peak strain reaches
# 1e-3 relative accuracy at h = 0.05 R, Δt = 0.01 s for all three runs; the Fig. 4.9 runs
# reach it already at h = 0.1 R, the remodeling run does not (1.5e-3) — its η1 ramp also
# makes its Δt error larger (observed order ≈ 1.6–1.7). The von Mises maximum, a pointwise
# maximum over quadrature points, converges more slowly in h. For fig49b (n = 4) the
# columns ρ, θ of the maximum jump between meshes (a flat plateau), for fig49a they stay
# just beneath ρc = 0.8 on the axis.

# +
results: dict = {}
for name, case in CASES.items():
    mesh = study(case, "h", HS, {"dt": DT_FIX})
    time = study(case, "dt", DTS, {"h": H_FIX})
    results[name] = {"mesh": mesh, "time": time}
    for label, rows, key in ((f"mesh (dt={DT_FIX:g})", mesh, "h"),
                             (f"dt (h={H_FIX:g})", time, "dt")):
        say(f"\n{name}: {label}")
        say(f"{key:>7s} {'dofs':>6s} {'steps':>5s} {'peak strain':>12s} {'d_peak':>9s} "
            f"{'vm max':>9s} {'d_vm':>9s} {'rho':>6s} {'theta':>6s} {'time s':>7s}")
        for r in rows:
            say(f"{r[key]:7.4g} {r['num_dofs']:6d} {r['steps']:5d} "
                f"{r['peak_strain_axis']:12.7f} {r['d_peak']:9.2e} {r['vm_max']:9.5f} "
                f"{r['d_vm']:9.2e} {r['vm_max_rho']:6.3f} {r['vm_max_theta_deg']:6.1f} "
                f"{r['wall_time']:7.1f}")
summary(folder, {"studies": results, "h": HS, "dt": DTS, "h_fixed": H_FIX, "dt_fixed": DT_FIX})
# -
