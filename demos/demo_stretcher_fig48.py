# # Optical stretcher, Fig. 4.8: cortical thickness against load concentration
#
# Table 4.4 of the thesis contrasts normal fibroblasts (cortex ≈ 20 % of the radius, load
# exponent n = 14–24) with malignant ones (≈ 15 %, n = 4–14). Which of the two differences
# matters more for the measured strain? Fig. 4.8 varies the cortical thickness from 10 to
# 25 % at n = 18, and n from 4 to 24 at a 20 % cortex; the thesis concludes that the strain
# is less sensitive to the cortex than to n, and smaller for larger n.
#
# Run it with `python3 demos/demo_stretcher_fig48.py` (from any folder) or under
# `mpirun -n 2`. Outputs: `$DOLFINX_CELL_OUT/stretcher_fig48/` (default `results/`),
# `fig48_cortex.png`, `fig48_n.png` and `summary.json`; `DOLFINX_CELL_QUICK=1` or
# `CI=true` for a coarse, fast run.

# +
from dolfinx_cell.demo_support import out_dir, quiet, say
from dolfinx_cell.scenes.stretcher_study import base_params, plot_curves, summary, sweep

quiet()
folder = out_dir("stretcher_fig48")
CORTEX = (0.10, 0.15, 0.20, 0.25)
NS = (4, 8, 12, 16, 20, 24)
# -

# ## The two sweeps
#
# Table 4.2 parameters of the 2.5 s fit, α = 2.5 (exponential profile), σ0 = 7.5 Pa for
# 2.5 s, 6 s in total. The mesh always has an interface at ρc = 1 − cortex, so the kink of
# the profile lies on element edges.

# +
by_cortex, curves_c = sweep(
    [(f"cortex {100 * c:.0f} %", {"cortex": c},
      base_params(params="table42-2.5s", t_load=2.5, n=18, cortex=c)) for c in CORTEX],
    keys=("peak_strain_axis",))
by_n, curves_n = sweep(
    [(f"n = {n}", {"n": n}, base_params(params="table42-2.5s", t_load=2.5, n=n, cortex=0.2))
     for n in NS],
    keys=("peak_strain_axis",))
# -

# ## The figures and the sensitivity
#
# The spread printed below is (max − min) / min of the peak axial strain over each sweep.
# In the full run the cortex sweep gives 0.0314, 0.0301, 0.0289, 0.0278 (spread 13 %) and
# the n sweep 0.0457 … 0.0254 (spread 80 %): the strain falls with n and depends far more
# on n than on the cortex, as the thesis says. Both figures plot the strain curves; the
# peaks are in `summary.json` (`by_cortex`, `by_n`).

# +
plot_curves(folder / "fig48_cortex.png", curves_c)
plot_curves(folder / "fig48_n.png", curves_n)
pc = [r["peak_strain_axis"] for r in by_cortex]
pn = [r["peak_strain_axis"] for r in by_n]
spread_c = (max(pc) - min(pc)) / min(pc)
spread_n = (max(pn) - min(pn)) / min(pn)
say(f"relative spread of peak strain: cortex 10-25 % -> {spread_c:.3f}, "
    f"n 4-24 -> {spread_n:.3f}")
summary(folder, {"figure": "4.8", "by_cortex": by_cortex, "by_n": by_n,
                 "spread_cortex": spread_c, "spread_n": spread_n})
# -
