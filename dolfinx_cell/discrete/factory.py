"""Build the simulation a scene calls for: the one place that chooses the solver.

A scene says what acts on the body; :func:`make_simulation` builds only the effects it
contains:

=====================================  ==================================================
the scene has                          the simulation is
=====================================  ==================================================
nothing special                        :class:`~dolfinx_cell.discrete.problem.Simulation`
                                       (quasistatic; no mass matrix, no contact)
``density > 0``                        :class:`~dolfinx_cell.discrete.dynamics.NewmarkSimulation`
                                       (adds the mass matrix)
``discretization.formulation="mixed"`` :class:`~dolfinx_cell.discrete.mixed.MixedSimulation`
                                       (Taylor–Hood u–p, elastic laws)
``kinematics="updated"``               :class:`~.updated.UpdatedMeshSimulation`
``kinematics="updated"`` + obstacles   :class:`~.updated.UpdatedContactSimulation`
                                       (the thesis's moving-mesh scheme, an emulation)
``kinematics="finite-strain"``         :class:`~.nonlinear.NonlinearSimulation`
                                       (total Lagrangian, Newton in every step)
finite strain and obstacles            :class:`~.finite_contact.FiniteContactSimulation`
                                       (multipliers' active set inside Newton), or
                                       ``FinitePenaltySimulation`` (penalty)
obstacles, ``contact.method="lagrange"`` :class:`~dolfinx_cell.discrete.contact.ContactSimulation`
obstacles, ``contact.method="penalty"``  :class:`~dolfinx_cell.discrete.penalty.PenaltySimulation`
=====================================  ==================================================

Combinations that no solver implements yet are refused with a one-line ValueError before
any mesh is built: inertia with contact, mixed elements with inertia or contact, finite
strain with inertia or mixed elements, and any third effect added to finite strain with
contact. Finite strain with contact is implemented (the row above). The updated mesh
takes quasistatic scenes on fixed steps only, with contact by multipliers and no
parallel dashpot.
"""

from __future__ import annotations

from typing import Any

from mpi4py import MPI

from ..scene import Scene

__all__ = ["make_simulation", "simulation_class"]


def simulation_class(scene: Scene) -> type:
    """The simulation class for ``scene`` (see the module docstring).

    Raises:
        ValueError: the scene combines effects that no solver implements.
    """
    mixed = scene.discretization.formulation == "mixed"
    inertia = scene.density > 0
    contact = bool(scene.obstacles)
    finite = scene.discretization.kinematics != "small-strain"
    updated = scene.discretization.kinematics == "updated"
    effects = [name for name, on in (("inertia", inertia), ("contact", contact),
                                     ("the mixed formulation", mixed),
                                     (f"{scene.discretization.kinematics} kinematics", finite))
               if on]
    if updated:
        lagrange = scene.contact is None or scene.contact.method == "lagrange"
        if len(effects) - contact > 1 or scene.material.has_dashpot or not lagrange:
            raise ValueError(f"scene {scene.name!r}: kinematics='updated' (the thesis's scheme) "
                             "supports quasistatic scenes, contact by multipliers and laws "
                             "without a parallel dashpot (the thesis emulates one by a stiff "
                             "Maxwell branch)")
        if scene.time is None or scene.time.adaptive:
            raise ValueError(f"scene {scene.name!r}: kinematics='updated' moves the mesh in "
                             "every step and runs on fixed steps; give dt instead of rtol")
        from .updated import UpdatedContactSimulation, UpdatedMeshSimulation

        return UpdatedContactSimulation if contact else UpdatedMeshSimulation
    if finite and contact and len(effects) == 2:
        from .finite_contact import FiniteContactSimulation, FinitePenaltySimulation

        if scene.contact is not None and scene.contact.method == "penalty":
            return FinitePenaltySimulation
        return FiniteContactSimulation
    if len(effects) > 1:
        raise ValueError(f"scene {scene.name!r}: {' with '.join(effects)} is not implemented "
                         "(choose one)")
    if inertia:
        from .dynamics import NewmarkSimulation

        return NewmarkSimulation
    if mixed:
        from .mixed import MixedSimulation

        return MixedSimulation
    if finite:
        from .nonlinear import NonlinearSimulation

        return NonlinearSimulation
    if contact:
        if scene.contact is not None and scene.contact.method == "penalty":
            from .penalty import PenaltySimulation

            return PenaltySimulation
        from .contact import ContactSimulation

        return ContactSimulation
    from .problem import Simulation

    return Simulation


def make_simulation(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, body: Any = None) -> Any:
    """Build the simulation of ``scene`` (validated when it was built).

    Args:
        scene: the experiment description.
        comm: MPI communicator.
        body: a prebuilt :class:`~dolfinx_cell.meshes.TaggedMesh` to reuse (else built
            from ``scene.geometry``).
    """
    return simulation_class(scene)(scene, comm, body)
