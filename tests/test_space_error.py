"""Effectivity of the spatial error estimate: estimated over true error in [1/3, 3].

On every case with a closed form or a converged reference (:mod:`dolfinx_cell.space_error`):

- the sphere of Appendix 1 (Lur'e's solution), P1 and P2;
- the homogeneous stretcher. By the correspondence principle its discrete strain is the
  elastic FE strain times the discrete creep compliance J_Δt of the same steps, and the
  block, whose FE is exact in space, gives J_Δt. The true spatial error is therefore
  |ε_h(t_peak) − ε_Lur'e J_Δt(t_peak)|;
- the plates: a sphere pressed between rigid plates, at small approach and small strain
  (Hertz's regime), and at 30 % and finite strain. The reference is a run on a mesh four
  times finer than the estimated run: its own error, ~4^{−k} of the run's, moves the
  effectivity by at most 25 % at the contact force's rate k ≈ 1, well inside the band.

Where the discretization is exact (the block: a homogeneous uniaxial stress, linear in
x), the estimate is at round-off, as the true error is.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mpi4py import MPI

from dolfinx_cell import space_error
from dolfinx_cell.analytic import sphere_solution
from dolfinx_cell.scenes import block, compression, stretcher
from dolfinx_cell.scenes.contract import load
from dolfinx_cell.scenes.indentation import IndentationParams
from dolfinx_cell.scenes.sphere import SphereParams

COMM = MPI.COMM_WORLD
BAND = (1.0 / 3.0, 3.0)


def _estimate(name: str, params):
    offer = load(name)
    result = offer.run(params, None, COMM)
    return result, space_error.estimate(offer, params, result, COMM)


@pytest.mark.parametrize("degree, h, hs", [(1, 0.1, 0.05), (2, 0.25, 0.05), (3, 0.25, 0.05)])
def test_sphere_effectivity(degree, h, hs):
    p = SphereParams(degree=degree, h=h, h_surface=hs)
    result, est = _estimate("sphere", p)
    assert est.unavailable is None and "degree" in est.how
    for key, exact in (("strain_axis", result["analytic_axis"]),
                       ("strain_equator", result["analytic_equator"])):
        true = abs(result[key] - exact)
        eff = est.errors[key] / true
        assert BAND[0] <= eff <= BAND[1], (key, est.errors[key], true, eff)


def test_block_is_exact_in_space():
    """A homogeneous uniaxial creep: the FE space holds the solution, so both runs give
    the 1D scheme's strain and the estimate is round-off."""
    p = block.BlockParams(model="kv", t_off=30.0, dt=2.0)
    result, est = _estimate("block", p)
    peak = abs(result["peak_strain_zz"])
    eps = np.finfo(float).eps
    assert est.errors["peak_strain_zz"] <= 1e4 * eps * peak  # steps × condition × ε


def test_homogeneous_stretcher_effectivity():
    K, ETA1, ETA2 = 135.0, 60.0, 8.0
    p = stretcher.StretcherParams(
        params="table42-2.5s", k_cortex=K, k_cyto=K, eta1_cortex=ETA1, eta1_cyto=ETA1,
        eta2_cortex=ETA2, eta2_cyto=ETA2, n=4, h=0.15, t_load=0.2, t_end=0.4, dt=0.01,
        sigma0=1.0, radius=1.0)
    result, est = _estimate("stretcher", p)
    # J_Δt of the same steps: the block's axial strain per unit stress (exact in space)
    b = block.BlockParams(model="3pf", k=K, eta1=ETA1, eta2=ETA2, nu=p.nu, t_end=p.t_end,
                          t_off=p.t_load, dt=p.dt, sigma0=0.01)
    rows = block.simulate(b).rows
    J = {float(r["t"]): float(r["strain_zz"]) / b.sigma0 for r in rows}
    el = sphere_solution(p.n, p.nu, sigma0=p.sigma0, E=1.0, r0=p.radius)
    true = abs(result["peak_strain_axis"] - el.strain_axis * J[float(result["t_peak"])])
    eff = est.errors["peak_strain_axis"] / true
    assert BAND[0] <= eff <= BAND[1], (est.errors["peak_strain_axis"], true, eff)


