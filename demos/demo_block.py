# # The viscoelastic block benchmark (thesis sect. 3.2.5, Table 3.1)
#
# A cylinder quarter in (r, z) under a uniform traction σ0 = 0.01 on its top, with the
# axis and the bottom as symmetries: a uniaxial stress state whose axial strain is the 1D
# creep strain of the material law. The thesis's SLS (µ0 = 0.1, µ1 = 0.2, η1 = 2,
# ν = 0.49, Δt = 0.5) showed a 9.5 % error, traced to its pseudo-updated configuration;
# the small-strain generalized-Maxwell engine here has no such error, and the remaining
# time-discretization error falls as Δt². The same holds for the Kelvin–Voigt solid,
# the three-parameter fluid, a two-branch Prony series and the Burgers fluid, in creep
# and in recovery (unloading at t = 30).
#
# `DOLFINX_CELL_QUICK=1` runs fewer steps; outputs (CSV, PNG) go to
# `results/demo_block/` or `$DOLFINX_CELL_OUT/demo_block/`. Runs under `mpirun -n 2`.

# +
import os
from pathlib import Path

import numpy as np
from mpi4py import MPI

from dolfinx_cell.io import check_writable, save_figure, write_csv
from dolfinx_cell.scenes.block import MODELS, BlockParams, run_block

comm = MPI.COMM_WORLD
quick = os.environ.get("DOLFINX_CELL_QUICK", "") not in ("", "0")
out = Path(os.environ.get("DOLFINX_CELL_OUT", "results")) / "demo_block"
check_writable(out, comm)
t_end = 40.0 if quick else 60.0
dts = (1.0, 0.5) if quick else (1.0, 0.5, 0.25, 0.125)


def say(*args):
    if comm.rank == 0:
        print(*args, flush=True)
# -

# ## Table 3.1: the SLS at Δt = 0.5, with the thesis's load step and with an ideal jump

# +
for l_step in (1, 0):
    r = run_block(BlockParams(dt=0.5, t_end=t_end, l_step=l_step), comm=comm)
    say(f"SLS, L_step = {l_step}: max relative error {r['max_rel_error']:.2e} (thesis: 9.5e-02)")
# -

# ## Every model, creep and recovery, as Δt halves

# +
rows, series = [], {}
for model in MODELS:
    errs = []
    for dt in dts:
        r = run_block(BlockParams(model=model, dt=dt, t_end=t_end, t_off=t_end / 2), comm=comm)
        errs.append(r["max_rel_error"])
        rows.append([model, dt, r["max_rel_error"], r["counters"]["factorizations"]])
        if dt == 0.5:
            series[model] = (np.array(r["t"]), np.array(r["strain_zz"]), np.array(r["exact"]))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    say(f"{model:8s} errors {' '.join(f'{e:.2e}' for e in errs)}  observed orders "
        f"{' '.join(f'{p:.2f}' for p in orders)}")
write_csv(out / "errors.csv", ["model", "dt", "max_rel_error", "factorizations"], rows, comm)
# -

# ## Strain histories against the closed forms (Δt = 0.5)

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for model, (t, e, ex) in series.items():
        ax.plot(t, ex, "k-", lw=0.8)
        ax.plot(t[::4], e[::4], "o", ms=3, label=model)
    ax.set_xlabel("t")
    ax.set_ylabel("axial strain ε_zz")
    ax.set_title("block creep and recovery: FE (markers), closed form (lines)")
    ax.legend()
    save_figure(fig, out / "block.png")
    say(f"wrote {out / 'block.png'} and {out / 'errors.csv'}")
# -
