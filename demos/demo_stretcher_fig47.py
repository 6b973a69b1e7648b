"""Fig. 4.7 / Table 4.5: the elastic sphere's strains against n = 2..24, FE vs Appendix 1.

σ0/G = 0.1355, ν = 0.49 (the values that reproduce Table 4.5's analytical rows), P3 on
curved cells (P2 at ν = 0.49 is pre-asymptotic on coarse meshes).
"""

from __future__ import annotations

from dataclasses import replace

from stretcher_common import QUICK, out_dir, plot_curves, say, summary
from mpi4py import MPI

from dolfinx_cell.problem import Simulation
from dolfinx_cell.scenes.sphere import SphereParams, analytic_strains, sphere_scene, sphere_strains

NS = tuple(range(2, 25, 2))
THESIS_45 = {2: (0.0246, -0.0117, 0.0244, -0.0117), 4: (0.0247, -0.0087, 0.0245, -0.0087),
             6: (0.0233, -0.0068, 0.0231, -0.0068)}  # FE axis, FE perp, analytic axis, perp


def main() -> dict:
    folder = out_dir("stretcher_fig47")
    base = SphereParams(h=0.3, h_surface=None, degree=2) if QUICK else \
        SphereParams(h=0.1, h_surface=0.025, degree=3)
    rows = []
    for n in NS:
        p = replace(base, n=n)
        sim = Simulation(sphere_scene(p), MPI.COMM_WORLD)
        sim.run()
        fe = sphere_strains(sim)
        ex = analytic_strains(p)
        rows.append({"n": n, "fe_axis": fe[0], "fe_perp": fe[1], "exact_axis": ex[0],
                     "exact_perp": ex[1], "rel_err_axis": fe[0] / ex[0] - 1,
                     "rel_err_perp": fe[1] / ex[1] - 1, "thesis": THESIS_45.get(n)})
        say(f"n={n:2d}  FE {fe[0]:.6f} {fe[1]:.6f}  exact {ex[0]:.6f} {ex[1]:.6f}  "
            f"rel err {rows[-1]['rel_err_axis']:.2e} {rows[-1]['rel_err_perp']:.2e}")
    ns = [r["n"] for r in rows]
    plot_curves(folder / "fig47.png",
                [("FE, along axis", ns, [r["fe_axis"] for r in rows]),
                 ("Appendix 1, along axis", ns, [r["exact_axis"] for r in rows]),
                 ("FE, perpendicular", ns, [r["fe_perp"] for r in rows]),
                 ("Appendix 1, perpendicular", ns, [r["exact_perp"] for r in rows])],
                xlabel="n", ylabel="strain")
    r4 = rows[NS.index(4)]["exact_axis"] / rows[NS.index(24)]["exact_axis"]
    say(f"axial strain n=4 / n=24 = {r4:.3f} (thesis: 'approximately one-third larger')")
    out = {"figure": "4.7", "sigma0_over_G": base.sigma0 / base.G, "rows": rows,
           "ratio_n4_n24": r4, "degree": base.degree, "h": base.h}
    summary(folder, out)
    return out


if __name__ == "__main__":
    main()