@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("case", ["hertz", "plates-finite"])
def test_plates_effectivity(case, degree):
    """Contact admits P1 and P2: a P1 run's companion is P2 on the same mesh, a P2 run's
    is P2 on the mesh halved. The reference is P2 on a mesh 4x finer."""
    base = compression.CompressionParams(h=0.4, h_surface=0.1, degree=degree)
    if case == "hertz":
        base = dataclasses.replace(base, approach=0.02, kinematics="small-strain")
    result, est = _estimate("compression", base)
    assert ("degree 2" if degree == 1 else "halved") in est.how
    fine = compression.run_compression(dataclasses.replace(base, degree=2, h=0.1,
                                                           h_surface=0.025))
    true = abs(result["force_nN"] - fine["force_nN"])
    eff = est.errors["force_nN"] / true
    assert BAND[0] <= eff <= BAND[1], (est.errors["force_nN"], true, eff)


@pytest.mark.parametrize("refine", ["adapted", "uniform"])
def test_tol_meets_the_accuracy_it_asks_for(capsys, refine):
    """``--tol 1e-4`` on a P2 sphere whose default mesh misses it: the mesh is refined
    (adapted to the error, or uniformly) until the estimate of both strains is ≤ tol/2,
    and the true errors (Lur'e) are then ≤ tol."""
    import json

    from dolfinx_cell.cli import main

    args = ["sphere", "--degree", "2", "--h", "0.5", "--h-surface", "0.25", "--tol", "1e-4",
            "--tol-mesh", refine, "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["tol"]["refine"] == refine and out["tol"]["met"]
    meshes = out["tol"]["meshes"]
    assert len(meshes) >= 2 and meshes[0]["worst_relative"] > 0.5e-4  # it had to refine
    assert meshes[-1]["worst_relative"] <= 0.5e-4
    assert out["error"]["space"]["worst_relative"] == meshes[-1]["worst_relative"]
    assert max(abs(out["rel_error_axis"]), abs(out["rel_error_equator"])) <= 1e-4
    assert out["error"]["line"].startswith("error: time: none (static), space ≈ ")


def test_cli_says_when_space_dominates(capsys):
    """An adaptive stretcher at rtol = 1e-3 on a coarse mesh: its spatial error is far
    above the time tolerance, and one warning line says so, naming both; the block, exact
    in space, gets no warning."""
    from dolfinx_cell.cli import main

    assert main(["stretcher", "--rtol", "1e-3", "--h", "0.5"]) == 0
    captured = capsys.readouterr()
    assert "error: time ≤ 0.001 (adaptive steps), space ≈ " in captured.out
    warnings = [ln for ln in captured.err.splitlines() if "spatial error" in ln]
    assert len(warnings) == 1 and "rtol=0.001" in warnings[0] and "--tol" in warnings[0]
    assert main(["block", "--model", "kv", "--t-off", "30", "--rtol", "1e-6", "--h", "0.5",
                 "--degree", "1"]) == 0
    captured = capsys.readouterr()
    assert "error: time ≤ 1e-06 (adaptive steps), space ≈ " in captured.out
    assert "spatial error" not in captured.err


def test_the_companion_stops_at_the_decisive_state():
    """The stretcher's observables are decided at the load's end (the strain's peak, the
    von Mises time): the companion runs to one step past it, not to t_end, and gives the
    values of the whole run (the same steps up to there: equal to round-off)."""
    offer = load("stretcher")
    p = stretcher.StretcherParams(dt=0.1, degree=3)
    result = offer.run(p, None, MPI.COMM_WORLD)
    cut = offer.decisive_end(p, result)
    assert cut is not None and cut.t_end == pytest.approx(2.6, rel=1e-12) and cut.t_end < p.t_end
    short = offer.run(cut, None, MPI.COMM_WORLD)
    # the same steps, matrices and solves up to t = 2.5 in one process: the same floating-
    # point operations, so equal but for the order of a reduction (a few ε; 64 ε allowed)
    eps = np.finfo(float).eps
    for key in stretcher.SPACE_OBSERVABLES:
        np.testing.assert_allclose(short[key], result[key], rtol=64 * eps, err_msg=key)
    assert offer.decisive_end(cut, short) is None  # nothing left to cut


@pytest.mark.parametrize("scene, params, field, value", [
    ("compression", compression.CompressionParams(t_end=3.0), "t_end", 1.0),
    ("indentation", IndentationParams(t_hold=2.0), "t_hold", 0.0),
])
def test_hold_after_the_ramp_is_not_run_by_the_companion(scene, params, field, value):
    """The force at the end of the ramp is the observable: the hold is cut, and a run
    without one has nothing to cut."""
    offer = load(scene)
    cut = offer.decisive_end(params, {})
    assert getattr(cut, field) == value
    assert offer.decisive_end(cut, {}) is None
