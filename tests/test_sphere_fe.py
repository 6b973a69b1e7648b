"""Finite elements against Lur'e's analytical sphere (Appendix 1).

The strains compared are u_z at the pole and u_r at the equator over the radius, for the
default discretization (P3 on a quadratic, surface-refined mesh), which is also the CLI
default. The convergence test checks the a-priori orders of P2 under h-refinement.
"""

from __future__ import annotations

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from dolfinx_cell import compat, meshes
from dolfinx_cell.analytic.sphere import sphere_solution
from dolfinx_cell.discrete.observables import AxisStrains
from dolfinx_cell.discrete.problem import Simulation
from dolfinx_cell.scenes.sphere import SphereParams, analytic_strains, sphere_scene


@pytest.fixture(scope="module")
def default_body():
    """One mesh of the default sphere discretization, shared by every (n, ν) case."""
    g = sphere_scene(SphereParams()).geometry
    return meshes.build(g.kind, MPI.COMM_WORLD, g.mesh, **g.size)


@pytest.mark.parametrize("nu", [0.3, 0.49, 0.499])
@pytest.mark.parametrize("n", [2, 4, 6, 12, 24])
def test_strains_match_analytic(default_body, n, nu):
    p = SphereParams(n=n, nu=nu)
    sim = Simulation(sphere_scene(p), body=default_body)
    sim.solve_static()
    ax, eq = AxisStrains(sim, 1.0)()
    aax, aeq = analytic_strains(p)
    assert abs(ax - aax) <= 1e-3 * abs(aax)
    assert abs(eq - aeq) <= 1e-3 * abs(aeq)


def _slope(h: list[float], err: list[float]) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def test_p2_convergence_orders():
    """Observed orders of P2 on isoparametric (curved P2) meshes, ν = 0.3, n = 2.

    Theory for Lagrange P_k on a smooth domain with isoparametric P_k geometry and a
    smooth solution (the Lur'e field is a polynomial): ‖u − u_h‖_L2 = O(h^{k+1}),
    |u − u_h|_H1 = O(h^k) (Ciarlet–Raviart), and in 2D ‖u − u_h‖_L∞ = O(h^{k+1}) for
    k ≥ 2 (Scott 1976; Nitsche). The 2πr weight does not change these rates for
    solutions that are smooth in (r, z). So for P2: L2 order 3, H1 order 2, and the
    pointwise strains (point values of u) order 3. The gmsh meshes are not nested, so
    single ratios scatter; the orders are least-squares fits over four levels. The norms
    get half an order of margin (L2 >= 2.5, H1 >= 1.5). Point values scatter most (they
    sample the error at one node of a different mesh each time), so their bound is 2.25:
    strictly above the order 2 that P1 (or a P2 solution spoiled by a P1-accurate
    geometry or load) would give. ν = 0.3 keeps the sequence out of the pre-asymptotic
    near-locking regime.
    """
    hs = [0.4, 0.2, 0.1, 0.05]
    l2, h1, pt = [], [], []
    for h in hs:
        p = SphereParams(n=2, nu=0.3, degree=2, h=h, h_surface=None)
        sim = Simulation(sphere_scene(p))
        sim.solve_static()
        sol = sphere_solution(p.n, p.nu, sigma0=p.sigma0, G=p.G, r0=p.radius)
        # the exact field in P4 (its interpolation error, O(h^5), is negligible here)
        ue = fem.Function(compat.create_vector_space(sim.mesh, "Lagrange", 4))
        ue.interpolate(lambda x, sol=sol: np.vstack(sol.displacement_rz(x[0], x[1])))
        w = 2.0 * np.pi * ufl.SpatialCoordinate(sim.mesh)[0]
        dx = ufl.Measure("dx", domain=sim.mesh, metadata={"quadrature_degree": 10})
        e = sim.u - ue

        def integral(form, sim=sim, w=w, dx=dx):
            return sim.comm.allreduce(fem.assemble_scalar(fem.form(form * w * dx)), op=MPI.SUM)

        l2.append(np.sqrt(integral(ufl.inner(e, e)) / integral(ufl.inner(ue, ue))))
        h1.append(np.sqrt(integral(ufl.inner(ufl.grad(e), ufl.grad(e)))))
        ax, eq = AxisStrains(sim, 1.0)()
        aax, aeq = analytic_strains(p)
        pt.append(max(abs(ax / aax - 1.0), abs(eq / aeq - 1.0)))
    assert _slope(hs, l2) >= 2.5, l2
    assert _slope(hs, h1) >= 1.5, h1
    assert _slope(hs, pt) >= 2.25, pt
