"""Block benchmark (thesis sect. 3.2.5): the FE block against the closed-form 1D creep.

The uniaxial stress state is exact in P1, so every error measured here is temporal.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dolfinx_cell.cli import parse_params
from dolfinx_cell.scenes.block import BlockParams, run, run_block

ROOT = Path(__file__).resolve().parents[1]
TAU_C = 2.0 * (0.1 + 0.2) / (0.1 * 0.2)  # SLS creep time of Table 3.1: 30


def err(**kw) -> float:
    return run_block(BlockParams(**kw))["max_rel_error"]


def order(e_coarse: float, e_fine: float) -> float:
    return float(np.log2(e_coarse / e_fine))


def test_sls_table_3_1_far_below_thesis_and_second_order():
    e = [err(dt=dt) for dt in (1.0, 0.5, 0.25)]
    # second order: e ≈ K (Δt/τc)²; the measured K is 0.045, bounded here by 0.25
    assert e[1] <= 0.25 * (0.5 / TAU_C) ** 2 < 1e-3 * 0.095
    p1, p2 = order(e[0], e[1]), order(e[1], e[2])
    assert 1.8 < p1 < 2.2 and 1.8 < p2 < 2.2
    # the thesis's own load step (L_step = 1) with no area correction
    assert err(dt=0.5, l_step=1) <= 0.5 * (0.5 / TAU_C) ** 2


@pytest.mark.parametrize("model", ["kv", "3pf", "prony", "burgers"])
def test_creep_and_recovery_second_order(model):
    e = [err(model=model, dt=dt, t_off=30.0) for dt in (0.5, 0.25)]
    assert e[0] < 1e-3
    assert 1.8 < order(e[0], e[1]) < 2.2


def test_sls_recovery_second_order():
    e = [err(dt=dt, t_off=30.0) for dt in (0.5, 0.25)]
    assert e[0] < 1e-4 and 1.8 < order(*e) < 2.2


def test_uniaxial_state_exact_in_space(roundoff_tol):
    """ε_rr = −ν ε_zz for a law whose parts share ν: round-off only."""
    r = run_block(BlockParams(model="3pf", t_off=30.0))
    # Round-off (tests/README.md): each solve misses the uniaxial state by at most κ ε |u|,
    # with κ ≤ 1e3 (768 measured on the h = 0.5 mesh at ν = 0.49, free dofs). The BDF2
    # dashpot rates carry the miss on with a factor of at most 1.5.
    assert r["lateral_ratio_error"] <= roundoff_tol(len(r["t"]) - 1, 1.5e3)


def test_residual_strain_of_the_fluid():
    """After unloading, the 3pF keeps σ0 t_off/η1 once its Kelvin–Voigt part has recovered."""
    p = BlockParams(model="3pf", t_off=30.0, t_end=300.0, dt=1.0)
    r = run_block(p)
    residual = p.sigma0 * p.t_off / p.eta1
    kv_left = p.sigma0 * np.expm1(p.k * p.t_off / p.eta2) * np.exp(-p.k * p.t_end / p.eta2) / p.k
    assert kv_left < 1e-6 * residual
    assert abs(r["strain_zz"][-1] - residual) <= r["max_rel_error"] * max(map(abs, r["exact"]))
    assert abs(r["strain_zz"][-1] - residual) < 1e-3 * residual


def parse(*argv: str) -> BlockParams:
    return parse_params("block", argv)


def test_main_json():
    res = run(parse("--model", "kv", "--dt", "1", "--t-end", "10", "--t-off", "5"))
    text = json.dumps(res)
    assert "max_rel_error" in text and len(res["t"]) == len(res["exact"]) == len(res["strain_zz"])
    assert res["max_rel_error"] < 1e-2


@pytest.mark.parametrize("argv, needle", [
    (["--E0", "0"], "E0=0"), (["--E1", "-1"], "E1=-1"), (["--eta1", "0"], "eta1=0"),
    (["--model", "kv", "--E", "-2"], "E=-2"), (["--model", "kv", "--eta", "0"], "eta=0"),
    (["--model", "3pf", "--k", "0"], "k=0"), (["--nu", "0.5"], "nu=0.5"),
    (["--nu", "-1"], "nu=-1"), (["--dt", "0"], "dt=0"), (["--dt", "-1"], "dt=-1"),
    (["--dt", "0.5", "--t-end", "0.1"], "t_end"),
    (["--model", "prony", "--prony-terms", "1,-2"], "tau"),
    (["--t-off", "100"], "t_off=100"), (["--l-step", "-1"], "l_step=-1"),
])
def test_validation_one_line(argv, needle):
    with pytest.raises(ValueError, match=needle.replace("+", r"\+")):
        parse(*argv)  # refused before anything is built


def test_cli_and_mpi():
    """The CLI under mpiexec -n 2 gives the serial error (the local updates are parallel-safe)."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    argv = ["block", "--model", "3pf", "--dt", "1", "--t-end", "20", "--t-off", "10",
            "--h", "0.25", "--json"]
    serial = run_block(BlockParams(model="3pf", dt=1.0, t_end=20.0, t_off=10.0, h=0.25))
    bad = subprocess.run([sys.executable, "-m", "dolfinx_cell", "block", "--dt", "-1"],
                         env=env, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    out = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-m", "dolfinx_cell", *argv],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert abs(res["max_rel_error"] - serial["max_rel_error"]) < 1e-10
