"""Micropipette scene: validation, balance, exact scaling, robustness, parallel, CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from dataclasses import replace

import numpy as np
import pytest

from dolfinx_cell.discrete.contact import ContactError
from dolfinx_cell.discrete.factory import make_simulation
from dolfinx_cell.scenes.pipette import (
    DYN_PER_CM2,
    Deformation,
    PipetteParams,
    ValidityStop,
    _inversion,
    pipette_scene,
    run_pipette,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUICK = PipetteParams(t_hold=3.0, dt=1.0, h=0.3, h_surface=0.15, kinematics="small-strain")


@pytest.mark.parametrize("field,value,match", [
    ("half_angle_deg", 0.0, "half_angle"), ("half_angle_deg", 45.0, "half_angle"),
    ("entry_radius", 3.0, "entry_radius"), ("dp", -25.0, "dp"), ("dp_initial", 0.0, "dp"),
    ("model", "active", "model"), ("contact", "mortar", "contact"), ("radius", -1.0, "radius"),
    ("tau", 0.0, "tau"), ("drop_E", 1.0, "drop_E"), ("dt", 100.0, "dt"),
])
def test_parameter_validation(field, value, match):
    with pytest.raises(ValueError, match=match) as err:
        replace(PipetteParams(), **{field: value}).validate()
    assert "\n" not in str(err.value)


def _sim(p):
    sim = make_simulation(pipette_scene(p))
    sim.run()
    return sim


def test_balance_and_no_penetration():
    """Quasistatics: the wall's axial reaction equals ΔP π R² (the strain of a rigid
    translation is zero, so the internal forces sum to zero); penetration ≤ 1e-8 R."""
    p = QUICK
    sim = _sim(p)
    F = sim.contact_force()
    assert F[1] == pytest.approx(-p.dp * DYN_PER_CM2 * math.pi * p.radius**2, rel=1e-8)
    assert sim.max_penetration() <= 1e-8 * p.radius
    nd = sim.contact_nodes()
    assert nd["active"].sum() >= 3
    assert np.all(nd["gap"] >= -1e-8 * p.radius)
    assert np.all(nd["force"][nd["active"]] > 0)  # compressive multipliers only


def test_modulus_scaling_is_exact():
    """K(cE, cη) u = f(ΔP) ⇔ K(E, η) u = f(ΔP/c), with the same wall: same displacement."""
    a = _sim(replace(QUICK, dp=50.0, dp_initial=50.0))
    b = _sim(replace(QUICK, E=QUICK.E / 2, eta=QUICK.eta / 2))
    assert np.allclose(a.u.x.array, b.u.x.array, rtol=0, atol=1e-8 * QUICK.radius)


def test_temporal_without_drop_equals_passive():
    a = _sim(QUICK)
    b = _sim(replace(QUICK, model="temporal", drop_E=0.0, drop_eta=0.0, tau=2.0))
    assert np.allclose(a.u.x.array, b.u.x.array, rtol=0, atol=1e-10)


def test_penalty_close_to_multiplier():
    """The penalty wall yields by δ ≈ p/κ along its normal, i.e. by δ / sin α along the
    axis: the two methods differ by at most twice that (the reported penetration)."""
    a = run_pipette(QUICK)
    b = run_pipette(replace(QUICK, contact="penalty"))
    delta = b["max_penetration"] * QUICK.radius
    bound = 2 * delta / math.sin(math.radians(QUICK.half_angle_deg))
    assert 0 < abs(a["displacement_um"] - b["displacement_um"]) <= bound
    assert a["max_penetration"] <= 1e-8 < b["max_penetration"]


def test_step_cut_then_one_line_error(tmp_path):
    """An active set that cannot settle in one iteration: halving down to dt_min, then a
    one-line error naming the time and residual; the series written so far is readable
    under the partial names, and no final name appears (runfiles' rule)."""
    p = replace(QUICK, max_iterations=1, dt_min=0.4)
    with pytest.raises(ContactError) as err:
        run_pipette(p, str(tmp_path))
    msg = str(err.value)
    assert "\n" not in msg and "t=" in msg and "residual" in msg
    data = json.loads((tmp_path / "pipette.partial.json").read_text())
    assert data["series"][0]["t"] == 0.0 and data["stopped"].startswith("failed at t=")
    assert not (tmp_path / "pipette.json").exists() and not (tmp_path / "pipette.xdmf").exists()


def test_deformation_measures_exact(roundoff_tol):
    """u = (a r, b z): ε = diag(a, b, a) (hoop u_r/r = a), so max |ε_i| = max(|a|, |b|)
    and det(I + ∇u) = (1 + a)²(1 + b), exact up to round-off (P2 holds u exactly);
    b < −1 turns the Jacobian negative (an inverted mesh)."""
    sim = make_simulation(pipette_scene(QUICK))
    d = Deformation(sim)
    # Round-off (tests/README.md): ∇u = Σ u_i ∇φ_i over a cell's 6 P2 functions, with
    # |u_i| ≤ m R and |∇φ_i| ≤ 8 max|∇λ| ≤ 32/(h_surface R) (the barycentric gradients:
    # 3.3/µm measured, 4/(h_surface R) = 6.7/µm). So the relative amplification is
    # 8 · 4/h_surface. J's cofactors are below 3 (1 + m)².
    cond = 32.0 / QUICK.h_surface
    for a, b in ((0.03, -0.07), (-0.2, 0.15), (0.5, -2.0)):
        sim.u.interpolate(lambda x, a=a, b=b: np.vstack([a * x[0], b * x[1]]))
        cells, e, j = d.evaluate()
        m = max(abs(a), abs(b))
        tol_e, tol_j = roundoff_tol(6, cond, m), roundoff_tol(6, cond, 3 * m * (1 + m) ** 2)
        assert e == pytest.approx(m, abs=tol_e)
        assert j == pytest.approx((1 + a) ** 2 * (1 + b), abs=tol_j)
        assert np.allclose(cells, m, rtol=0, atol=tol_e)


def test_small_strain_flag():
    """D − 2R = ∫ ε_zz dz along the axis, so max |ε| ≥ |D − 2R| / 2R at every time; the
    flag turns false at the first time max |ε| exceeds the limit and stays false."""
    r = run_pipette(QUICK)
    ser = r["series"]
    for row in ser:
        assert row["max_strain"] >= abs(row["deformed_length_um"] / (2 * QUICK.radius) - 1) - 1e-12
    assert r["max_strain"] == max(row["max_strain"] for row in ser)
    over = [row["t"] for row in ser if row["max_strain"] > QUICK.strain_limit]
    assert r["small_strain_valid"] == (not over)
    assert r["strain_limit_exceeded_at_s"] == (over[0] if over else None)
    assert [row["small_strain_valid"] for row in ser] == [
        not over or row["t"] < over[0] for row in ser]
    assert r["levels"][-1]["small_strain_valid"] == r["small_strain_valid"]
    assert r["stopped"] is None
    loose = run_pipette(replace(QUICK, strain_limit=10 * r["max_strain"]))
    assert loose["small_strain_valid"] and loose["strain_limit_exceeded_at_s"] is None


def test_inversion_and_apex_detection():
    cone = QUICK.cone()
    ok = {"deformed_length_um": 8.0, "min_jacobian": 0.2, "leading_edge_z_um": 4.0}
    assert _inversion(ok, cone) is None
    assert "inverted" in _inversion({**ok, "min_jacobian": -1e-3}, cone)
    assert "inverted" in _inversion({**ok, "deformed_length_um": 0.0}, cone)
    assert _inversion({**ok, "leading_edge_z_um": cone.apex_z * (1 - 1e-9)}, cone) is None
    assert "apex" in _inversion({**ok, "leading_edge_z_um": cone.apex_z}, cone)
    assert cone.radius_at(cone.apex_z) == pytest.approx(0.0, abs=1e-9)


def test_stop_on_inversion_keeps_files(tmp_path):
    """ΔP = 400 dyn/cm² drives the small-strain cell into the taper until it folds: the
    run stops with one line naming the time; CSV, JSON, XDMF/HDF5 and PNG are readable."""
    import xml.etree.ElementTree as ET

    p = replace(QUICK, dp=400.0, dp_initial=400.0, t_hold=6.0)
    with pytest.raises(ValidityStop) as err:
        run_pipette(p, str(tmp_path))
    msg = str(err.value)
    assert "\n" not in msg and "inverted" in msg
    t_stop = err.value.result["series"][-1]["t"]
    assert f"t={t_stop:.6g} s" in msg and t_stop < p.t_end
    data = json.loads((tmp_path / "pipette.json").read_text())
    assert data["stopped"] == msg and data["series"][-1]["t"] == t_stop
    assert data["series"][-1]["min_jacobian"] <= 0 or data["series"][-1]["deformed_length_um"] <= 0
    rows = (tmp_path / "pipette.csv").read_text().strip().splitlines()
    assert len(rows) == len(data["series"]) + 1
    times = sorted({row["t"] for row in data["series"]})
    grids = ET.parse(tmp_path / "pipette.xdmf").getroot().iter("Time")
    assert sorted(float(g.get("Value")) for g in grids) == pytest.approx(times)
    assert (tmp_path / "pipette.h5").stat().st_size > 0
    assert (tmp_path / "pipette_shapes.png").stat().st_size > 0
    assert not (tmp_path / "pipette.partial.xdmf").exists()


def test_cli_two_levels_and_files(tmp_path):
    env = dict(os.environ, PYTHONPATH=ROOT)
    cmd = [sys.executable, "-m", "dolfinx_cell", "pipette", "--dp", "50", "--t-hold", "2",
           "--dt", "1", "--h", "0.3", "--h-surface", "0.15", "--json", "--out", str(tmp_path)]
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert [lv["dp_dyn_cm2"] for lv in out["levels"]] == [25.0, 50.0]
    assert out["levels"][1]["displacement_um"] > out["levels"][0]["displacement_um"]
    assert out["max_penetration"] <= 1e-8
    for name in ("pipette.csv", "pipette.json", "pipette.xdmf", "pipette_shapes.png"):
        assert (tmp_path / name).exists()
    bad = subprocess.run(cmd[:4] + ["--half-angle", "50"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_parallel_matches_serial():
    code = textwrap.dedent("""
        from mpi4py import MPI
        from tests.test_pipette import QUICK
        from dolfinx_cell.scenes.pipette import run_pipette
        r = run_pipette(QUICK)
        if MPI.COMM_WORLD.rank == 0:
            print("RESULT", r["displacement_um"], r["deformed_length_um"])
    """)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               PYTHONPATH=ROOT)
    res = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-c", code], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT")][0]
    par = np.array([float(v) for v in line.split()[1:]])
    r = run_pipette(QUICK)
    ser = np.array([r["displacement_um"], r["deformed_length_um"]])
    assert np.allclose(par, ser, rtol=1e-6)
