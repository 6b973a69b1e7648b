"""The time grid: breakpoints, jump pairs and the graded steps after jumps.

Why grading: a Kelvin–Voigt body ε' = (σ − Eε)/η loaded from rest by a jump restarts
its dashpot rate with the backward difference (L-stable, see dolfinx_cell.constitutive.history).
The first step of length h = x τ (τ = η/E) then gives ε_1 = (σ/E) x/(1 + x) instead of
(σ/E)(1 − e^{−x}), an error, relative to σ/E, of

    e1(x) = (1 − e^{−x}) − x/(1 + x)   (≈ x²/2 for small x; 0.198 at x = 2).

The block is exact in space (P1, uniaxial stress), so the FE first step reproduces
e1 to round-off. Grading splits the first interval into N sub-steps growing by r,
the first of length h (r − 1)/(r^N − 1): its error is e1 at that smaller x.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dolfinx_cell.constitutive.fields import PiecewiseLinear, step
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes.block import BlockParams, run_block


def e1(x: float) -> float:
    """Error of the backward-Euler first step of a KV body from rest (relative to σ/E)."""
    return -math.expm1(-x) - x / (1.0 + x)


def test_default_grid_unchanged_by_zero_grading():
    hs = [step(0.0, 0.35), PiecewiseLinear.of((0.0, 0.2, 0.6), (0.0, 1.0, 1.0))]
    base = TimeGrid(1.0, 0.1).instants(hs)
    assert TimeGrid(1.0, 0.1, grade_after_jumps=0).instants(hs) == base
    assert TimeGrid(1.0, 0.1, grade_after_jumps=1).instants(hs) == base  # one sub-step


@pytest.mark.parametrize("n, r", [(4, 2.0), (3, 1.0), (5, 1.5)])
def test_graded_instants(n, r):
    dt, t_off = 0.1, 0.35
    hs = [step(0.0, t_off), PiecewiseLinear.of((0.0, 0.2, 0.6), (0.0, 1.0, 1.0))]
    grid = TimeGrid(1.0, dt, grade_after_jumps=n, grade_ratio=r)
    base = TimeGrid(1.0, dt).instants(hs)
    got = grid.instants(hs)
    t = np.array([ti for ti, _ in got])
    # monotone; equal times only for the jump pairs (t, False), (t, True)
    d = np.diff(t)
    assert np.all(d >= 0.0)
    pairs = [(got[i], got[i + 1]) for i in np.flatnonzero(d == 0.0)]
    assert [(a[0], a[1], b[1]) for a, b in pairs] == [(0.0, False, True), (t_off, False, True)]
    # every instant of the ungraded grid is kept exactly (breakpoints, grid points, pairs)
    assert set(base) <= set(got)
    assert len(got) == len(base) + 2 * (n - 1)
    for tj in (0.0, t_off):
        k = got.index((tj, True))
        nxt = min(ti for ti, _ in base if ti > tj)  # the next instant of the plain grid
        seg = np.array([tj] + [ti for ti, _ in got[k + 1:k + n + 1]])
        assert seg[-1] == nxt
        lengths = np.diff(seg)
        assert np.allclose(lengths[1:] / lengths[:-1], r, rtol=1e-9)  # geometric, smallest first
        total = nxt - tj
        first = total / n if r == 1.0 else total * (r - 1.0) / (r**n - 1.0)
        assert abs(lengths[0] - first) <= 1e-12 * total
        assert all(not aj for _, aj in got[k + 1:k + n + 1])


@pytest.mark.parametrize("field, value, needle", [
    ("grade_after_jumps", -1, "grade_after_jumps=-1"),
    ("grade_after_jumps", 1.5, "grade_after_jumps=1.5"),
    ("grade_ratio", 0.5, "grade_ratio=0.5"),
    ("grade_ratio", math.inf, "grade_ratio=inf"),
])
def test_grading_validation(field, value, needle):
    with pytest.raises(ValueError, match=needle):
        TimeGrid(1.0, 0.1, **{field: value}).validate()


@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_grading_cuts_kv_jump_error(dt):
    """KV creep and recovery, τ = η/E = 0.05 (the stretcher's η2/k), Δt ≥ τ."""
    n, r = 4, 2.0
    kw = dict(model="kv", E=1.0, eta=0.05, sigma0=0.01, dt=dt, t_end=2.0, t_off=1.0)
    tau = kw["eta"] / kw["E"]
    plain = run_block(BlockParams(**kw))
    graded = run_block(BlockParams(**kw, grade=n))
    # the peak strain is σ0/E (1 − e^{−t_off/τ}) = σ0/E to 1e-8; the first step is the
    # backward-Euler step exactly, so its error is e1(Δt/τ), the largest of the run at Δt = 0.1
    peak = max(map(abs, plain["exact"]))
    err_first = abs(plain["strain_zz"][2] - plain["exact"][2]) / peak
    assert plain["t"][2] == dt and err_first == pytest.approx(e1(dt / tau), rel=1e-8)
    assert plain["max_rel_error"] >= err_first
    # graded: the first sub-step has x1 = (Δt/τ)(r − 1)/(r^N − 1) and error e1(x1)
    x1 = dt / tau * (r - 1.0) / (r**n - 1.0)
    err_g1 = abs(graded["strain_zz"][2] - graded["exact"][2]) / peak
    assert graded["t"][2] == pytest.approx(x1 * tau, rel=1e-12)
    assert err_g1 == pytest.approx(e1(x1), rel=1e-6)
    # e1(x1) is more than 20x below e1(Δt/τ) here; the remaining (BDF2) steps keep the
    # whole run at least a factor 2 more accurate
    assert e1(x1) < e1(dt / tau) / 20
    assert graded["max_rel_error"] <= plain["max_rel_error"] / 2
    # cost: each jump's N sub-steps and the return to Δt are new matrices (2 per jump without)
    assert plain["counters"]["factorizations"] == 2 * 2
    assert graded["counters"]["factorizations"] == 2 * (n + 2)


def test_block_cli_grade_option():
    from dolfinx_cell.cli import parse_params
    from dolfinx_cell.scenes.block import run

    with pytest.raises(ValueError, match="grade=-1"):
        parse_params("block", ["--grade", "-1"])
    argv = ["--model", "kv", "--E", "1", "--eta", "0.05", "--dt", "0.1", "--t-end", "1"]
    plain = run(parse_params("block", argv))
    graded = run(parse_params("block", argv + ["--grade", "4"]))
    assert graded["params"]["grade"] == 4 and len(graded["t"]) == len(plain["t"]) + 3
    assert graded["max_rel_error"] <= plain["max_rel_error"] / 2


@pytest.mark.parametrize("t_end", [1.0, 6.0, 30.0, 60.0])
def test_uniform_grid_has_no_slivers(t_end):
    """n·(t_end/n) may miss t_end by an ulp: that is no step (a sliver Δt ~ 1e-15 would
    make a dashpot's step matrix η/Δt and a contact step ill-posed)."""
    for n in range(1, 300):
        ts = [t for t, _ in TimeGrid(t_end, t_end / n).instants([])]
        assert len(ts) == n + 1 and ts[-1] == t_end
        assert min(b - a for a, b in zip(ts[:-1], ts[1:])) > 0.5 * t_end / n
