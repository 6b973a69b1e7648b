# # Optical stretcher, Table 4.2 / Fig. 4.6: separate fits against the remodeling model
#
# The fibroblasts were stretched for 0.2 s and for 2.5 s. Fitted separately (Table 4.2),
# the two experiments need very different cortical viscosities η1: 60 Pa·s for the short
# load, 1500 Pa·s for the long one. The thesis reads this as active remodeling of the
# cytoskeleton under load and proposes one set (Table 4.3, eq. 85) in which η1 ramps
# linearly from 150 to 3000 Pa·s in the cortex (300 to 6000 in the cytoplasm) between
# τ1 = 0.2 s and τ1 + τ2 = 0.4 s after loading starts. Fig. 4.6 claims that this single
# set fits both loadings.
#
# This demo runs the four combinations — each separate fit under its own load, and the
# remodeling set under both — and plots the strain along the laser axis.
#
# Run it with `python3 demos/demo_stretcher_fig46.py` (from any folder) or under
# `mpirun -n 2`. Outputs: `$DOLFINX_CELL_OUT/stretcher_fig46/` (default `results/`),
# `fig46.png` and `summary.json`; `DOLFINX_CELL_QUICK=1` or `CI=true` for a coarse, fast
# run.

# +
from dolfinx_cell.demo_support import out_dir, quiet, say
from dolfinx_cell.scenes.stretcher_study import base_params, plot_curves, summary, sweep

quiet()
folder = out_dir("stretcher_fig46")
CASES = (("table42-0.2s", 0.2), ("table43", 0.2), ("table42-2.5s", 2.5), ("table43", 2.5))
# -

# ## The four runs
#
# All share n = 18, a 20 % cortex, α = 2.5 with the exponential profile, σ0 = 7.5 Pa and
# 6 s in total. Printed: the peak axial strain and when it occurs (the end of loading),
# and the residual strain at 6 s.

# +
cases = [(f"{params}, {t_load:g} s load", {"params": params, "t_load": t_load},
          base_params(params=params, t_load=t_load)) for params, t_load in CASES]
rows, curves = sweep(cases, keys=("peak_strain_axis", "t_peak", "residual_strain_axis",
                                  "wall_time"))
# -

# ## The figure, and where the thesis and these results disagree
#
# The separate Table 4.2 fits reproduce their experiments by construction, so they stand in
# for the data here. In the full run their peaks are 0.0234 (0.2 s load) and 0.0289 (2.5 s
# load): a ratio of 1.23. The remodeling set gives 0.0174 and 0.0313: a ratio of 1.80.
# Strains are linear in σ0, so no common σ0 can make the Table 4.3 set match both: at the
# same σ0 and n it is 26 % too low at 0.2 s or 8 % too high at 2.5 s — unless the two
# experiments used different stresses or n, which the thesis does not say. Compare the
# ratios printed by this cell, not the absolute values (σ0 = 7.5 Pa is our choice).

# +
peak = {(r["params"], r["t_load"]): r["peak_strain_axis"] for r in rows}
say(f"2.5 s / 0.2 s peak ratio: separate fits "
    f"{peak['table42-2.5s', 2.5] / peak['table42-0.2s', 0.2]:.2f}, remodeling set "
    f"{peak['table43', 2.5] / peak['table43', 0.2]:.2f}")
plot_curves(folder / "fig46.png", curves)
summary(folder, {"figure": "4.6", "n": 18, "sigma0": base_params().sigma0, "rows": rows})
# -
