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
# This demo first derives the time-stepping scheme, then watches it work: it steps the
# block by hand, reads the internal stress variables after each step and checks them
# against the recursion computed by hand. Then it runs the benchmark with `run_block`.
#
# `DOLFINX_CELL_QUICK=1` or `CI=true` runs a shorter history (20 s instead of 60), two
# step sizes and one tolerance; outputs (CSV, PNG) go to
# `results/demo_block/` or `$DOLFINX_CELL_OUT/demo_block/`. Runs under `mpirun -n 2`.
#
# ## The generalized Maxwell law
#
# The law is an equilibrium spring E∞ in parallel with N Maxwell branches, each a spring
# E_j in series with a dashpot η_j = E_j τ_j (τ_j the relaxation time), and optionally a
# parallel dashpot η∞. Every part shares one Poisson ratio ν, so the stress of each part
# is its modulus times one isotropic operator D(1, ν) (`elastic_stress(ε, 1, ν)`):
#
#     σ = D(E∞, ν) ε + Σ_j h_j + η∞ D(1, ν) ε̇,    ḣ_j + h_j / τ_j = E_j D(1, ν) ε̇.
#
# The branch stress h_j is an internal variable, stored at the quadrature points. Its
# equation integrates exactly over a step [t_n, t_n + Δt]:
#
#     h_j^{n+1} = e^{−Δt/τ_j} h_j^n + E_j D(1, ν) ∫ e^{−(t_{n+1} − s)/τ_j} ε̇(s) ds.
#
# If the strain varies linearly over the step, ε̇ = (ε^{n+1} − ε^n)/Δt, the integral is
# τ_j (1 − e^{−Δt/τ_j}) ε̇, and the update becomes the recursion of Kaliske & Rothert
# (thesis eq. 33/37)
#
#     h_j ← e^{−x_j} h_j + g_j E_j D(1, ν) (ε^{n+1} − ε^n),
#     x_j = Δt / τ_j,   g_j = (1 − e^{−x_j}) / x_j.
#
# g_j → 1 as x_j → 0 (a jump: the branch responds as its spring), and g_j E_j → η_j / Δt
# for x_j ≫ 1 (the branch acts as its dashpot). Inserting the recursion into σ^{n+1}
# gives the step's balance: an elastic problem with the modulus
# E_eff = E∞ + Σ_j g_j E_j and a known stress from the past,
#
#     ∫ ε(v) : D(E_eff, ν) ε(u^{n+1}) 2πr dx = ∫ t^{n+1} · v 2πr ds
#         − ∫ ε(v) : (Σ_j e^{−x_j} h_j^n − D(Σ_j g_j E_j, ν) ε(u^n)) 2πr dx,
#
# the axisymmetric weak form of `demo_sphere.py` with ε_θθ = u_r / r. Its matrix depends
# on Δt only, so a run with a fixed step factorizes once. (A parallel dashpot adds η∞/Δt
# to E_eff and uses a second-order backward difference for ε̇; see
# `dolfinx_cell/constitutive/history.py`.)
#
# ## Why the block is a 1D test
#
# A uniaxial stress σ_zz = σ0 f(t) is carried by the strain ε = ε_zz (−ν, 1, −ν, 0) in
# the order (rr, zz, θθ, rz), for which D(1, ν) ε = ε_zz (0, 1, 0, 0): every part's
# stress is uniaxial too, and h_j = (0, h_j, 0, 0). The scheme then reduces to scalars:
# σ0 f^{n+1} = E∞ ε^{n+1} + Σ_j [e^{−x_j} h_j^n + g_j E_j (ε^{n+1} − ε^n)]. This strain is
# uniform, a linear displacement, so linear elements represent it exactly: the finite
# elements must reproduce the scalar recursion to round-off, at every quadrature point.

# +
import math

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from dolfinx_cell.constitutive.kinematics import elastic_stress
from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.discrete.factory import make_simulation
from dolfinx_cell.io import save_figure, write_csv
from dolfinx_cell.scenes.block import MODELS, BlockParams, block_scene, load_history, run_block

