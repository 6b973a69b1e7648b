"""Optical-stretcher scene: validation, exact homogeneous limits, unloading, MPI equality.

The analytic anchor is the correspondence principle. For a homogeneous body whose every
part shares one Poisson ratio (the package's materials do), the traction problem has the
elastic stress field σ_el(x)·f(t), and the strain is ε_el(x; E = 1) times the 1D creep
strain J∗df of the model. The discrete problem inherits this *exactly*: every step
matrix is E_eff times the unit-modulus matrix and every history term is a multiple of
the unit elastic strain, so the FE strains divided by the unit elastic FE strains equal
the 1D time scheme everywhere, to round-off. What remains is the 1D time error, which we
bound against the closed-form 3pF creep.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dolfinx_cell.analytic import fluid3_creep, sphere_solution
from dolfinx_cell.cli import parse_params
from dolfinx_cell.constitutive.materials import elastic
from dolfinx_cell.scenes.stretcher import (
    PARAMETER_SETS,
    StretcherParams,
    run_stretcher,
    stretcher_material,
)

ROOT = Path(__file__).resolve().parents[1]
# homogeneous (α = 0: the cortex values hold everywhere) 2.5 s set, small and fast
HOMOG = StretcherParams(alpha=0.0, params="table42-2.5s", n=4, h=0.3, t_load=1.0, t_end=2.0,
                        sigma0=1.0, radius=1.0)
K, ETA1, ETA2 = PARAMETER_SETS["table42-2.5s"]["cortex"]


@pytest.mark.parametrize("change, match", [
    ({"n": 3}, "n must be an even integer"),
    ({"n": -2}, "n must be an even integer"),
    ({"cortex": 0.0}, "cortex fraction must lie in"),
    ({"cortex": 1.0}, "cortex fraction must lie in"),
    ({"t_load": 0.0}, "t_load must be > 0"),
    ({"t_load": 7.0}, "t_end must be > t_load"),
    ({"dt": 0.0}, "dt must lie in"),
    ({"alpha": -1.0}, "alpha must be >= 0"),
    ({"profile": "cubic"}, "profile must be one of"),
    ({"params": "table99"}, "params must be one of"),
    ({"sigma0": -1.0}, "sigma0 must be > 0"),
    ({"nucleus": 0.8}, "nucleus must fit inside the cytoplasm"),
    ({"nucleus": 0.5, "cortex": 0.6}, "nucleus must fit inside the cytoplasm"),
    ({"nucleus": 0.3, "nucleus_material": (1.0, -1.0, 1.0)}, "nucleus_material"),
    ({"vm_time": 9.0}, "vm_time must lie in"),
])
def test_validation(change, match):
    with pytest.raises(ValueError, match=match):  # refused when built, before any mesh
        replace(StretcherParams(), **change)


def test_cli_validation_is_one_line():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "dolfinx_cell", "stretcher", "--n", "5"],
                         capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("dolfinx_cell: error:")]
    assert lines and "n must be an even integer" in lines[0]


def test_cli_arguments_roundtrip():
    p = parse_params("stretcher", ["--n", "24", "--cortex", "0.15", "--profile", "log",
                                   "--params", "table42-0.2s", "--nucleus", "0.4"])
    assert (p.n, p.cortex, p.profile, p.params, p.nucleus) == (24, 0.15, "log", "table42-0.2s",
                                                                0.4)


def test_remodeling_eta1_follows_eq85():
    """η1(ρ, t): each region's value ramps 150→3000 / 300→6000 between τ1 and τ1 + τ2."""
    p = StretcherParams(params="table43", alpha=2.5)
    eta1 = stretcher_material(p).extra["eta1"]
    assert eta1.time_dependent and not eta1.uniform
    a, b = eta1.a, eta1.b  # Scaled(cortex weight) + Scaled(cytoplasm weight)
    rho = np.array([0.0, 0.5, 0.8, 1.0])
    for t, (co, cy) in ((0.1, (150, 300)), (0.3, (1575, 3150)), (1.0, (3000, 6000))):
        val = a.base.evaluate(rho) * a.history(t) + b.base.evaluate(rho) * b.history(t)
        w = np.where(rho < p.rho_c, np.exp(-p.alpha * (p.rho_c - rho) / p.rho_c), 1.0)
        np.testing.assert_allclose(val, cy + (co - cy) * w, rtol=1e-12)


@pytest.fixture(scope="module")
def unit_elastic():
    """The same mesh and load with an elastic E = 1 material (the correspondence unit)."""
    return run_stretcher(replace(HOMOG, dt=1.0), material=elastic(1.0, HOMOG.nu))


def test_elastic_stretcher_matches_appendix1(unit_elastic):
    """An elastic material in the stretcher reproduces Lur'e (Appendix 1); error falls with h."""
    sol = sphere_solution(HOMOG.n, HOMOG.nu, sigma0=HOMOG.sigma0, E=1.0)
    errs = []
    for res in (unit_elastic,
                run_stretcher(replace(HOMOG, dt=1.0, h=0.075), material=elastic(1.0, HOMOG.nu))):
        i = int(np.argmax(res["strain_axis"]))
        errs.append(max(abs(res["strain_axis"][i] / sol.strain_axis - 1),
                        abs(res["strain_perp"][i] / sol.strain_equator - 1)))
    # P2 at ν = 0.49 is pre-asymptotic on these meshes (mild volumetric locking), so
    # only a clear decrease over a factor-4 refinement is asserted, not the order h^2
    assert errs[1] < errs[0] / 2.0
    assert errs[1] < 1e-3


