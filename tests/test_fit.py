"""Parameter fits (dolfinx_cell.fitting): data checks, recovery, coverage, identifiability,
the Taylor test of the sensitivities, the command line and batches."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_cell.cli import main
from dolfinx_cell.fitting import Data, DataError, fit, read_csv
from dolfinx_cell.fitting.batch import fit_batch
from dolfinx_cell.fitting.model import ForwardModel, free_parameters
from dolfinx_cell.scene import TimeGrid
from dolfinx_cell.scenes import block

ROOT = Path(__file__).resolve().parents[1]
COMM = MPI.COMM_WORLD


def synthetic(p: block.BlockParams, dt: float = 1.0, every: int = 1) -> tuple[Data, TimeGrid]:
    """The block's axial strain at the distinct instants t > 0 of a uniform grid, and that
    grid frozen (so that the fit's discrete model is the one that made the data)."""
    grid = TimeGrid(p.t_end, dt)
    rec = block.simulate(p, grid)
    last = {float(r["t"]): float(r["strain_zz"]) for r in rec.rows}
    t = np.array(sorted(last))[1::every]
    return (Data(t, np.array([last[x] for x in t]), None, "strain_zz"),
            TimeGrid.frozen(np.r_[0.0, t], p.t_end))


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ---------------------------------------------------------------- data in
BAD = [
    ("strain_zz\n1\n", "no column 't'"),
    ("t,sigma\n1,0.1\n", "one observable column"),
    ("t,strain_zz\n1,0.1\n1,0.2\n", "line 3, column 't'"),
    ("t,strain_zz\n1,0.1\n2,nan\n", "line 3, column 'strain_zz'"),
    ("t,strain_zz\n1,0.1\n2,abc\n", "not a number"),
    ("t,strain_zz,sigma\n1,0.1,0\n", "column 'sigma'"),
    ("# only a comment\n", "no header"),
    ("t,strain_zz\n", "no data rows"),
    ("t,force\n1,2\n", "not an observable"),
]


@pytest.mark.parametrize("text,needle", BAD, ids=[b for _, b in BAD])
def test_bad_files_are_refused_in_one_line(tmp_path, text, needle):
    with pytest.raises(DataError, match=needle) as err:
        read_csv(write(tmp_path / "d.csv", text), None, block.OBSERVABLES)
    assert "\n" not in str(err.value) and "d.csv" in str(err.value)


def test_units_and_checks_against_the_scene(tmp_path):
    d = read_csv(write(tmp_path / "d.csv", "# units: t=s, strain_zz=1\nt,strain_zz\n"
                                            "1,0.1\n70,0.2\n"), None, block.OBSERVABLES)
    assert d.units == {"t": "s", "strain_zz": "1"} and d.sigma is None
    with pytest.raises(DataError, match="beyond the scene's end"):
        d.check(60.0, 1)
    d.check(100.0, 2)  # as many points as parameters: a calibration, no uncertainty
    with pytest.raises(DataError, match="cannot determine 3"):
        d.check(100.0, 3)


@pytest.mark.parametrize("free,bounds,needle", [
    (["nope"], None, "not a parameter"), (["degree"], None, "not a real number"),
    (["E", "E"], None, "twice"), (["E"], {"eta": (1.0, 2.0)}, "not free"),
    (["E"], {"E": (1.0, 2.0)}, "outside its bounds"), (["E"], {"E": (2.0, 1.0)}, "lower"),
])
def test_bad_free_parameters(free, bounds, needle):
    with pytest.raises(ValueError, match=needle):
        free_parameters(block.BlockParams(model="kv"), free, bounds)


# ---------------------------------------------------------------- recovery
CASES = {
    "sls": (dict(E0=0.1, E1=0.2, eta1=2.0), ("E0", "E1", "eta1")),
    "kv": (dict(E=0.1, eta=2.0), ("E", "eta")),
    "3pf": (dict(k=0.1, eta1=2.0, eta2=2.0), ("k", "eta1", "eta2")),
}


@pytest.mark.parametrize("model", list(CASES))
def test_recovery_without_noise(model):
    """Data from known parameters; started a factor 3 away (up and down in turn), the fit
    recovers them to 1e-6 relative."""
    values, free = CASES[model]
    true = block.BlockParams(model=model, t_off=30.0, **values)
    data, grid = synthetic(true)
    start = dataclasses.replace(true, **{n: getattr(true, n) * (3.0 if i % 2 == 0 else 1 / 3)
                                         for i, n in enumerate(free)})
    r = fit(block, start, data, free, grid=grid)
    assert r.success
    for n in free:
        assert abs(r.estimates[n] / getattr(true, n) - 1) < 1e-6, (n, r.estimates)
    assert r.sensitivity_method == {n: "tangent" for n in free}
    assert r.tangent_solves > 0


def test_coverage_with_noise():
    """1 % Gaussian noise, 20 seeds: the true value lies inside the 95 % interval in at
    least 15 of 20 fits for each parameter. For a true 95 % coverage the count is
    Binomial(20, 0.95); P(count ≤ 14) = 0.0026, so the test fails by chance only that
    rarely."""
    from scipy.stats import binom

    assert binom.cdf(14, 20, 0.95) < 0.003
    true = block.BlockParams(model="kv", t_off=30.0)
    clean, grid = synthetic(true, dt=2.0)
    inside = {"E": 0, "eta": 0}
    for seed in range(20):
        rng = np.random.default_rng(seed)
        sigma = 0.01 * np.abs(clean.y)
        noisy = dataclasses.replace(clean, y=clean.y + sigma * rng.standard_normal(len(clean)),
                                    sigma=sigma)
        r = fit(block, true, noisy, ["E", "eta"], grid=grid)
        for n in inside:
            lo, hi = r.ci95[n]
            inside[n] += lo <= getattr(true, n) <= hi
    assert all(v >= 15 for v in inside.values()), inside


def test_unidentifiable_pair_is_flagged():
    """E0 (µ∞) and E1 (µ1) of an SLS from a creep curve that ends at 1/60 of its creep
    time: only E0 + E1 is seen, and the correlation flag fires."""
    true = block.BlockParams(model="sls", t_end=0.5)
    data, grid = synthetic(true, dt=0.05)
    rng = np.random.default_rng(0)
    sigma = 0.01 * np.abs(data.y)
    noisy = dataclasses.replace(data, y=data.y + sigma * rng.standard_normal(len(data)),
                                sigma=sigma)
    r = fit(block, true, noisy, ["E0", "E1"], grid=grid)
    assert any("E0 and E1 are correlated" in f for f in r.flags), r.flags
    assert abs(r.correlation[0][1]) > 0.99


# ---------------------------------------------------------------- sensitivities
def taylor_remainders(comm: MPI.Comm, model_name: str = "3pf", **extra: Any) -> list[float]:
    """|Φ(x + h d) − Φ(x) − h ∇Φ·d| for h = 0.04 / 2^k, Φ = ½‖r‖² of a block fit, with
    the tangent-linear gradient ∇Φ = Jᵀr (``extra``: more block parameters)."""
    from dolfinx_cell.fitting.estimate import jacobian

    values, names = CASES[model_name]
    true = block.BlockParams(model=model_name, t_off=30.0, t_end=60.0, **values, **extra)
    data, grid = synthetic(true, dt=2.0)
    free = free_parameters(true, list(names))
    model = ForwardModel(block, true, data, free, grid, comm)
    x = model.start() + 0.3 * np.cos(np.arange(len(free)))  # away from the optimum
    d = np.linspace(1.0, 0.4, len(free))

    def phi(z):
        r = model(z) - data.y
        return 0.5 * float(r @ r)

    tangent = list(range(len(free)))
    J, y = jacobian(model, x, np.ones(len(data)), tangent)
    assert tangent == list(range(len(free))) and y is not None  # the tangent was used
    grad = J.T @ (y - data.y)
    return [abs(phi(x + h * d) - phi(x) - h * grad @ d) for h in 0.04 / 2.0 ** np.arange(4)]


@pytest.mark.parametrize("model_name", list(CASES))
def test_tangent_matches_central_differences(model_name):
    """Tangent-linear columns against central differences (step 1e-4 in ln p, truncation
    O(1e-8) relative): agreement to 1e-6 (measured 1e-9), and one tangent solve per
    parameter and step."""
    from dolfinx_cell.fitting.estimate import fd_jacobian

    values, names = CASES[model_name]
    true = block.BlockParams(model=model_name, t_off=30.0, **values)
    data, grid = synthetic(true, dt=2.0)
    free = free_parameters(true, list(names))
    model = ForwardModel(block, true, data, free, grid)
    x = model.start() + 0.1
    y, dY = model.with_tangent(x, list(range(len(free))))
    np.testing.assert_array_equal(y, model(x))
    fd = fd_jacobian(model, x, np.ones(len(data)))
    np.testing.assert_allclose(dY, fd, rtol=0, atol=1e-6 * np.max(np.abs(fd)))
    # one back-substitution per parameter and solved step: the 30 steps, and the two
    # zero-length jump steps of the SLS (a law with a dashpot skips them: it is rigid)
    solved = len(grid.times) - 1 + (2 if model_name == "sls" else 0)
    assert model.tangent_solves == len(free) * solved


def test_tangent_of_profiles_and_remodeling():
    """The stretcher's profiled 3pF (cortex k, η1, η2 and the profile's steepness α), with
    the remodeling of Table 4.3 (η1 ramps in time): tangent against central differences."""
    from dolfinx_cell.fitting.estimate import fd_jacobian
    from dolfinx_cell.scenes import stretcher

    p = stretcher.StretcherParams(h=0.5, degree=1, t_load=1.5, t_end=3.0, dt=0.1,
                                  k_cortex=150.0, eta1_cortex=150.0, eta2_cortex=7.5)
    rec = stretcher.simulate(p, TimeGrid(p.t_end, p.dt))
    last = {float(r["t"]): float(r["strain_axis"]) for r in rec.rows}
    t = np.array(sorted(last))[1:]
    data = Data(t, np.array([last[x] for x in t]), None, "strain_axis")
    free = free_parameters(p, ["k_cortex", "eta1_cortex", "eta2_cortex", "alpha"])
    model = ForwardModel(stretcher, p, data, free, TimeGrid.frozen(np.r_[0.0, t], p.t_end))
    x = model.start() + 0.1
    _, dY = model.with_tangent(x, list(range(len(free))))
    fd = fd_jacobian(model, x, np.ones(len(data)))
    for j in range(len(free)):  # each column to 1e-6 of its size (measured 1e-10 … 4e-9)
        np.testing.assert_allclose(dY[:, j], fd[:, j], rtol=0,
                                   atol=1e-6 * np.max(np.abs(fd[:, j])))


def test_geometry_and_load_parameters_use_differences():
    true = block.BlockParams(model="kv", t_off=30.0)
    data, grid = synthetic(true, dt=2.0)
    r = fit(block, dataclasses.replace(true, eta=3.0, sigma0=0.012), data,
            ["eta", "sigma0"], grid=grid)
    assert r.sensitivity_method == {"eta": "tangent", "sigma0": "fd"}
    assert abs(r.estimates["sigma0"] / true.sigma0 - 1) < 1e-6


def test_taylor_remainder_falls_as_h_squared():
    rem = taylor_remainders(COMM)
    slopes = np.log2(np.array(rem[:-1]) / np.array(rem[1:]))
    assert np.all(slopes > 1.8) and np.all(slopes < 2.2), slopes


def test_taylor_under_two_ranks():
    code = ("import json; from mpi4py import MPI; from tests.test_fit import taylor_remainders;"
            "r = taylor_remainders(MPI.COMM_WORLD);"
            "MPI.COMM_WORLD.rank == 0 and print(json.dumps(r))")
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    out = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-c", code], cwd=ROOT,
                         env=env, capture_output=True, text=True, timeout=600, check=True)
    rem2 = json.loads(out.stdout.strip().splitlines()[-1])
    slopes = np.log2(np.array(rem2[:-1]) / np.array(rem2[1:]))
    assert np.all(slopes > 1.8) and np.all(slopes < 2.2), slopes
    np.testing.assert_allclose(rem2, taylor_remainders(COMM), rtol=1e-6)


