# # What accuracy costs: mesh size and element degree for the sphere
#
# The sphere of Appendix 1 at ν = 0.49 (nearly incompressible, like a cell) is solved with
# Lagrange P1, P2 and P3 elements on a family of meshes: interior size h, surface size h/5
# (the default pairing h = 0.25, h_surface = 0.05). For each run the table lists the number
# of displacement dofs, the assembly time (matrix and right-hand side), the solve time (LU
# factorization and back-substitution), the total time (mesh generation, forms, assembly
# and solve; the forms' JIT compilation is done beforehand by a warm-up solve and is not
# counted) and the largest relative strain error over the axis and the equator and over the
# loads n = 2 and n = 24.
#
# P1 locks at ν = 0.49: its error stays in the percent range down to small h. P2 and P3
# do not lock on these meshes; P3 reaches 1e-6 at a few thousand dofs.
#
# `DOLFINX_CELL_QUICK=1` or `CI=true` uses a shorter sweep; outputs (CSV and PNG) go to
# `results/demo_accuracy_cost/` or `$DOLFINX_CELL_OUT/demo_accuracy_cost/`.

# +
import time

from mpi4py import MPI

from dolfinx_cell import meshes
from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.io import save_figure, write_csv
from dolfinx_cell.scenes.sphere import SphereParams, run_sphere, sphere_scene

quiet()
comm = MPI.COMM_WORLD
out = out_dir("demo_accuracy_cost", comm)
NU = 0.49
LOADS = (2, 24)
if quick():
    sweep = {1: [0.2], 2: [0.4], 3: [0.5]}
else:
    sweep = {1: [0.4, 0.2, 0.1, 0.05, 0.025], 2: [0.5, 0.4, 0.25, 0.2, 0.1],
             3: [0.5, 0.4, 0.25, 0.125]}
# -

# ## Warm-up: compile every form once
#
# dolfinx compiles each form the first time it meets it (and caches it on disk), so a
# coarse solve per degree keeps compilation out of the timings.

# +
for degree in sweep:
    for n in LOADS:
        run_sphere(SphereParams(n=n, nu=NU, degree=degree, h=0.5, h_surface=None), comm=comm)
# -

# ## The sweep

# +
rows = []
say(f"{'P':>2} {'h':>6} {'h_surf':>6} {'dofs':>7} {'assembly s':>10} {'solve s':>8} "
    f"{'total s':>8} {'rel. error':>10}")
for degree, hs in sweep.items():
    for h in hs:
        p0 = SphereParams(nu=NU, degree=degree, h=h, h_surface=h / 5)
        t0 = time.perf_counter()
        g = sphere_scene(p0).geometry
        body = meshes.build(g.kind, comm, g.mesh, **g.size)
        t_mesh = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
        err, t_asm, t_solve, t_total = 0.0, 0.0, 0.0, 0.0
        for n in LOADS:
            r = run_sphere(SphereParams(n=n, nu=NU, degree=degree, h=h, h_surface=h / 5),
                           comm=comm, body=body)
            err = max(err, r["rel_error_axis"], r["rel_error_equator"])
            t_asm += r["assembly_seconds"] / len(LOADS)
            t_solve += r["solve_seconds"] / len(LOADS)
            t_total += r["total_seconds"] / len(LOADS)
        t_total += t_mesh
        rows.append((degree, h, h / 5, r["dofs"], t_asm, t_solve, t_total, err))
        say(f"{degree:2d} {h:6.3f} {h / 5:6.3f} {r['dofs']:7d} {t_asm:10.4f} {t_solve:8.4f} "
            f"{t_total:8.3f} {err:10.2e}")
write_csv(out / "accuracy_cost.csv", ["degree", "h", "h_surface", "dofs", "assembly_seconds",
                                      "solve_seconds", "total_seconds", "max_rel_error"],
          rows, comm)
# -

# ## Error against time, one line per degree

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for degree in sweep:
        sel = [row for row in rows if row[0] == degree]
        ax.loglog([row[6] for row in sel], [row[7] for row in sel], "o-", label=f"P{degree}")
    ax.axhline(1e-4, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("total time per solve (s), mesh included")
    ax.set_ylabel("max relative strain error")
    ax.set_title(f"sphere, ν = {NU}, n = 2 and 24")
    ax.legend()
    save_figure(fig, out / "error_vs_time.png")
    print(f"wrote {out}/accuracy_cost.csv and error_vs_time.png")
# -