quiet()
comm = MPI.COMM_WORLD
out = out_dir("demo_block", comm)
t_end = 20.0 if quick() else 60.0
dts = (1.0, 0.5) if quick() else (1.0, 0.5, 0.25, 0.125)


def factors(x: float) -> tuple[float, float]:
    """Decay e^{−x} and weight g = (1 − e^{−x})/x of one branch over a step (g = 1 at x = 0)."""
    return math.exp(-x), (-math.expm1(-x) / x if x > 0.0 else 1.0)


def sls_recursion(p: BlockParams, instants: list) -> tuple[np.ndarray, np.ndarray]:
    """ε_zz and h_zz of the scalar SLS scheme at ``instants`` [(t, after_jump), ...].

    The first instant is the state at rest; at a load jump the instant before it carries
    the load's left value and the one after it (a zero-length step) its right value.
    """
    E0, E1, tau = p.E0, p.E1, p.eta1 / p.E1
    load = load_history(p)
    eps, h = [0.0], [0.0]
    for (t0, _), (t1, jump) in zip(instants[:-1], instants[1:]):
        decay, g = factors((t1 - t0) / tau)
        f = load(t1) if jump or t1 not in load.jumps else load.left(t1)
        e = (p.sigma0 * f - decay * h[-1] + g * E1 * eps[-1]) / (E0 + g * E1)
        h.append(decay * h[-1] + g * E1 * (e - eps[-1]))
        eps.append(e)
    return np.array(eps), np.array(h)
# -

# ## Stepping by hand and reading the internal variable
#
# `make_simulation(block_scene(p))` builds the simulation of Table 3.1's SLS (E∞ = µ0,
# one branch E_1 = µ1, τ_1 = η1/µ1 = 10) without running it. The time grid lists the
# instants: the state at rest at t = 0, the zero-length step of the load jump at t = 0,
# then steps of Δt. Before each `sim.step` we keep a copy of u^n; after it,
# `sim.internal("h_0")` holds h^{n+1} at every quadrature point (ghost cells included).
# The UFL expression D(1, ν)(ε(u^{n+1}) − ε(u^n)), evaluated at the same quadrature points,
# gives the hand-made update e^{−x} h^n + g E_1 D(1, ν)(ε^{n+1} − ε^n).
#
# Checks after each step (maxima over all points, reduced over ranks):
#
# * the package's h against the hand-made update, 1e-12 relative to max |h|: both are the
#   same few floating-point operations on the same values, in another order;
# * the strain at the top corner and h against the scalar recursion, 1e-10 relative: the
#   finite-element solution is exact up to the round-off of LU on a small system, and the
#   rr, θθ, rz components of h must vanish to the same accuracy.

# +
p = BlockParams(dt=0.5, t_end=t_end)
sim = make_simulation(block_scene(p), comm)
kin, E1, tau = sim.kin, p.E1, p.eta1 / p.E1
u_old = fem.Function(sim.V)
d_sigma = sim.rule.compile(
    kin.to_vector(elastic_stress(kin.strain(sim.u) - kin.strain(u_old), 1.0, p.nu)))
h_field = sim.internal("h_0")
instants = sim.scene.time.instants(sim.histories())[:6]
eps_1d, h_1d = sls_recursion(p, instants)
top = np.array([[p.width, p.height]])

say(f"{'t':>5} {'jump':>5} {'eps_zz FE':>13} {'eps_zz 1D':>13} {'h_zz 1D':>13} "
    f"{'update err':>10} {'1D err':>9}")
