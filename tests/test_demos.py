"""Every demo runs serially and under ``mpiexec -n 2``; MPI gives the serial strains."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEMOS = sorted((ROOT / "demos").glob("demo_*.py"))
MPIEXEC = shutil.which("mpiexec") or shutil.which("mpirun")


def _env(out: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        PYTHONPATH=str(ROOT) + os.pathsep + env.get("PYTHONPATH", ""),
        DOLFINX_CELL_QUICK="1",
        DOLFINX_CELL_OUT=str(out),
        MPLBACKEND="Agg",
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_rmaps_base_oversubscribe="1",
    )
    return env


def _run(cmd: list[str], out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=out, env=_env(out), capture_output=True, text=True,
                          timeout=900)


def _mpi(n: int) -> list[str]:
    assert MPIEXEC is not None, "mpiexec is part of the MPI installation dolfinx needs"
    return [MPIEXEC, "-n", str(n)]


@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_serial(demo: Path, tmp_path: Path):
    r = _run([sys.executable, str(demo)], tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]


@pytest.mark.mpi
@pytest.mark.parametrize("demo", DEMOS, ids=[d.stem for d in DEMOS])
def test_demo_mpi(demo: Path, tmp_path: Path):
    r = _run(_mpi(2) + [sys.executable, str(demo)], tmp_path)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]


def test_demos_exist():
    assert any(d.name == "demo_sphere.py" for d in DEMOS)


@pytest.mark.mpi
def test_sphere_cli_mpi_matches_serial(tmp_path: Path):
    """Two ranks solve the same discrete system (same mesh, built on rank 0 and
    distributed) with a direct solver, so the strains differ from the serial ones only by
    the round-off of LU in another dof ordering; the issue's bound is 1e-8 relative."""
    args = ["-m", "dolfinx_cell", "sphere", "--n", "6", "--nu", "0.49", "--json"]
    serial = _run([sys.executable] + args, tmp_path)
    parallel = _run(_mpi(2) + [sys.executable] + args, tmp_path)
    assert serial.returncode == 0, serial.stderr
    assert parallel.returncode == 0, parallel.stderr
    s = json.loads(serial.stdout)
    p = json.loads(parallel.stdout)  # only rank 0 prints: exactly one JSON object
    assert s["mpi_size"] == 1 and p["mpi_size"] == 2
    assert s["dofs"] == p["dofs"]
    for key in ("strain_axis", "strain_equator"):
        assert abs(p[key] - s[key]) <= 1e-8 * abs(s[key]), (key, s[key], p[key])
