"""Output helpers: atomic JSON/CSV writes and the XDMF writer (read back)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py  # python3-h5py, in the README's package list
import numpy as np
import pytest
from dolfinx import fem
from dolfinx.io import XDMFFile
from mpi4py import MPI

from dolfinx_cell import compat
from dolfinx_cell.discrete.problem import Simulation
from dolfinx_cell.io import XDMFWriter, check_writable, write_csv, write_json
from dolfinx_cell.scenes.sphere import SphereParams, sphere_scene


def test_write_json_roundtrip_and_no_leftovers(tmp_path: Path):
    target = tmp_path / "summary.json"
    write_json(target, {"a": np.float64(1.5), "b": np.arange(3), "c": "x"})
    assert json.loads(target.read_text()) == {"a": 1.5, "b": [0, 1, 2], "c": "x"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_write_json_failure_keeps_old_file(tmp_path: Path):
    target = tmp_path / "summary.json"
    write_json(target, {"good": 1})
    with pytest.raises(TypeError):
        write_json(target, {"bad": object()})  # not serialisable
    assert json.loads(target.read_text()) == {"good": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_write_csv(tmp_path: Path):
    target = tmp_path / "t.csv"
    write_csv(target, ["t", "strain"], [(0.0, 0.1), (1.0, 0.25)])
    lines = target.read_text().splitlines()
    assert lines == ["t,strain", "0.0,0.1", "1.0,0.25"]
    with pytest.raises(ValueError, match="header"):
        write_csv(target, ["t"], [(0.0, 1.0)])
    assert target.read_text().splitlines() == lines


def test_check_writable(tmp_path: Path):
    assert check_writable(tmp_path / "new" / "sub").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="not writable"):
        check_writable(blocker / "out")


def test_xdmf_roundtrip(tmp_path: Path):
    p = SphereParams(n=2, nu=0.3, degree=3, h=0.5, h_surface=None)
    sim = Simulation(sphere_scene(p))
    sim.solve_static()
    path = tmp_path / "sphere.xdmf"
    with XDMFWriter(path, sim.mesh) as xw:
        assert xw.partial.exists()  # written under a temporary name while open
        xw.write(0.0, sim.u, stress=sim.stress())
        xw.write(1.0, sim.u, stress=sim.stress())
    assert sorted(q.name for q in tmp_path.iterdir()) == ["sphere.h5", "sphere.xdmf"]
    assert "sphere.partial" not in path.read_text()

    with XDMFFile(MPI.COMM_WORLD, str(path), "r") as f:
        mesh = f.read_mesh(name="mesh")
    ncells = mesh.topology.index_map(2).size_global
    assert ncells == sim.mesh.topology.index_map(2).size_global

    # The written displacement is u interpolated into P2 (the geometry degree): compare it
    # with u evaluated at the file's node coordinates (an exact identity at the nodes).
    if MPI.COMM_WORLD.rank == 0:
        with h5py.File(tmp_path / "sphere.h5", "r") as h5:
            x = h5["/Mesh/mesh/geometry"][...]
            groups = sorted(h5["/Function/displacement"].keys())
            u_file = h5[f"/Function/displacement/{groups[-1]}"][...]
            assert "von_mises" in h5["/Function"]
        assert u_file.shape[0] == x.shape[0]
    else:
        x, u_file = None, None
    x = MPI.COMM_WORLD.bcast(x, root=0)
    u_file = MPI.COMM_WORLD.bcast(u_file, root=0)
    u_pts = compat.eval_points(sim.u, x[:, :2])
    scale = np.abs(u_pts).max()
    assert np.allclose(u_file[:, :2], u_pts, atol=1e-12 * scale, rtol=0)


@pytest.mark.parametrize("degree,order", [(1, 1), (2, 2), (3, 2)])
def test_xdmf_fields_finite_and_von_mises_at_the_pole(tmp_path: Path, degree, order):
    """Every written value is finite, the axis nodes included (ε_θθ = u_r/r takes its
    limit ∂u_r/∂r there). Under n = 0 (uniform normal traction σ0) the state is uniform,
    σ = σ0 I: von Mises is 0, and P1/P2/P3 on straight or isoparametric curved cells
    represent the linear displacement exactly, so the pole's value is round-off of σ0."""
    from dolfinx_cell.scenes.sphere import run_sphere

    p = SphereParams(n=0, nu=0.3, degree=degree, order=order, h=0.5, h_surface=None)
    run_sphere(p, tmp_path)
    if MPI.COMM_WORLD.rank == 0:
        with h5py.File(tmp_path / "sphere.h5", "r") as h5:
            x = h5["/Mesh/mesh/geometry"][...]
            for name in h5["/Function"]:
                for step in h5[f"/Function/{name}"]:
                    assert np.all(np.isfinite(h5[f"/Function/{name}/{step}"][...])), name
            vm = h5["/Function/von_mises/0"][...].reshape(-1)
        pole = np.argmin(np.hypot(x[:, 0], x[:, 1] - 1.0))
        assert np.hypot(*x[pole, :2] - (0.0, 1.0)) < 1e-12
        assert abs(vm[pole]) <= 1e-10 * abs(p.sigma0)


def test_xdmf_abandoned_run_keeps_partial(tmp_path: Path):
    p = SphereParams(n=2, nu=0.3, degree=2, h=0.5, h_surface=None)
    sim = Simulation(sphere_scene(p))
    sim.solve_static()
    with pytest.raises(RuntimeError):
        with XDMFWriter(tmp_path / "run.xdmf", sim.mesh) as xw:
            xw.write(0.0, sim.u)
            raise RuntimeError("crash")
    names = sorted(q.name for q in tmp_path.iterdir())
    assert names == ["run.partial.h5", "run.partial.xdmf"]  # never a half-written run.xdmf
    with XDMFFile(MPI.COMM_WORLD, str(tmp_path / "run.partial.xdmf"), "r") as f:
        f.read_mesh(name="mesh")


def test_xdmf_partial_h5_is_readable_while_the_run_goes_on(tmp_path: Path):
    """Every field is flushed: the open partial pair can be read (or survives a killed
    run) with every frame written so far."""
    p = SphereParams(n=2, nu=0.3, degree=2, h=0.5, h_surface=None)
    sim = Simulation(sphere_scene(p))
    sim.solve_static()
    with XDMFWriter(tmp_path / "run.xdmf", sim.mesh) as xw:
        for t in range(3):
            xw.write(float(t), sim.u)
        if MPI.COMM_WORLD.rank == 0:  # HDF5 locks a file open for writing: do not lock
            with h5py.File(xw.partial.with_suffix(".h5"), "r", locking=False) as h5:
                assert len(h5["/Function/displacement"]) == 3


def test_xdmf_extra_field(tmp_path: Path):
    p = SphereParams(n=2, nu=0.3, degree=2, h=0.5, h_surface=None)
    sim = Simulation(sphere_scene(p))
    sim.solve_static()
    c = fem.Constant(sim.mesh, 2.5)
    with XDMFWriter(tmp_path / "e.xdmf", sim.mesh) as xw:
        xw.write(0.0, sim.u, extra={"E": c * 1.0})
    if MPI.COMM_WORLD.rank == 0:
        with h5py.File(tmp_path / "e.h5", "r") as h5:
            vals = h5["/Function/E/0"][...]
        assert np.allclose(vals, 2.5, rtol=1e-14)
