# # Optical stretcher, Fig. 4.9: where is the spring of the cytoskeleton loaded most?
#
# Fig. 4.9 of the thesis maps the von Mises stress of the *spring* element of the 3pF (the
# k of its Kelvin–Voigt part, a proxy for the load carried by the elastic cytoskeleton) at
# the end of a 2.5 s load, for the two cell types of Table 4.4: (a) a normal cell, n = 24
# with a 20 % cortex, and (b) a malignant one, n = 4 with a 15 % cortex. The thesis finds the
# maximum (a) offset from the centre, just beneath the cortex, and (b) in the perinuclear
# region.
#
# The spring stress is s = (1 + η2/η1)·h, h being the Maxwell-branch stress of the parallel
# form in which the engine integrates the 3pF (derived in `dolfinx_cell/discrete/observables.py`);
# its maximum is taken over all quadrature points and reported as (ρ, θ), θ from the laser
# axis.
#
# Run it with `python3 demos/demo_stretcher_fig49.py` (from any folder) or under
# `mpirun -n 2`. Outputs go to `$DOLFINX_CELL_OUT/stretcher_fig49/` (default `results/`):
# `summary.json`, and per case a folder `a_n24_cortex20/`, `b_n4_cortex15/` with `fig49.png`
# and the run's own files (`stretcher.json/.csv/.png` and `stretcher.xdmf` with the
# displacement, the spring von Mises stress and k, η1, η2 — open it in ParaView).
# `DOLFINX_CELL_QUICK=1` or `CI=true` for a coarse, fast run.

# +
from dolfinx_cell.demo_support import out_dir, quiet, say
from dolfinx_cell.scenes.stretcher import run_stretcher
from dolfinx_cell.scenes.stretcher_study import base_params, plot_vm_map, summary

quiet()
CASES = (("a_n24_cortex20", 24, 0.20), ("b_n4_cortex15", 4, 0.15))
# -

# ## The two cells
#
# Table 4.2 parameters of the 2.5 s fit, α = 2.5 (exponential profile), σ0 = 7.5 Pa for
# 2.5 s. `vm_time=2.5` takes the map at the end of loading; `keep_map=True` returns the
# von Mises values at every quadrature point with their (r, z) for the plot. In each map the
# red star marks the maximum and the white dashes the cortex boundary ρ = ρc.

# +
rows = []
for name, n, cortex in CASES:
    folder = out_dir(f"stretcher_fig49/{name}")
    p = base_params(params="table42-2.5s", t_load=2.5, n=n, cortex=cortex, vm_time=2.5)
    r = run_stretcher(p, folder, keep_map=True)
    m = r.pop("vm_map")
    plot_vm_map(folder / "fig49.png", m, r, f"n = {n}, cortex {100 * cortex:.0f} %, t = 2.5 s")
    rows.append({"case": name, "n": n, "cortex": cortex, "vm_max": r["vm_max"],
                 "vm_max_rho": r["vm_max_rho"], "vm_max_theta_deg": r["vm_max_theta_deg"],
                 "rho_c": 1 - cortex, "peak_strain_axis": r["peak_strain_axis"]})
    say(f"{name}: vm_max={r['vm_max']:.4f} Pa at rho={r['vm_max_rho']:.3f} "
        f"(rho_c={1 - cortex:.2f}), theta={r['vm_max_theta_deg']:.1f} deg")
# -

# ## What the maps show, against the thesis
#
# (a) n = 24: in the full run the maximum, 3.46 Pa, sits at ρ = 0.785 on the laser axis
# (θ ≈ 0°), just beneath the cortex at ρc = 0.8 — as the thesis says. (b) n = 4: 3.85 Pa at
# ρ ≈ 0.57, θ ≈ 35°, inside the cytoplasm about half-way to the surface. "Perinuclear" is
# qualitatively consistent, but the maximum is not at the centre, and it lies on a broad,
# flat plateau of the map: its *location* moves with the mesh (ρ ≈ 0.49 on the axis at
# h = 0.2 R, ρ ≈ 0.52, θ ≈ 30° from h = 0.05 R on; see `demo_stretcher_convergence.py`),
# while its value changes by only 0.13 % from h = 0.1 R to 0.025 R. Trust the value and
# the plateau, not the star.

# +
summary(out_dir("stretcher_fig49"), {"figure": "4.9", "rows": rows})
# -
