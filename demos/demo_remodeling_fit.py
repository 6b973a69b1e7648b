# # Does one remodeling cell explain both optical-stretcher loadings? (thesis ch. 4)
#
# The thesis fitted the fibroblast's creep separately for a 0.2 s and a 2.5 s load
# (Table 4.2) and found cortical η1 = 60 Pa·s for the short load but 1500 Pa·s for the
# long one. It read this as remodeling: η1 rises twentyfold after a delay (eq. 85,
# Table 4.3: η1 150 → 3000 Pa·s in the cortex and 300 → 6000 in the cytoplasm between
# τ1 = 0.2 s and τ1 + τ2 = 0.4 s), and said this one set fits both. At the same σ0 and
# n the Table 4.3 set gives a 2.5 s / 0.2 s peak ratio of 1.80 where the separate fits
# give 1.23 (`docs/stretcher.md`).
#
# Here the question is asked as a fit: take the two creep curves the Table 4.2 sets
# produce (each under its own loading), and fit the remodeling model's four η1 values
# and its two time constants to **both curves at once** (`fit_curves`: shared free
# parameters, each curve with its own load duration). k and η2 keep the Table 4.3
# values (those of the 2.5 s fit). The report says how well the best set reproduces each
# curve and whether the set is identifiable.
#
# `DOLFINX_CELL_QUICK=1` or `CI=true`: a coarse mesh, 4 + 6 samples per curve (the fit's
# forward runs step on their instants), the cortex's two η1 values only and one
# iteration (the answer is then only indicative). Outputs go to
# `results/demo_remodeling_fit/` (or `$DOLFINX_CELL_OUT/…`): `fit.json`, `fit.csv`,
# `fit.png`.

# +
import dataclasses

import numpy as np
from mpi4py import MPI

from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.fitting import Data, fit_curves
from dolfinx_cell.fitting.model import sample
from dolfinx_cell.fitting.output import write_fit
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes import stretcher

quiet()
comm = MPI.COMM_WORLD
out = out_dir("demo_remodeling_fit", comm)
QUICK = quick()
h = 0.5 if QUICK else 0.3  # mesh size / R (the peak strain moves by < 1 % from 0.3 to 0.1)
iterations = 1 if QUICK else 25
steps = {"dt": 0.1} if QUICK else {}  # quick: fixed steps (else adaptive, rtol 1e-3)
n_load, n_after = (4, 6) if QUICK else (10, 15)  # samples during and after the load
# -

# ## The data: the curves of the two separate fits
#
# Each Table 4.2 set under its own load (0.2 s or 2.5 s, σ0 = 7.5 Pa, n = 18, 6 s in
# all), sampled at 10 times during the load and 15 after (quick: 4 and 6). Each curve's
# σ is 1 % of its peak, so that both weigh alike and a residual reads in percent of the
# peak.

# +
curves = []
start = {"eta1_cortex": 150.0, "eta1_cyto": 300.0, "eta1_cortex_final": 3000.0,
         "eta1_cyto_final": 6000.0, "tau1": 0.2, "tau2": 0.2}
for name, t_load in (("table42-0.2s", 0.2), ("table42-2.5s", 2.5)):
    t = np.r_[np.linspace(0.02, t_load, n_load), np.linspace(t_load + 0.2, 6.0, n_after)]
    p = stretcher.StretcherParams(params=name, t_load=t_load, h=h, **steps)
    rec = stretcher.simulate(p, TimeGrid.frozen(np.r_[0.0, t], p.t_end), comm)
    y = sample(rec.rows, "strain_axis", t)
    curves.append((stretcher.StretcherParams(params="table43", t_load=t_load, h=h, **steps,
                                             **start),
                   Data(t, y, np.full(len(t), 0.01 * y.max()), "strain_axis", source=name)))
    say(f"{name} under its {t_load} s load: peak strain {y.max():.5f}")
# -

# ## The joint fit
#
# The four η1 values enter the step matrix through the material only, so their
# sensitivities are tangent-linear; τ1 and τ2 move the ramp's kinks in time and get
# central differences. τ1 and τ2 are bounded to [0.01, 5] s (within the experiment).
# Each curve's forward runs step on the grid of the scene at the start, plus the data's
# times (quick: on the data's times only, the instants the data were made on).

# +
free = ["eta1_cortex", "eta1_cortex_final"] if QUICK else list(start)
bounds = {k: (0.01, 5.0) for k in ("tau1", "tau2") if k in free}
grids = [TimeGrid.frozen(np.r_[0.0, d.t], p.t_end) for p, d in curves] if QUICK else None
r = fit_curves(stretcher, curves, free, bounds, grids=grids, comm=comm,
               max_iterations=iterations)
for name in r.free:
    lo, hi = r.ci95[name]
    say(f"{name:18s} {start[name]:>8g} -> {r.estimates[name]:<12.5g} 95 % [{lo:.4g}, "
        f"{hi:.4g}]   ({r.sensitivity_method[name]})")
res, which = np.array(r.residuals), np.array(r.curve)
rms = [float(np.sqrt(np.mean(res[which == k] ** 2))) for k in (0, 1)]
worst = [float(np.max(np.abs(res[which == k]))) for k in (0, 1)]
say(f"cost {r.cost:.6g} ({len(res)} points, {r.iterations} iterations, "
    f"{r.forward_runs} forward runs, {r.seconds:.0f} s); condition number "
    f"{r.condition_number:.3g}")
for k, (_, d) in enumerate(curves):
    say(f"curve {d.source}: rms misfit {rms[k]:.2f} % of its peak, worst {worst[k]:.2f} %")
for line in r.flags:
    say(f"flag: {line}")
write_fit(out, dataclasses.asdict(r), comm)
if not np.isfinite(r.cost):
    raise RuntimeError("the joint fit produced a non-finite cost")
# -

# ## Peak ratio of the best set
#
# The separate fits give the 2.5 s / 0.2 s peak ratio the data have; the best
# remodeling set's ratio says how far one set can come.

# +
fitted = np.array(r.fitted)
peaks = [float(np.max(fitted[which == k])) for k in (0, 1)]
data_peaks = [float(np.max(d.y)) for _, d in curves]
say(f"peak ratio 2.5 s / 0.2 s: data {data_peaks[1] / data_peaks[0]:.3f}, best remodeling "
    f"set {peaks[1] / peaks[0]:.3f}, Table 4.3 set 1.80")
# -

# ## What this says
#
# (Full mode, h = 0.3 R.) No remodeling set reproduces both curves: the best one misfits
# them by about 10 % of their peaks (rms 9.4 % and 10.4 %), and it lies on the edge of
# the admissible set — the final η1 values run off towards infinity (the remodeled cell
# stops flowing) and the cytoplasm's initial η1 towards zero, so the intervals span
# decades and the set is flagged as not identifiable. The reason is structural: the
# permanent strain is the dashpot's flow ∫σ/η1 dt, and with one η1(t) for both
# experiments the 2.5 s load flows at least as much as the 0.2 s load, while the two
# separate fits leave 0.0043 after the long load and 0.0088 after the short one. See
# `docs/fitting.md`.
