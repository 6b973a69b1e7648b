# # Optical stretcher, Fig. 4.3: how steep is the cortex–cytoplasm transition?
#
# Teo's fibroblast (thesis chapter 4) is a sphere of three-parameter fluids (3pF: a spring k
# in parallel with a dashpot η2, the pair in series with a dashpot η1). A stiff, viscous
# cortex of thickness 1 − ρc surrounds a softer cytoplasm, and inside ρ < ρc every
# parameter moves from its cortical to its cytoplasmic value as exp(−α(ρc − ρ)/ρc)
# (eq. 80–83). α = 0 makes the cell homogeneous with the cortical values; a large α makes
# the transition steep, just beneath the cortex.
#
# Fig. 4.3 of the thesis sweeps α = 0, 1, 2.5, 5, 10 and reports that α = 2.5 fits the
# measured creep best. This demo repeats the sweep and plots the strain curves next to the
# k(ρ) and η1(ρ) profiles they come from.
#
# Run it with `python3 demos/demo_stretcher_fig43.py` (from any folder) or under
# `mpirun -n 2`. Outputs go to `results/stretcher_fig43/` (or
# `$DOLFINX_CELL_OUT/stretcher_fig43/`): `fig43.png` and `summary.json`.
# `DOLFINX_CELL_QUICK=1` or `CI=true` uses a coarse mesh (h = 0.3 R) and Δt = 0.1 s
# instead of h = 0.1 R and Δt = 0.01 s.

# +
from dolfinx_cell.demo_support import out_dir, quiet
from dolfinx_cell.scenes.stretcher_study import (
    base_params,
    plot_sweep_with_profiles,
    summary,
    sweep,
)

quiet()
folder = out_dir("stretcher_fig43")
ALPHAS = (0.0, 1.0, 2.5, 5.0, 10.0)
# -

# ## The sweep
#
# Every run uses the Table 4.2 parameters fitted to the 2.5 s experiment (cortex k = 150 Pa,
# η1 = 1500 Pa·s, η2 = 7.5 Pa·s; cytoplasm 30 / 3000 / 75), a 20 % cortex, the load
# σ0 cosⁿθ with n = 18 and σ0 = 7.5 Pa (the thesis gives no σ0) switched on for 2.5 s,
# and 6 s in total. The printed peak is the axial strain (pole displacement / R) at the end
# of loading; the residual is what is left at t = 6 s.

# +
cases = [(f"α = {a:g}", {"alpha": a},
          base_params(alpha=a, params="table42-2.5s", t_load=2.5, n=18)) for a in ALPHAS]
rows, curves = sweep(cases)
# -

# ## The figure and the summary
#
# Left: strain along the laser axis against time. Middle and right: k(ρ) and η1(ρ) for each
# α (both flat for ρ ≥ ρc = 0.8). Look at how far the peak moves: in the full run it rises
# from 0.0232 (α = 0) to 0.0378 (α = 10), +63 %, because a steeper profile leaves more of
# the cell at the soft cytoplasmic stiffness. So the thesis is right that the response
# depends strongly on α. Whether α = 2.5 *fits best* cannot be checked here: the
# experimental curves are not available. In the quick run, the α = 0 curve dips slightly
# below its residual right after unloading: that is the time error of Δt = 0.1 s, larger
# than η2/k = 0.05 s of the cortex, and it disappears at Δt = 0.01 s.

# +
plot_sweep_with_profiles(folder / "fig43.png", curves, cases[-1][2], "alpha", ALPHAS)
summary(folder, {"figure": "4.3", "params": "table42-2.5s", "n": 18, "t_load": 2.5,
                 "rows": rows})
# -
