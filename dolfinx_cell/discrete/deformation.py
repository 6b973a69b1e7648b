"""Validity measures of a small-strain (axisymmetric) displacement, for any Simulation.

Linear strain differs from Green–Lagrange strain by ~|ε|/2 relatively, so a strain limit
(e.g. 0.1, ~5 %) marks where the small-strain model stops being trustworthy. Beyond it the
results are still computed but flagged; a folded (inverted) deformed mesh, det(I + ∇u) ≤ 0,
is outside any model and a scene stops its run with :class:`ValidityStop`.

* :class:`Deformation`: largest principal strain magnitude and J = det(I + ∇u) of the
  current displacement at quadrature points (per owned cell and global, reduced over ranks).
* :class:`StrainWatch`: running maximum of the strain and the first time it exceeded a limit.
* :func:`inversion`: why the deformed body is inverted (J ≤ 0, or a length ≤ 0), or None.
* :class:`ValidityStop`: the exception that carries the result so far.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import ufl
from mpi4py import MPI

from .. import compat
from ..errors import ValidityStop

__all__ = ["Deformation", "StrainWatch", "ValidityStop", "inversion"]


class Deformation:
    """Strain magnitude and Jacobian of the current displacement at the quadrature points.

    ``max |ε_i|`` over the principal strains of the scene's strain measure
    (``sim.kin.strain``): the in-plane pair (m ± ρ of the rr-zz-rz block) and the hoop
    strain. J = det F of its deformation gradient (``sim.kin.deformation_gradient``),
    (in-plane determinant)·F_θθ; J ≤ 0 means the deformed mesh folded.
    The expression is compiled once; :meth:`evaluate` reads the live ``sim.u``.

    Args:
        sim: any :class:`~dolfinx_cell.discrete.problem.Simulation` (uses ``u``, ``mesh``,
            ``comm``).
        degree: quadrature degree of the evaluation points.
    """

    def __init__(self, sim: Any, degree: int = 4):
        # the strain measure and F come from the scene's kinematics (sim.kin)
        e, F = sim.kin.strain(sim.u), sim.kin.deformation_gradient(sim.u)
        m, d, c = 0.5 * (e[0, 0] + e[1, 1]), 0.5 * (e[0, 0] - e[1, 1]), e[0, 1]
        e_max = ufl.max_value(abs(m) + ufl.sqrt(d * d + c * c), abs(e[2, 2]))
        J = (F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0]) * F[2, 2]
        self.mesh, self.comm = sim.mesh, sim.comm
        self._expr = compat.compile_expression(ufl.as_vector([e_max, J]),
                                               compat.quadrature_points(sim.mesh, degree))
        n = sim.mesh.topology.index_map(sim.mesh.topology.dim).size_local
        self._cells = np.arange(n, dtype=np.int32)

    def evaluate(self) -> tuple[np.ndarray, float, float]:
        """Evaluate at the current displacement.

        Returns:
            (max strain per owned cell, global max strain, global min J).
        """
        v = compat.eval_expression(self._expr, self.mesh, self._cells).reshape(
            len(self._cells), -1, 2)
        cell = v[:, :, 0].max(axis=1) if len(v) else np.zeros(0)
        e = self.comm.allreduce(float(cell.max(initial=0.0)), op=MPI.MAX)
        j = self.comm.allreduce(float(v[:, :, 1].min(initial=np.inf)), op=MPI.MIN)
        return cell, e, j


class StrainWatch:
    """Running maximum of the strain and the first time it exceeded ``limit``.

    Args:
        limit: the small-strain limit on max principal |ε| (> 0).

    Attributes:
        max_strain: largest strain seen so far.
        exceeded_at: first time the strain exceeded ``limit`` (None: never).
    """

    def __init__(self, limit: float):
        if not (math.isfinite(limit) and limit > 0):
            raise ValueError(f"strain_limit must be > 0, got strain_limit={limit}")
        self.limit = limit
        self.max_strain = 0.0
        self.exceeded_at: float | None = None

    def update(self, t: float, strain: float) -> None:
        """Record the global max ``strain`` at time ``t``."""
        self.max_strain = max(self.max_strain, strain)
        if self.exceeded_at is None and strain > self.limit:
            self.exceeded_at = float(t)

    @property
    def valid(self) -> bool:
        """True while the limit has never been exceeded."""
        return self.exceeded_at is None


def inversion(min_jacobian: float, length: float | None = None) -> str | None:
    """Why the deformed cell is inverted, as a sentence (None: it is not).

    Args:
        min_jacobian: global minimum of det(I + ∇u) (from :meth:`Deformation.evaluate`).
        length: optional deformed length D (µm) of the body, which must stay > 0.
    """
    if not (min_jacobian <= 0.0 or (length is not None and length <= 0.0)):
        return None
    d = "" if length is None else f"D = {length:.3g} µm, "
    return f"the cell inverted ({d}min det(I + grad u) = {min_jacobian:.3g})"