for i, (t, jump) in enumerate(instants[1:], start=1):
    u_old.x.array[:] = sim.u.x.array  # u^n, ghosts included
    h_before = h_field.values
    decay, g = factors((t - sim.t) / tau)
    sim.step(t, jump)
    h_after = h_field.values
    h_hand = decay * h_before + g * E1 * d_sigma()
    scale = comm.allreduce(float(np.max(np.abs(h_after), initial=0.0)), op=MPI.MAX)
    upd = comm.allreduce(float(np.max(np.abs(h_after - h_hand), initial=0.0)), op=MPI.MAX)
    expect = np.zeros(4)
    expect[1] = h_1d[i]
    dev_h = comm.allreduce(float(np.max(np.abs(h_after - expect), initial=0.0)), op=MPI.MAX)
    ezz = float(sim.point_values(top)[0, 1] / p.height)
    dev = max(abs(ezz - eps_1d[i]) / abs(eps_1d[i]), dev_h / abs(h_1d[i]))
    if not (upd <= 1e-12 * scale and dev <= 1e-10):  # also false for NaN
        raise RuntimeError(f"t={t}: h update off by {upd:.2e} (max |h| {scale:.2e}), "
                           f"FE against the scalar recursion off by {dev:.2e} relative")
    say(f"{t:5.2f} {str(jump):>5} {ezz:13.10f} {eps_1d[i]:13.10f} {h_1d[i]:13.10f} "
        f"{upd / scale:10.1e} {dev:9.1e}")
# -

# ## Table 3.1: the SLS at Δt = 0.5, with the thesis's load step and with an ideal jump
#
# `run_block` runs the whole grid and compares the top corner's strain with the closed
# form (`max_rel_error`). The scalar recursion over the recorded instants must give the
# same strains to round-off (1e-10 relative to the peak), so `max_rel_error` is the time
# error of the scheme itself. It is of order 1e-5, nowhere near the thesis's 9.5e-2.

# +
for l_step in (1, 0):
    pl = BlockParams(dt=0.5, t_end=t_end, l_step=l_step)
    r = run_block(pl, comm=comm)
    eps_1d, _ = sls_recursion(pl, list(zip(r["t"], r["after_jump"])))
    dev = float(np.max(np.abs(np.array(r["strain_zz"]) - eps_1d)) / np.max(np.abs(eps_1d)))
    if not (dev <= 1e-10 and r["max_rel_error"] <= 1e-3):
        raise RuntimeError(f"L_step = {l_step}: FE against the recursion {dev:.2e}, "
                           f"against the closed form {r['max_rel_error']:.2e}")
    say(f"SLS, L_step = {l_step}: max relative error {r['max_rel_error']:.2e} (thesis: 9.5e-02)")
# -

# ## Every model, creep and recovery, as Δt halves
#
# The exponential recursion is exact for a strain linear over each step and the dashpot
# rate is second order, so the error against the closed form falls as Δt²: each halving
# must divide it by about 4. The check asks for an observed order of at least 1.5 and
# finite errors.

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
    if not (np.all(np.isfinite(errs)) and np.all(orders >= 1.5)):
        raise RuntimeError(f"{model}: errors {errs} do not fall as Δt² (orders {orders})")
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

# ## Ask for an accuracy instead of a step
#
# Leave `dt` out and the block steps adaptively at the tolerance `rtol` (default 1e-3):
# each move t → t + 2h is solved as two steps of h and, from the same state, as one
# step of 2h; their difference estimates the error of the kept pair, and a PI
# controller chooses the next h from the ladder dt·2^{k/2} (see
# `dolfinx_cell/discrete/stepping.py`). The steps are short right after each load jump, where
# the dashpot's retardation is resolved, and long where the response is smooth. The
# check: the global error against the closed form stays within 3 rtol.

# +
for rtol in (1e-3,) if quick() else (1e-2, 1e-3, 1e-4, 1e-5):
    for model in MODELS:
        r = run_block(BlockParams(model=model, rtol=rtol, t_end=t_end, t_off=t_end / 2),
                      comm=comm)
        ts = r["time_stepping"]
        if not r["max_rel_error"] <= 3 * rtol:
            raise RuntimeError(f"{model}: error {r['max_rel_error']:.2e} above 3 rtol={rtol}")
        say(f"rtol={rtol:.0e} {model:8s} error {r['max_rel_error']:.2e}  {ts['steps']:4d} "
            f"steps, Δt in [{ts['dt_smallest']:.2g}, {ts['dt_largest']:.2g}], "
            f"{r['counters']['factorizations']} factorizations")
# -
