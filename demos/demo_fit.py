# # Fitting a cell's parameters to a measured creep curve
#
# A researcher starts from a curve, not from parameters. This demo makes such a curve —
# the block's axial strain under creep and recovery for a Kelvin–Voigt solid with known
# E and η, sampled every 2 s with 1 % noise — writes it as a CSV file, and fits E and η
# back from a start a factor 3 away, first through the library, then through the command
# line. It then shows what the uncertainty report says when the data cannot tell two
# parameters apart. The same calls fit the stretcher (`strain_axis`) and the pipette
# (`displacement_um`); see `docs/fitting.md`.
#
# `DOLFINX_CELL_QUICK=1` or `CI=true` samples (and steps) every 5 s instead of 2 s; outputs
# go to `results/demo_fit/` or `$DOLFINX_CELL_OUT/demo_fit/`. Runs under `mpirun -n 2`
# (each forward run then uses both ranks).
#
# ## The data: a CSV of t, the observable and sigma
#
# The observable's column is named after the scene's record column (`strain_zz` for the
# block); `sigma` (optional) is one standard deviation of each value, and a comment line
# states the units.

# +
import dataclasses

import numpy as np
from mpi4py import MPI

from dolfinx_cell.cli import main as cli_main
from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.fitting import fit, read_csv
from dolfinx_cell.io import write_text
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes import block

quiet()
comm = MPI.COMM_WORLD
out = out_dir("demo_fit", comm)
DT = 5.0 if quick() else 2.0  # the sampling interval, also the fit's time step
true = block.BlockParams(model="kv", E=0.1, eta=2.0, t_off=30.0, t_end=60.0, dt=DT)
rec = block.simulate(true, comm=comm)
last = {float(r["t"]): float(r["strain_zz"]) for r in rec.rows}  # after any jump
t = np.array(sorted(last))[1:]
clean = np.array([last[x] for x in t])
sigma = 0.01 * np.abs(clean).max()
noisy = clean + sigma * np.random.default_rng(7).standard_normal(len(t))
lines = ["# KV creep (t < 30) and recovery, 1 % noise", "# units: t=1, strain_zz=1",
         "t,strain_zz,sigma"] + [f"{a:g},{b:.8g},{sigma:.3g}" for a, b in zip(t, noisy)]
write_text(out / "cell.csv", "\n".join(lines) + "\n", comm)
say(f"wrote {len(t)} points to {out / 'cell.csv'}")
# -

# ## Fit through the library
#
# `fit(module, start, data, free)` evaluates the scene on one time grid, chosen at the
# start (here: the data's instants) and frozen, so that the cost is smooth in the
# parameters. Positive parameters are fitted in log space; the sensitivities are central
# differences (two forward runs per parameter and iteration). At the optimum the report
# gives the 95 % intervals from the covariance s² (JᵀJ)⁻¹, the correlation and flags.

# +
data = read_csv(out / "cell.csv", None, block.OBSERVABLES)
start = dataclasses.replace(true, E=0.3, eta=2.0 / 3)
r = fit(block, start, data, ["E", "eta"], grid=TimeGrid.frozen(np.r_[0.0, data.t], 60.0),
        comm=comm)
for name in r.free:
    lo, hi = r.ci95[name]
    say(f"{name:4s} = {r.estimates[name]:.5g}   95 % [{lo:.5g}, {hi:.5g}]   "
        f"(true {getattr(true, name):g})")
    if not lo <= getattr(true, name) <= hi:
        say(f"  note: the true {name} is outside this interval (expected in 1 of 20 curves)")
say(f"cost {r.cost:.3g} for {len(data)} points, {r.iterations} iterations, "
    f"{r.forward_runs} forward runs, {r.seconds:.1f} s; correlation {r.correlation[0][1]:.3f}")
if not r.success or r.flags:
    raise RuntimeError(f"the fit of identifiable parameters failed: {r.message} {r.flags}")
# -

# ## The same from the command line
#
# The scene's own options set the start and the fixed parameters; `--out` writes
# `fit.json`, `fit.csv` (data, fit, residual) and `fit.png`.
#
#     python -m dolfinx_cell fit block --model kv --t-off 30 --dt 2 --E 0.3 --eta 0.667 \
#         --data cell.csv --free E,eta --out results/demo_fit

# +
status = cli_main(["fit", "block", "--model", "kv", "--t-off", "30", "--dt", f"{DT:g}",
                   "--E", "0.3", "--eta", "0.667", "--data", str(out / "cell.csv"),
                   "--free", "E,eta", "--out", str(out)])
if status != 0:
    raise RuntimeError(f"the fit command failed with status {status}")
# -

# ## When the data cannot tell parameters apart
#
# An SLS creep curve that ends at 1/60 of its creep time shows the instantaneous
# compliance 1/(E0 + E1) and the first part of the rise: E0 and E1 enter almost only as
# their sum. The fit still finds a minimum, but the report flags the pair.

# +
sls = block.BlockParams(model="sls", t_end=0.5, dt=0.05)
rec = block.simulate(sls, comm=comm)
last = {float(r_["t"]): float(r_["strain_zz"]) for r_ in rec.rows}
ts = np.array(sorted(last))[1:]
ys = np.array([last[x] for x in ts])
sd = 0.01 * np.abs(ys)
d2 = dataclasses.replace(data, t=ts, y=ys + sd * np.random.default_rng(1).standard_normal(
    len(ts)), sigma=sd, observable="strain_zz")
r2 = fit(block, sls, d2, ["E0", "E1"], grid=TimeGrid.frozen(np.r_[0.0, ts], 0.5), comm=comm)
for flag in r2.flags:
    say(f"flag: {flag}")
if not r2.flags:
    raise RuntimeError("the correlated pair E0, E1 was not flagged")
# -
