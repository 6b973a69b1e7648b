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

from dolfinx_cell.contact import ContactError, ContactSimulation
from dolfinx_cell.scenes.pipette import (DYN_PER_CM2, PipetteParams, contact_settings,
                                         pipette_scene, run_pipette)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QUICK = PipetteParams(t_hold=3.0, dt=1.0, h=1.2, h_surface=0.6)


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
    sim = ContactSimulation(pipette_scene(p), contact_settings(p))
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
    one-line error naming the time and residual; the series written so far is readable."""
    p = replace(QUICK, max_iterations=1, dt_min=0.4)
    with pytest.raises(ContactError) as err:
        run_pipette(p, str(tmp_path))
    msg = str(err.value)
    assert "\n" not in msg and "t=" in msg and "residual" in msg
    data = json.loads((tmp_path / "pipette.json").read_text())
    assert data["series"][0]["t"] == 0.0


def test_cli_two_levels_and_files(tmp_path):
    env = dict(os.environ, PYTHONPATH=ROOT)
    cmd = [sys.executable, "-m", "dolfinx_cell", "pipette", "--dp", "50", "--t-hold", "2",
           "--dt", "1", "--h", "1.2", "--h-surface", "0.6", "--json", "--out", str(tmp_path)]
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
