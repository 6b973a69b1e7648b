"""Simulate only what the scene calls for (issue item 8), observed through the counters.

What "factorizes once" means here: the step matrix depends on Δt and the parameters
only. A constant law marched with a constant Δt therefore needs one factorization for
the regular steps, plus one for each distinct kind of special step:
* a zero-length step at a load jump (the instantaneous, glassy response, Δt = 0) for a
  law without a dashpot — one at t = 0 and one more at each later jump (unloading),
  after which the regular matrix is factorized again (no factorization cache);
* for a law with a parallel dashpot, the zero-length step is skipped (the body is rigid
  for an instant) and the first step after a jump uses the one-step dashpot rate
  (a = 1/Δt) before BDF2 resumes (a = 3/(2Δt)), i.e. two factorizations per jump.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from dolfinx_cell.constitutive.fields import Constant, Scaled, ramp
from dolfinx_cell.constitutive.materials import Branch, GeneralizedMaxwell, kelvin_voigt, sls
from dolfinx_cell.discrete.problem import Simulation
from dolfinx_cell.scenes.block import BlockParams, block_scene, run_block
from dolfinx_cell.scenes.sphere import SphereParams, sphere_scene


def test_elastic_scene_solves_once():
    sim = Simulation(sphere_scene(SphereParams(h=0.5, h_surface=None, degree=1, order=1)),
                     MPI.COMM_WORLD)
    sim.run()
    c = sim.counters
    assert (c.matrix_assemblies, c.factorizations, c.rhs_assemblies, c.solves) == (1, 1, 1, 1)
    assert c.history_updates == 0 and c.mass_assemblies == 0
    assert sim.history.h == [] and sim.history.h_pred is None and sim.u_old is None


def test_constant_viscoelastic_factorizes_once():
    p = BlockParams(dt=0.5, t_end=60.0)  # 120 regular steps + the jump at 0
    c = run_block(p)["counters"]
    assert c["solves"] == 121 and c["history_updates"] == 121
    assert c["factorizations"] == 2 and c["matrix_assemblies"] == 2  # Δt = 0, then Δt
    c = run_block(BlockParams(dt=0.5, t_end=60.0, t_off=30.0))["counters"]
    assert c["factorizations"] == 4  # + unloading jump, then Δt again
    c = run_block(BlockParams(dt=0.5, t_end=60.0, l_step=1))["counters"]
    assert c["factorizations"] == 1  # no jump: one matrix for every step


def test_dashpot_counts():
    c = run_block(BlockParams(model="kv", dt=0.5, t_end=60.0))["counters"]
    assert c["skipped_steps"] == 1 and c["solves"] == 120
    assert c["factorizations"] == 2  # one-step start, then BDF2
    assert c["history_updates"] == 0  # Kelvin–Voigt has no internal variables
    c = run_block(BlockParams(model="kv", dt=0.5, t_end=60.0, t_off=30.0))["counters"]
    assert c["skipped_steps"] == 2 and c["factorizations"] == 4


def test_remodeling_refactorizes_only_during_ramp():
    t0, t1, dt = 5.0, 10.0, 0.5
    law = GeneralizedMaxwell(nu=0.49, E_inf=Scaled(Constant(0.1), ramp(t0, t1, 1.0, 3.0)),
                             branches=(Branch(0.2, 10.0),))
    sim = Simulation(block_scene(BlockParams(dt=dt, t_end=20.0), material=law), MPI.COMM_WORLD)
    log: list[tuple[float, int]] = []
    sim.run(lambda s: log.append((s.t, s.counters.factorizations)))
    times = np.array([t for t, _ in log])
    new = np.diff([f for _, f in log])  # factorizations done by each step
    ends = times[1:]
    # refactorized: the jump step at 0, the first regular step and every step ending in
    # the ramp (t0, t1]; the spring is sampled at the step's end, so the step after t1
    # already has the final, held value and reuses the last matrix.
    expected = (ends == 0.0) | (np.arange(len(ends)) == 1) | ((ends > t0) & (ends <= t1))
    assert np.array_equal(new > 0, expected)
    assert int(new.sum()) == 2 + int(round((t1 - t0) / dt))


def test_no_mass_without_density_no_storage_without_branches():
    r = run_block(BlockParams(dt=1.0, t_end=5.0))
    sim = r["simulation"]
    assert sim.counters.mass_assemblies == 0 and not sim.solver.has_mass
    assert not hasattr(sim, "mass")
    assert len(sim.history.h) == 1  # the SLS has one branch
    kv = Simulation(block_scene(BlockParams(model="kv", dt=1.0, t_end=5.0)), MPI.COMM_WORLD)
    assert kv.history.h == [] and kv.history.h_pred is None
    el = Simulation(block_scene(BlockParams(dt=1.0, t_end=5.0),
                                material=kelvin_voigt(1.0, 1.0, 0.3)), MPI.COMM_WORLD)
    assert el.history.h == []
    dyn = run_block(BlockParams(dt=1.0, t_end=5.0), material=sls(0.1, 0.2, 2.0, 0.49),
                    density=1e-6)
    assert dyn["counters"]["mass_assemblies"] == 1
