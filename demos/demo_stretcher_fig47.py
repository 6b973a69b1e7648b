# # Optical stretcher, Fig. 4.7 / Table 4.5: the elastic sphere against the load exponent n
#
# Before the viscoelastic cell, the thesis checks its finite elements on a homogeneous
# elastic sphere under the stretcher's surface stress σ0 cosⁿθ, whose exact strains follow
# from Lur'e's series solution (Appendix 1). Table 4.5 lists FE and analytical strains for
# n = 2, 4, 6; Fig. 4.7 plots the strain along the laser axis and perpendicular to it
# against n = 2..24. A larger n concentrates the stress at the poles, so less of the
# surface is pulled and the cell stretches less.
#
# Run it with `python3 demos/demo_stretcher_fig47.py` (from any folder) or under
# `mpirun -n 2`. Outputs: `$DOLFINX_CELL_OUT/stretcher_fig47/` (default `results/`),
# `fig47.png` and `summary.json`. `DOLFINX_CELL_QUICK=1` or `CI=true` uses P2 on a uniform
# h = 0.3 mesh and n = 2, 4, 6, 12, 24 only.
# `demos/demo_sphere.py` does the same sweep with the sphere scene's own defaults.

# +
from dataclasses import replace

from mpi4py import MPI

from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.discrete.observables import AxisStrains
from dolfinx_cell.discrete.problem import Simulation
from dolfinx_cell.scenes.sphere import SphereParams, analytic_strains, sphere_scene
from dolfinx_cell.scenes.stretcher_study import plot_curves, summary

quiet()
folder = out_dir("stretcher_fig47")
NS = (2, 4, 6, 12, 24) if quick() else tuple(range(2, 25, 2))  # quick: Table 4.5 and the ends
# Table 4.5 of the thesis: FE axial, FE perpendicular, analytical axial, analytical perp.
THESIS_45 = {2: (0.0246, -0.0117, 0.0244, -0.0117), 4: (0.0247, -0.0087, 0.0245, -0.0087),
             6: (0.0233, -0.0068, 0.0231, -0.0068)}
# -

# ## Discretization
#
# σ0/G = 0.1355 and ν = 0.49 are the values that reproduce Table 4.5's analytical rows (the
# thesis states neither). The full run uses P3 on curved (quadratic) cells with h = 0.1 and
# h = 0.025 at the surface: at ν = 0.49 the near-incompressibility makes P2 pre-asymptotic
# on coarse meshes.

# +
base = SphereParams(h=0.3, h_surface=None, degree=2) if quick() else \
    SphereParams(h=0.1, h_surface=0.025, degree=3)
# -

# ## The sweep over n
#
# Each n is one linear solve. Printed per n: the FE strains (axial, perpendicular), the
# exact ones and the relative errors. In the full run every error is ≤ 1.3e-7, against the
# 0.6–0.7 % of the thesis's FE rows; Table 4.5's analytical values (0.02439, 0.02454,
# 0.02315 axial and −0.01174, −0.00875, −0.00681 perpendicular for n = 2, 4, 6) are
# reproduced; they are stored next to ours in `summary.json` (`thesis`).

# +
rows = []
for n in NS:
    p = replace(base, n=n)
    sim = Simulation(sphere_scene(p), MPI.COMM_WORLD)
    sim.run()
    fe = AxisStrains(sim, p.radius)()
    ex = analytic_strains(p)
    rows.append({"n": n, "fe_axis": fe[0], "fe_perp": fe[1], "exact_axis": ex[0],
                 "exact_perp": ex[1], "rel_err_axis": fe[0] / ex[0] - 1,
                 "rel_err_perp": fe[1] / ex[1] - 1, "thesis": THESIS_45.get(n)})
    say(f"n={n:2d}  FE {fe[0]:.6f} {fe[1]:.6f}  exact {ex[0]:.6f} {ex[1]:.6f}  "
        f"rel err {rows[-1]['rel_err_axis']:.2e} {rows[-1]['rel_err_perp']:.2e}")
# -

# ## The figure, and where the thesis and these results disagree
#
# In the full run the FE and Appendix 1 curves lie on top of each other (the quick P2 run
# on a coarse mesh is up to 3 % off at large n). The axial strain peaks at n = 4 and then
# falls. The thesis says the strain at n = 4 is "approximately one-third larger"
# than at n = 24; Appendix 1 gives 0.024539 / 0.015113 = 1.62, i.e. 62 % larger.

# +
ns = [r["n"] for r in rows]
plot_curves(folder / "fig47.png",
            [("FE, along axis", ns, [r["fe_axis"] for r in rows]),
             ("Appendix 1, along axis", ns, [r["exact_axis"] for r in rows]),
             ("FE, perpendicular", ns, [r["fe_perp"] for r in rows]),
             ("Appendix 1, perpendicular", ns, [r["exact_perp"] for r in rows])],
            xlabel="n", ylabel="strain")
r4 = rows[NS.index(4)]["exact_axis"] / rows[NS.index(24)]["exact_axis"]
say(f"axial strain n=4 / n=24 = {r4:.3f} (thesis: 'approximately one-third larger')")
summary(folder, {"figure": "4.7", "sigma0_over_G": base.sigma0 / base.G, "rows": rows,
                 "ratio_n4_n24": r4, "degree": base.degree, "h": base.h})
# -