# ---------------------------------------------------------------- command line, batches
def _csv(path: Path, data: Data, noise: float = 0.0, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    y = data.y * (1 + noise * rng.standard_normal(len(data)))
    lines = ["# synthetic", "t,strain_zz"] + [f"{float(a)!r},{float(b)!r}"
                                              for a, b in zip(data.t, y)]
    return write(path, "\n".join(lines) + "\n")


def test_cli_fit_json_and_files(tmp_path, capsys):
    true = block.BlockParams(model="kv", t_off=30.0, dt=2.0)
    data, _ = synthetic(true, dt=2.0)
    f = _csv(tmp_path / "cell.csv", data, noise=0.01)
    out = tmp_path / "out"
    status = main(["fit", "block", "--model", "kv", "--t-off", "30", "--dt", "2", "--E", "0.3",
                   "--data", str(f), "--free", "E,eta", "--bounds", "E=0.001:10", "--json",
                   "--out", str(out)])
    assert status == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("estimates", "ci95", "correlation", "free", "cost", "iterations",
                "forward_runs", "sensitivity_method", "seconds"):
        assert key in res
    assert res["free"] == ["E", "eta"] and abs(res["estimates"]["E"] / 0.1 - 1) < 0.05
    assert {p.name for p in out.iterdir()} == {"fit.json", "fit.csv", "fit.png"}


@pytest.mark.parametrize("argv,needle", [
    (["fit", "sphere", "--free", "G", "--data", "x.csv"], "cannot be fitted"),
    (["fit", "block", "--free", "nope", "--data", "DATA"], "not a parameter"),
    (["fit", "block", "--free", "E0", "--bounds", "E0=1", "--data", "DATA"], "NAME=LO:HI"),
    (["fit", "block", "--free", "E0"], "exactly one of --data"),
    (["fit", "block", "--data", "DATA"], "--free"),
    (["fit", "block", "--free", "E0", "--data", "missing.csv"], "cannot read"),
])
def test_cli_fit_refusals_are_one_line(tmp_path, capsys, argv, needle):
    f = write(tmp_path / "d.csv", "t,strain_zz\n1,0.1\n2,0.2\n3,0.25\n4,0.3\n")
    argv = [str(f) if a == "DATA" else str(tmp_path / a) if a == "missing.csv" else a
            for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_batch_records_failures_and_goes_on(tmp_path):
    true = block.BlockParams(model="kv", t_off=30.0, dt=2.0)
    data, _ = synthetic(true, dt=2.0)
    for i in range(2):
        _csv(tmp_path / f"cell{i}.csv", data, noise=0.01, seed=i)
    write(tmp_path / "broken.csv", "t,strain_zz\n1,0.1\n0.5,0.2\n")
    rows = fit_batch(block, true, tmp_path, ["E", "eta"], comm=COMM)
    assert [r["file"] for r in rows] == ["broken.csv", "cell0.csv", "cell1.csv"]
    assert rows[0]["status"] == "failed" and "does not increase" in rows[0]["reason"]
    assert all(r["status"] == "ok" and r["result"]["success"] for r in rows[1:])


def test_stretcher_recovery_without_noise():
    """The stretcher's 3pF with the exponential profile (0.2 s set): the cortex's k, η1, η2
    recovered to 1e-6 from a factor 3 away (a coarse P1 mesh: the fit, not the mesh, is
    under test; the mesh is built once, as only the material changes)."""
    from dolfinx_cell.scenes import stretcher

    true = stretcher.StretcherParams(params="table42-0.2s", h=0.5, degree=1, t_load=1.5,
                                     t_end=3.0, dt=0.1, k_cortex=135.0, eta1_cortex=60.0,
                                     eta2_cortex=8.0)
    rec = stretcher.simulate(true, TimeGrid(true.t_end, true.dt))
    last = {float(r["t"]): float(r["strain_axis"]) for r in rec.rows}
    t = np.array(sorted(last))[1:]
    data = Data(t, np.array([last[x] for x in t]), None, "strain_axis")
    free = ["k_cortex", "eta1_cortex", "eta2_cortex"]
    start = dataclasses.replace(true, k_cortex=3 * 135.0, eta1_cortex=60.0 / 3,
                                eta2_cortex=3 * 8.0)
    r = fit(stretcher, start, data, free, grid=TimeGrid.frozen(np.r_[0.0, t], true.t_end))
    for n in free:
        assert abs(r.estimates[n] / getattr(true, n) - 1) < 1e-6, r.estimates


def test_cli_fit_on_two_ranks_matches_serial(tmp_path, capsys):
    """One curve under mpiexec -n 2: every forward run uses both ranks, and the estimates
    are the serial ones."""
    true = block.BlockParams(model="kv", t_off=30.0, dt=2.0)
    data, _ = synthetic(true, dt=2.0)
    f = _csv(tmp_path / "cell.csv", data, noise=0.01)
    argv = ["fit", "block", "--model", "kv", "--t-off", "30", "--dt", "2", "--E", "0.3",
            "--data", str(f), "--free", "E,eta", "--json"]
    assert main(argv) == 0
    serial = json.loads(capsys.readouterr().out)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    out = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-m", "dolfinx_cell", *argv],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
                         check=True)
    two = json.loads(out.stdout.strip().splitlines()[-1])
    for n in ("E", "eta"):
        assert abs(two["estimates"][n] / serial["estimates"][n] - 1) < 1e-8


# ---------------------------------------------------------------- several curves at once
def test_joint_fit_of_two_loadings_recovers_the_shared_parameters():
    """One KV cell under two load levels and durations: E and η fitted to both curves at
    once from a factor 3 away (each curve keeps its own load), to 1e-6 relative."""
    true = block.BlockParams(model="kv", t_off=30.0)
    other = dataclasses.replace(true, sigma0=0.02, t_off=16.0)
    (d1, g1), (d2, g2) = synthetic(true, dt=2.0), synthetic(other, dt=2.0)
    start = {"E": 0.3, "eta": 2.0 / 3}
    from dolfinx_cell.fitting import fit_curves

    r = fit_curves(block, [(dataclasses.replace(true, **start), d1),
                           (dataclasses.replace(other, **start), d2)],
                   ["E", "eta"], grids=[g1, g2])
    for name in ("E", "eta"):
        assert abs(r.estimates[name] / getattr(true, name) - 1) < 1e-6
    assert r.curve == [0] * len(d1) + [1] * len(d2)
    assert len(r.fitted) == len(d1) + len(d2) and r.sensitivity_method["E"] == "tangent"


def test_joint_fit_refuses_curves_that_start_apart():
    from dolfinx_cell.fitting import fit_curves

    true = block.BlockParams(model="kv", t_off=30.0)
    d, _ = synthetic(true, dt=6.0)
    with pytest.raises(ValueError, match="curve 2 starts E=0.2"):
        fit_curves(block, [(true, d), (dataclasses.replace(true, E=0.2), d)], ["E"])
    with pytest.raises(ValueError, match="at least one"):
        fit_curves(block, [], ["E"])


def test_tangent_of_the_remodeling_schedule():
    """The remodeled η1 values of eq. 85 (cortex and cytoplasm) enter only the material:
    tangent sensitivities, checked against central differences; τ1 and τ2 move the
    ramp's kinks in time and use differences."""
    from dolfinx_cell.fitting.estimate import fd_jacobian
    from dolfinx_cell.scenes import stretcher

    p = stretcher.StretcherParams(h=0.5, degree=1, t_load=1.0, t_end=2.0, dt=0.1,
                                  eta1_cortex_final=2000.0, eta1_cyto_final=6000.0, tau1=0.3)
    assert p.remodel == (2000.0, 6000.0, 0.3, 0.2)
    rec = stretcher.simulate(p, TimeGrid(p.t_end, p.dt))
    last = {float(r["t"]): float(r["strain_axis"]) for r in rec.rows}
    t = np.array(sorted(last))[1:]
    data = Data(t, np.array([last[x] for x in t]), None, "strain_axis")
    names = ["eta1_cortex_final", "eta1_cyto_final", "tau1"]
    free = free_parameters(p, names)
    model = ForwardModel(stretcher, p, data, free, TimeGrid.frozen(np.r_[0.0, t], p.t_end))
    assert model.tangent_candidates() == [0, 1]
    x = model.start() + 0.1
    _, dY = model.with_tangent(x, [0, 1])
    fd = fd_jacobian(model, x, np.ones(len(data)), [0, 1])
    for j in range(2):
        np.testing.assert_allclose(dY[:, j], fd[:, j], rtol=0,
                                   atol=1e-6 * np.max(np.abs(fd[:, j])))
    with pytest.raises(ValueError, match="does not remodel"):
        stretcher.StretcherParams(params="table42-2.5s", tau2=0.5)


@pytest.mark.parametrize("model_name", ["sls", "kv", "3pf"])
def test_tangent_at_finite_strain(model_name):
    """Finite strain (Newton in every step): the tangent of the nonlinear step — its
    Jacobian, the PK2 branch recursion's derivative S₁′(u)[δu], the objective dashpot —
    against central differences, at strains of order 0.25."""
    from dolfinx_cell.fitting.estimate import fd_jacobian

    values, names = CASES[model_name]
    true = block.BlockParams(model=model_name, t_off=30.0, sigma0=0.03,
                             kinematics="finite-strain", **values)
    data, grid = synthetic(true, dt=2.0)
    assert np.max(np.abs(data.y)) > 0.2  # a large strain
    free = free_parameters(true, list(names))
    model = ForwardModel(block, true, data, free, grid)
    assert model.tangent_candidates() == list(range(len(free)))
    x = model.start() + 0.1
    y, dY = model.with_tangent(x, list(range(len(free))))
    fd = fd_jacobian(model, x, np.ones(len(data)))
    # the tangent is exact to the Newton tolerance (1e-10 relative updates); the
    # differences to their O(h²) = 1e-8 truncation: agreement to 1e-6 of each column
    for j in range(len(free)):
        np.testing.assert_allclose(dY[:, j], fd[:, j], rtol=0,
                                   atol=1e-6 * np.max(np.abs(fd[:, j])))
    np.testing.assert_allclose(y, model(x), rtol=1e-9)


def test_taylor_at_finite_strain():
    """The Taylor remainder with the finite-strain tangent gradient falls as h² (3pF
    block creeping to 90 % strain)."""
    rem = taylor_remainders(COMM, "3pf", sigma0=0.03, kinematics="finite-strain")
    slopes = np.log2(np.array(rem[:-1]) / np.array(rem[1:]))
    assert np.all(slopes > 1.8) and np.all(slopes < 2.2), slopes
