"""The gmsh builders: named boundaries and regions cover exactly the intended geometry.

Lengths and areas are integrated over the tagged facets and cells. On order-2 (curved)
meshes the arc is interpolated quadratically, so its length error is O(h⁴) (below 1e-5
at h = 0.1); straight boundaries and the rectangle are exact to round-off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from dolfinx_cell import meshes

COMM = MPI.COMM_WORLD


def _measure(tm: meshes.TaggedMesh, kind: str, tag: int | None = None) -> float:
    m = tm.mesh
    one = fem.Constant(m, np.float64(1.0))
    if kind == "ds":
        meas = ufl.Measure("ds", domain=m, subdomain_data=tm.facet_tags)(tag)
    else:
        meas = ufl.Measure("dx", domain=m, subdomain_data=tm.cell_tags)(tag)
    return COMM.allreduce(fem.assemble_scalar(fem.form(one * meas)), op=MPI.SUM)


@pytest.mark.parametrize("order, tol", [(1, 2e-2), (2, 1e-5)])
def test_quarter_disk(order: int, tol: float):
    R = 2.0
    tm = meshes.quarter_disk(COMM, R, meshes.MeshSpec(h=0.1 * R, order=order))
    assert set(tm.facets) == {"axis", "equator", "surface"}
    f = tm.facets
    assert _measure(tm, "ds", f["axis"]) == pytest.approx(R, rel=1e-12)
    assert _measure(tm, "ds", f["equator"]) == pytest.approx(R, rel=1e-12)
    assert _measure(tm, "ds", f["surface"]) == pytest.approx(0.5 * math.pi * R, rel=tol)
    assert _measure(tm, "dx") == pytest.approx(0.25 * math.pi * R * R, rel=tol)
    # every exterior facet carries exactly one of the names
    assert _measure(tm, "ds") == pytest.approx(
        sum(_measure(tm, "ds", t) for t in f.values()), rel=1e-12)


def test_half_disk_and_interfaces():
    R, rc = 1.0, 0.8
    tm = meshes.half_disk(COMM, R, meshes.MeshSpec(h=0.1, interfaces=(rc,)))
    assert set(tm.facets) == {"axis", "surface_lower", "surface_upper"}
    assert set(tm.regions) == {"region0", "region1"}
    f, r = tm.facets, tm.regions
    assert _measure(tm, "ds", f["axis"]) == pytest.approx(2 * R, rel=1e-12)
    for name in ("surface_lower", "surface_upper"):
        assert _measure(tm, "ds", f[name]) == pytest.approx(0.5 * math.pi * R, rel=1e-5)
    # the inner region is the half disk of radius rc: the interface is meshed conformingly
    assert _measure(tm, "dx", r["region0"]) == pytest.approx(0.5 * math.pi * rc**2, rel=1e-5)
    assert _measure(tm, "dx", r["region1"]) == pytest.approx(
        0.5 * math.pi * (R**2 - rc**2), rel=1e-5)


def test_rectangle():
    tm = meshes.rectangle(COMM, 1.5, 2.0, meshes.MeshSpec(h=0.5, order=1))
    f = tm.facets
    for name, length in (("axis", 2.0), ("right", 2.0), ("bottom", 1.5), ("top", 1.5)):
        assert _measure(tm, "ds", f[name]) == pytest.approx(length, rel=1e-12)
    assert _measure(tm, "dx", tm.regions["cell"]) == pytest.approx(3.0, rel=1e-12)


def test_surface_refinement_makes_smaller_cells_at_the_surface():
    coarse = meshes.quarter_disk(COMM, 1.0, meshes.MeshSpec(h=0.25))
    fine = meshes.quarter_disk(COMM, 1.0, meshes.MeshSpec(h=0.25, h_surface=0.05))
    n = [COMM.allreduce(t.facet_tags.find(t.facets["surface"]).size, op=MPI.SUM)
         for t in (coarse, fine)]
    # arc length π/2 divided by the surface size: about 6 and 31 facets
    assert n[0] <= math.ceil(0.5 * math.pi / 0.25) + 2
    assert n[1] >= math.floor(0.5 * math.pi / 0.05) - 2


@pytest.mark.parametrize(
    "spec, fragment",
    [
        (meshes.MeshSpec(h=0.0), "mesh size h must be > 0"),
        (meshes.MeshSpec(h=3.0), "must not exceed the body size"),
        (meshes.MeshSpec(h=0.2, h_surface=0.5), "h_surface must lie in"),
        (meshes.MeshSpec(h=0.2, order=3), "mesh order must be 1 or 2"),
        (meshes.MeshSpec(h=0.2, interfaces=(1.5,)), "interface radius must lie in"),
    ],
)
def test_bad_specs(spec: meshes.MeshSpec, fragment: str):
    with pytest.raises(ValueError, match=fragment):
        meshes.quarter_disk(COMM, 1.0, spec)
