# # Optical stretcher, Fig. 4.4: the shape of the cortex–cytoplasm transition
#
# Fig. 4.3 varied the steepness α of the radial profile of the 3pF parameters; Fig. 4.4
# keeps α = 2.5 and changes its *form*: exponential (eq. 80–83), linear or logarithmic.
# The thesis reports that the exponential form fits the creep data best, but it does not
# write the other two forms down. The `linear` and `log` forms here are this package's
# choice: both equal the exponential at ρ = 0 and at ρc, so only the path between differs
# (see `RadialProfile` and docs/stretcher.md).
#
# Run it with `python3 demos/demo_stretcher_fig44.py` (from any folder) or under
# `mpirun -n 2`. Outputs: `$DOLFINX_CELL_OUT/stretcher_fig44/` (default `results/`),
# `fig44.png` and `summary.json`; `DOLFINX_CELL_QUICK=1` or `CI=true` for a coarse, fast
# run.

# +
from dolfinx_cell.demo_support import out_dir, quiet
from dolfinx_cell.scenes.stretcher_study import (
    base_params,
    plot_sweep_with_profiles,
    summary,
    sweep,
)

quiet()
folder = out_dir("stretcher_fig44")
FORMS = ("exp", "linear", "log")
# -

# ## The three forms
#
# The same setting as Fig. 4.3: Table 4.2 parameters of the 2.5 s fit, 20 % cortex,
# σ0 = 7.5 Pa with n = 18 for 2.5 s, 6 s in total, α = 2.5.

# +
cases = [(form, {"profile": form},
          base_params(profile=form, params="table42-2.5s", t_load=2.5, n=18))
         for form in FORMS]
rows, curves = sweep(cases)
# -

# ## The figure and the summary
#
# Left: axial strain against time; middle and right: k(ρ) and η1(ρ) of each form. In the
# full run the peak strains are 0.0289 (exp), 0.0258 (linear) and 0.0269 (log): the form
# changes the peak by about 11 %, less than α does (Fig. 4.3). The exponential form leaves
# the most of the interior near the soft cytoplasmic k and so strains most. Which form
# fits best is the thesis's claim about its data and cannot be checked without them.

# +
plot_sweep_with_profiles(folder / "fig44.png", curves, cases[-1][2], "profile", FORMS)
summary(folder, {"figure": "4.4", "params": "table42-2.5s", "n": 18, "t_load": 2.5,
                 "rows": rows})
# -
