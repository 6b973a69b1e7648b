"""Long adaptive runs keep their transient (issue 20, item 5).

A step-doubling estimate compares two solves; when both step over a transient they both
land on the relaxed state and agree, so a run of 1e12 starting at 1e-4 t_end = 1e8 had
every value right but no point on its 30 s creep. The first step of a scene's grid is
now at most ``TimeGrid.TRANSIENT_FRACTION`` of the response's shortest time scale (the
material's shortest relaxation or retardation time, the shortest rise of a history), and
the steps grow at most ×2 per pair from there. The time constants are checked against
their closed forms; every default grid keeps its first step (the published step counts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dolfinx_cell.constitutive.fields import Constant, RadialProfile, Scaled, ramp, step
from dolfinx_cell.constitutive.materials import (
    burgers,
    elastic,
    fluid3,
    kelvin_voigt,
    prony,
    sls,
    time_constants,
)
from dolfinx_cell.constitutive.series import operational_modulus
from dolfinx_cell.discrete.stepping import shortest_time_scale
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes import block, compression, pipette, stretcher
from dolfinx_cell.scenes.block import BlockParams

GLOBAL_FACTOR = 3.0  # the documented bound: global error ≤ 3 rtol (docs/time_stepping.md)


def test_a_long_run_resolves_its_creep():
    """``block --t-end 1e12`` (SLS: relaxation τ = 10, creep retardation 30, which is what
    a traction-loaded block creeps on): at least 5 instants in (0, 100] within 3 rtol of
    the closed-form creep there, and steps that grow at most geometrically (×2 per pair,
    ×1.25 more for a landing)."""
    p = BlockParams(t_end=1e12)
    r = block.run_block(p)
    t, e, ex = (np.asarray(r[k]) for k in ("t", "strain_zz", "exact"))
    early = (t > 0) & (t <= 100.0)
    assert np.count_nonzero(early) >= 5
    err = np.max(np.abs(e[early] - ex[early])) / np.max(np.abs(ex[early]))
    assert err <= GLOBAL_FACTOR * p.rtol
    assert r["max_rel_error"] <= GLOBAL_FACTOR * p.rtol
    ts = r["time_stepping"]
    assert ts["time_scale"] == pytest.approx(30.0, rel=1e-12)
    assert ts["dt"] == pytest.approx(TimeGrid.TRANSIENT_FRACTION * 30.0, rel=1e-12)
    h = np.diff(t)
    h = h[h > 0]
    assert np.all(h[1:] / h[:-1] <= 2.0 * 1.25 * (1 + 1e-9))
    assert t[-1] == p.t_end


def test_relaxation_and_retardation_times():
    """Closed forms: SLS τ = η1/E1 and τ (E0 + E1)/E0; KV η/E; 3pF η2/k and
    (η1 + η2)/k; Burgers its two relaxation times and η2/E2; a Prony series' retardation
    times are the zeros of Q(−1/τ)."""
    assert time_constants(sls(0.1, 0.2, 2.0, 0.3)) == pytest.approx((10.0, 30.0), rel=1e-12)
    assert time_constants(kelvin_voigt(0.1, 2.0, 0.3)) == pytest.approx((20.0,), rel=1e-12)
    assert time_constants(fluid3(135.0, 60.0, 8.0, 0.3)) == pytest.approx(
        (8.0 / 135.0, 68.0 / 135.0), rel=1e-12)
    law = burgers(0.1, 2.0, 0.1, 3.0, 0.3)
    taus = time_constants(law)
    assert len(taus) == 3 and min(abs(t - 30.0) for t in taus) <= 1e-10 * 30.0
    assert set(float(b.tau) for b in law.branches) <= set(taus)
    law = prony(0.1, [(0.2, 10.0), (0.1, 1.0)], 0.3)
    ret = [t for t in time_constants(law) if t not in (1.0, 10.0)]
    assert len(ret) == 2  # interlaced: 1 < τ_r1 < 10 < τ_r2
    assert 1.0 < ret[0] < 10.0 < ret[1]
    q = operational_modulus(law, -1.0 / np.array(ret))
    assert np.all(np.abs(q) <= 1e-12 * 0.4)  # round-off of moduli summing to 0.4
    assert time_constants(elastic(1.0, 0.3)) == ()


def test_time_constants_of_fields():
    """A law varying in space has no single set (None); a remodeling law is evaluated at
    the times given (here E halves over [0, 4]: τ = η/E doubles)."""
    prof = RadialProfile(2.0, 1.0, 0.8)
    assert time_constants(kelvin_voigt(prof, 2.0, 0.3)) is None
    E = Scaled(Constant(1.0), ramp(0.0, 4.0, 1.0, 0.5))
    assert time_constants(kelvin_voigt(E, 2.0, 0.3), (0.0, 4.0)) == pytest.approx((2.0, 4.0))


def test_shortest_time_scale_counts_rises_not_holds():
    law = elastic(1.0, 0.3)
    assert shortest_time_scale(law, [step(0.0, 5.0)], 10.0) is None  # jumps and a hold
    assert shortest_time_scale(law, [ramp(1.0, 1.5)], 10.0) == pytest.approx(0.5)
    assert shortest_time_scale(law, [ramp(20.0, 20.1)], 10.0) is None  # after t_end
    assert shortest_time_scale(sls(0.1, 0.2, 2.0, 0.3), [ramp(0.0, 50.0)], 100.0) == 10.0
    # a load-driven response creeps on the retardation times only: the SLS's 30, and a
    # Kelvin-Voigt dashpot emulated by a stiff branch (modulus big, tau = eta/big) creeps on
    # (E + big) tau / E, about eta/E = 20, not on its relaxation time 2e-10
    assert shortest_time_scale(sls(0.1, 0.2, 2.0, 0.3), [step(0.0, 50.0)], 100.0,
                               load_driven=True) == pytest.approx(30.0, rel=1e-12)
    stiff = prony(0.1, [(1e10, 2.0 / 1e10)], 0.3)
    assert shortest_time_scale(stiff, [step(0.0, 50.0)], 100.0,
                               load_driven=True) == pytest.approx(20.0, rel=1e-9)


def test_first_step_rules():
    grid = TimeGrid.make(1e12, None, 1e-3)
    assert grid.dt == TimeGrid.FIRST_STEP * 1e12
    assert grid.first_step(10.0) == TimeGrid.TRANSIENT_FRACTION * 10.0
    assert grid.first_step(None) == grid.dt and grid.first_step(1e20) == grid.dt
    assert grid.step_limit(0.5) == 0.5e-6  # room for rejections below a short first step
    assert grid.step_limit(grid.dt) == grid.smallest_step  # unchanged otherwise
    given = TimeGrid(60.0, 4.0, rtol=1e-4)  # an explicit first step is kept
    assert given.first_step(10.0) == 4.0
    floor = TimeGrid(1e12, 1e8, rtol=1e-3, dt_min=1.0, transient_fraction=0.05)
    assert floor.first_step(10.0) == TimeGrid.FIRST_STEP_FLOOR * 1.0


@pytest.mark.parametrize("kw, needle", [
    (dict(rtol=1e-3, transient_fraction=0.0), "transient_fraction"),
    (dict(rtol=1e-3, transient_fraction=2.0), "transient_fraction"),
    (dict(rtol=1e-3, transient_fraction=True), "transient_fraction"),
    (dict(transient_fraction=0.05), "needs rtol"),
])
def test_transient_fraction_refusals(kw, needle):
    with pytest.raises(ValueError, match=needle):
        TimeGrid(1.0, 0.1, **kw).validate()


def _histories(sc):
    walls = [h for ob in sc.obstacles for h in ob.histories()]
    fields = [h for v in sc.material.parameters().values()
              for h in (v.histories() if hasattr(v, "histories") else [])]
    return [ld.history for ld in sc.loads] + walls + fields


def _default_scenes() -> dict:
    out = {}
    for model in block.MODELS:
        for t_off in (None, 30.0):
            out[f"block-{model}-{t_off}"] = (block.block_scene,
                                             BlockParams(model=model, t_off=t_off))
        out[f"block-{model}-early"] = (block.block_scene, BlockParams(model=model, t_end=2.0))
    for ps in ("table42-0.2s", "table42-2.5s", "table43"):
        out[f"stretcher-{ps}"] = (stretcher.stretcher_scene,
                                  stretcher.StretcherParams(params=ps))
    sp = stretcher.StretcherParams(params="table42-0.2s")  # the benchmark's homogeneous cell
    out["stretcher-3pf"] = (lambda q: stretcher.stretcher_scene(
        q, material=fluid3(135.0, 60.0, 8.0, q.nu)), sp)
    for model in ("passive", "temporal"):
        out[f"pipette-{model}"] = (pipette.pipette_scene, pipette.PipetteParams(model=model))
    for model in ("elastic", "kv", "sls"):
        out[f"compression-{model}"] = (compression.compression_scene,
                                       compression.CompressionParams(model=model))
    return out


DEFAULTS = _default_scenes()


@pytest.mark.parametrize("name", list(DEFAULTS))
def test_default_grids_keep_their_first_step(name):
    """Every default scene (and each case of benchmarks/bench_adaptive.py) starts from
    FIRST_STEP·t_end as before: its response's time scale is longer than 20× that, so
    the step sequences behind docs/time_stepping.md and the README are unchanged."""
    make, params = DEFAULTS[name]
    sc = make(params)
    grid = sc.time
    tau = shortest_time_scale(sc.material, _histories(sc), grid.t_end,
                              load_driven=sc.contact is None)
    assert grid.transient_fraction == TimeGrid.TRANSIENT_FRACTION
    assert grid.first_step(tau) == grid.dt == TimeGrid.FIRST_STEP * grid.t_end
    assert grid.step_limit(grid.dt) == grid.smallest_step
    assert tau is None or math.isfinite(tau)
