# # The elastic sphere of Appendix 1
#
# A homogeneous elastic sphere carries the optical stretcher's surface stress
# σ_r = σ0 cosⁿθ (θ from the laser axis). Lur'e's series solution gives the exact strains
# along the axis and across it, so this scene validates the whole solver chain: gmsh mesh,
# axisymmetric kinematics, surface loads and the linear solve.
#
# Run it with `python3 demos/demo_sphere.py` or `mpirun -n 2 python3 demos/demo_sphere.py`.
# Outputs go to `results/demo_sphere/` (or `$DOLFINX_CELL_OUT/demo_sphere/`);
# `DOLFINX_CELL_QUICK=1` shortens the sweep.

# +
import os
from pathlib import Path

from mpi4py import MPI

from dolfinx_cell import meshes
from dolfinx_cell.io import check_writable, save_figure, write_csv
from dolfinx_cell.scenes.sphere import SphereParams, run_sphere, sphere_scene

comm = MPI.COMM_WORLD
quick = os.environ.get("DOLFINX_CELL_QUICK", "") not in ("", "0")
out = Path(os.environ.get("DOLFINX_CELL_OUT", "results")) / "demo_sphere"
check_writable(out, comm)


def say(*args):
    if comm.rank == 0:
        print(*args, flush=True)
# -

# ## One solve with the default discretization
#
# `SphereParams()` holds the thesis's Table 4.5 setting: ν = 0.49, σ0/G = 0.1355 and
# radius 1, with the default P3 elements on a curved (quadratic) mesh refined towards the
# surface. `run_sphere` solves, compares with the analytical strains and, given a folder,
# writes `sphere.xdmf` (displacement and von Mises stress; open it in ParaView) and
# `summary.json`.

# +
p = SphereParams(n=2)
r = run_sphere(p, out, comm)
say(f"dolfinx {r['dolfinx_version']} on {comm.size} rank(s), {r['dofs']} dofs")
say(f"axial strain      FE {r['strain_axis']:.8f}  exact {r['analytic_axis']:.8f}  "
    f"rel. error {r['rel_error_axis']:.1e}")
say(f"equatorial strain FE {r['strain_equator']:.8f}  exact {r['analytic_equator']:.8f}  "
    f"rel. error {r['rel_error_equator']:.1e}")
say(f"assembly {r['assembly_seconds']:.3f} s, solve {r['solve_seconds']:.3f} s")
# -

# ## Strain against the load exponent n (thesis Fig. 4.7)
#
# A larger n concentrates the stress near the poles. One mesh serves every n: it is built
# once and handed to each solve.

# +
ns = [2, 8, 24] if quick else list(range(2, 25, 2))
g = sphere_scene(p).geometry
body = meshes.build(g.kind, comm, g.mesh, **g.size)
rows = []
say(f"{'n':>3} {'axial':>11} {'exact':>11} {'equatorial':>11} {'exact':>11} {'max rel err':>11}")
for n in ns:
    r = run_sphere(SphereParams(n=n), comm=comm, body=body)
    err = max(r["rel_error_axis"], r["rel_error_equator"])
    rows.append((n, r["strain_axis"], r["analytic_axis"], r["strain_equator"],
                 r["analytic_equator"], err))
    say(f"{n:3d} {r['strain_axis']:11.7f} {r['analytic_axis']:11.7f} "
        f"{r['strain_equator']:11.7f} {r['analytic_equator']:11.7f} {err:11.1e}")
write_csv(out / "strain_vs_n.csv", ["n", "strain_axis", "analytic_axis", "strain_equator",
                                    "analytic_equator", "max_rel_error"], rows, comm)
# -

# ## A plot
#
# Rank 0 draws the strains against n; the markers are the finite-element values, the lines
# the analytical solution.

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    nn = [row[0] for row in rows]
    ax.plot(nn, [row[2] for row in rows], "-", color="C0", label="axial, exact")
    ax.plot(nn, [row[1] for row in rows], "o", color="C0", label="axial, FE")
    ax.plot(nn, [row[4] for row in rows], "-", color="C1", label="equatorial, exact")
    ax.plot(nn, [row[3] for row in rows], "s", color="C1", label="equatorial, FE")
    ax.set_xlabel("n in σ0 cosⁿθ")
    ax.set_ylabel("strain")
    ax.legend(fontsize=8)
    save_figure(fig, out / "strain_vs_n.png")
    print(f"wrote {out}/sphere.xdmf, summary.json, strain_vs_n.csv, strain_vs_n.png")
# -
