"""Function spaces and quadrature-point fields.

Internal variables and spatially varying material parameters live in quadrature
spaces whose degree matches the ``dx`` measure that integrates them. A
:class:`QuadratureField` pairs such a Function with a compiled expression cache, so that
``field.assign(expr)`` samples any UFL expression exactly at the integration points
(the route also works on dolfinx 0.5, which cannot interpolate into quadrature spaces).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ufl
from dolfinx import fem

from .. import compat

__all__ = ["QuadratureField", "QuadratureRule"]


@dataclass
class QuadratureRule:
    """One quadrature degree shared by the ``dx`` measure and every quadrature field."""

    mesh: Any  # dolfinx mesh
    degree: int  # polynomial degree integrated exactly on the reference cell
    _points: np.ndarray | None = field(default=None, init=False, repr=False)
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    @property
    def points(self) -> np.ndarray:
        """Reference quadrature points."""
        if self._points is None:
            self._points = compat.quadrature_points(self.mesh, self.degree)
        return self._points

    def measure(self, subdomain_data: Any = None) -> ufl.Measure:
        """The ``dx`` measure with this rule's degree."""
        return ufl.Measure(
            "dx",
            domain=self.mesh,
            subdomain_data=subdomain_data,
            metadata={"quadrature_degree": self.degree, "quadrature_rule": "default"},
        )

    def space(self, shape: tuple[int, ...] = ()) -> Any:
        """Quadrature function space with values of ``shape`` (cached per shape)."""
        key = ("space", shape)
        if key not in self._cache:
            self._cache[key] = compat.create_quadrature_space(self.mesh, self.degree, shape)
        return self._cache[key]

    def evaluate(self, expr: Any) -> np.ndarray:
        """Values of a UFL expression at every quadrature point of every local cell.

        Returns:
            Array of shape (num_cells_with_ghosts * num_points, value_size).
        """
        compiled = compat.compile_expression(expr, self.points)
        vs = int(np.prod(expr.ufl_shape)) if expr.ufl_shape else 1
        return compat.eval_expression(compiled, self.mesh).reshape(-1, vs)

    def compile(self, expr: Any) -> Any:
        """Compile ``expr`` once; the result, called, returns :meth:`evaluate`'s array."""
        compiled = compat.compile_expression(expr, self.points)
        vs = int(np.prod(expr.ufl_shape)) if expr.ufl_shape else 1
        return lambda: compat.eval_expression(compiled, self.mesh).reshape(-1, vs)

    def field(self, shape: tuple[int, ...] = (), name: str = "q") -> QuadratureField:
        """A new zero-valued quadrature field."""
        return QuadratureField(self, shape, name)


class QuadratureField:
    """A Function in a quadrature space, viewed as an array (points x components).

    ``values`` is a writable view ordered like :meth:`QuadratureRule.evaluate`, i.e. cell
    by cell and point by point, ghost cells included, so updates computed there need no
    communication.
    """

    def __init__(self, rule: QuadratureRule, shape: tuple[int, ...] = (), name: str = "q"):
        self.rule = rule
        self.shape = shape
        self.function = fem.Function(rule.space(shape), name=name)
        V = self.function.function_space
        bs = V.dofmap.index_map_bs
        self._vs = int(np.prod(shape)) if shape else 1
        dofs = compat.cell_dofs(V).reshape(-1)
        if bs == self._vs:
            self._index = dofs
        else:  # unblocked layout: one dof per component
            self._index = dofs.reshape(-1, self._vs)
        self._bs = bs

    @property
    def num_points(self) -> int:
        """Number of quadrature points (rows of :attr:`values`), without copying."""
        return int(self._index.shape[0])

    @property
    def values(self) -> np.ndarray:
        """Copy of the values, shape (num_points_total, value_size)."""
        arr = self.function.x.array
        if self._bs == self._vs:
            return arr.reshape(-1, self._bs)[self._index].copy()
        return arr[self._index].copy()

    def inplace_view(self) -> np.ndarray | None:
        """A writable (points, components) view of the Function's own array, or None.

        The view exists when the cell-by-cell point order of :attr:`values` is the dof
        order itself (the usual layout of a quadrature space); writing into it then
        updates the Function with no copy.
        """
        arr = self.function.x.array
        n = len(arr) // self._vs
        idx = self._index
        if self._bs == self._vs and idx.ndim == 1 and len(idx) == n and np.array_equal(
                idx, np.arange(n)):
            return arr.reshape(n, self._vs)
        return None

    def set_values(self, values: np.ndarray) -> None:
        """Overwrite all values from an array shaped like :attr:`values`."""
        values = np.asarray(values, dtype=self.function.x.array.dtype).reshape(-1, self._vs)
        arr = self.function.x.array
        if self._bs == self._vs:
            view = arr.reshape(-1, self._bs)
            view[self._index] = values
        else:
            arr[self._index] = values