@pytest.fixture(scope="module")
def homogeneous_runs():
    return {dt: run_stretcher(replace(HOMOG, dt=dt)) for dt in (0.1, 0.05)}


def test_homogeneous_3pf_is_elastic_sphere_times_creep(unit_elastic, homogeneous_runs,
                                                      roundoff_tol):
    """α = 0: strains = unit elastic strains × the 1D 3pF scheme, exactly in space."""
    i = int(np.argmax(unit_elastic["strain_axis"]))
    ea, ep = unit_elastic["strain_axis"][i], unit_elastic["strain_perp"][i]
    errs = {}
    for dt, res in homogeneous_runs.items():
        ts = np.asarray(res["times"])
        a = np.asarray(res["strain_axis"]) / ea
        b = np.asarray(res["strain_perp"]) / ep
        # the same 1D function along and across the axis: exact discrete correspondence,
        # up to the round-off of each solve, κ ≤ 3e4 (2.3e4 measured on this P2 mesh at
        # ν = 0.49), carried on by the BDF2 rates with a factor of at most 1.5
        # (tests/README.md)
        tol = roundoff_tol(len(ts), 1.5 * 3e4, np.max(np.abs(a)))
        assert np.max(np.abs(a - b)) <= tol
        J = fluid3_creep(ts, 1.0, K, ETA1, ETA2, t_off=HOMOG.t_load)
        errs[dt] = np.max(np.abs(a - J)) / np.max(J)
        # residual strain of the series dashpot: σ t_load / η1 (per unit elastic strain)
        res_exact = HOMOG.t_load / ETA1
        assert abs(res["residual_strain_axis"] / ea - res_exact) < 1e-3 * res_exact
    # the time scheme converges: halving Δt cuts the worst error by a clear factor
    assert errs[0.05] < 0.8 * errs[0.1]


def test_spring_von_mises_is_elastic_times_kv_creep(unit_elastic, homogeneous_runs):
    """The 3pF spring stress is s = k ε_KV = σ_el (1 − e^{−k t/η2}) under a step load."""
    expected = 1.0 - np.exp(-K * HOMOG.t_load / ETA2)
    for res in homogeneous_runs.values():
        assert abs(res["vm_max"] / unit_elastic["vm_max"] - expected) < 1e-3
        # the ratio is uniform in space, so the maximum sits at the same quadrature point
        assert res["vm_max_rho"] == pytest.approx(unit_elastic["vm_max_rho"], abs=1e-12)
        assert res["vm_max_theta"] == pytest.approx(unit_elastic["vm_max_theta"], abs=1e-12)


def test_profiled_3pf_keeps_residual_strain_and_outputs(tmp_path):
    """A heterogeneous 3pF leaves a positive residual strain; the files are written."""
    p = StretcherParams(params="table42-0.2s", t_load=0.2, t_end=1.0, dt=0.1, h=0.3,
                        nucleus=0.4)
    res = run_stretcher(p, tmp_path)
    assert res["peak_strain_axis"] > 0 and res["residual_strain_axis"] > 0
    assert res["residual_strain_axis"] < res["peak_strain_axis"]
    assert 0 <= res["vm_max_rho"] <= 1 + 1e-12 and 0 <= res["vm_max_theta"] <= np.pi / 2 + 1e-12
    for name in ("stretcher.json", "stretcher.csv", "stretcher.png", "stretcher.xdmf",
                 "stretcher.h5"):
        assert (tmp_path / name).stat().st_size > 0
    saved = json.loads((tmp_path / "stretcher.json").read_text())
    assert saved["peak_strain_axis"] == res["peak_strain_axis"]
    rows = (tmp_path / "stretcher.csv").read_text().splitlines()
    assert len(rows) == len(res["times"]) + 1


_MPI_SCRIPT = """
import json
from mpi4py import MPI
from dolfinx_cell.scenes.stretcher import StretcherParams, run_stretcher
p = StretcherParams(n=24, cortex=0.2, params="table43", t_load=0.5, t_end=1.0, dt=0.1, h=0.3)
res = run_stretcher(p, comm=MPI.COMM_WORLD)
keys = ("peak_strain_axis", "residual_strain_axis", "vm_max", "vm_max_rho", "vm_max_theta",
        "strain_axis", "strain_perp")
mine = {k: res[k] for k in keys}
everyone = MPI.COMM_WORLD.allgather(mine)
assert all(e == mine for e in everyone), "ranks disagree"
if MPI.COMM_WORLD.rank == 0:
    print("RESULT" + json.dumps(mine))
"""


def _run_script(n_ranks: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMPI_ALLOW_RUN_AS_ROOT": "1",
           "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1", "OMPI_MCA_rmaps_base_oversubscribe": "1"}
    cmd = [sys.executable, "-c", _MPI_SCRIPT]
    if n_ranks > 1:
        cmd = ["mpiexec", "-n", str(n_ranks)] + cmd
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("RESULT")][-1]
    return json.loads(line[len("RESULT"):])


@pytest.mark.mpi
def test_mpi_two_ranks_equal_serial():
    """Same mesh, same answer: serial and two ranks agree to 1e-8; every rank has the same."""
    serial, par = _run_script(1), _run_script(2)
    for k in ("peak_strain_axis", "residual_strain_axis", "vm_max"):
        assert abs(par[k] - serial[k]) <= 1e-8 * abs(serial[k]), k
    for k in ("vm_max_rho", "vm_max_theta"):
        assert abs(par[k] - serial[k]) <= 1e-8, k
    for k in ("strain_axis", "strain_perp"):
        np.testing.assert_allclose(par[k], serial[k], rtol=1e-8, atol=1e-14)
