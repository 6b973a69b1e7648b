"""Adapted sizes for the builders: a size field in place of ``h`` and ``h_surface``.

A :class:`SizeMap` is a size field given on triangles (an earlier mesh, with a skirt of
triangles beyond its boundary so that the curved boundary lies inside it), made by
:mod:`dolfinx_cell.adapt`. A spec's ``size_map`` field, or, for every
:func:`~dolfinx_cell.meshes.build` inside ``with adapted(size_map):``, that one, replaces
the spec's sizes; gmsh reads it as a background view (a ``PostView`` field, evaluated in
gmsh: no Python per point). The context is how a size field reaches a scene's mesh with
the scene's code untouched. Without either, the builders do what they always did.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from .sizes import MAX_CELLS_ENV, max_cells

__all__ = ["SizeMap", "adapted", "background_view", "with_map"]


@dataclass(frozen=True, eq=False)
class SizeMap:
    """A mesh size field, linear on triangles that cover the body. Equal only to itself:
    a spec holding one compares and hashes by its identity."""

    points: np.ndarray  # (m, 2) the triangles' corners
    triangles: np.ndarray  # (k, 3) indices into points
    sizes: np.ndarray  # (m,) the size at each corner, > 0
    cells: float  # the estimated number of cells of a mesh of this size field

    def scaled(self, factor: float) -> SizeMap:
        """The field with every size times ``factor`` (about factor⁻² times the cells)."""
        return SizeMap(self.points, self.triangles, factor * self.sizes,
                       self.cells / factor**2)


_ACTIVE: contextvars.ContextVar[SizeMap | None] = contextvars.ContextVar("size_map",
                                                                        default=None)


@contextlib.contextmanager
def adapted(size_map: SizeMap | None) -> Iterator[None]:
    """Within the block, every build meshes with ``size_map`` (None: unchanged)."""
    token = _ACTIVE.set(size_map)
    try:
        yield
    finally:
        _ACTIVE.reset(token)


def with_map(spec: Any) -> Any:
    """``spec`` with the size field of an enclosing :func:`adapted` (its own first).

    Raises:
        ValueError: the field asks for more cells than the limit (one line).
    """
    active = _ACTIVE.get()
    if spec.size_map is None and active is not None:
        spec = dataclasses.replace(spec, size_map=active)
    m = spec.size_map
    if m is not None and m.cells > max_cells():
        raise ValueError(f"the adapted size field asks for about {round(m.cells)} mesh cells, "
                         f"more than the limit of {max_cells()}: ask for less accuracy, or "
                         f"set {MAX_CELLS_ENV} to raise the limit")
    return spec


def background_view(gmsh: Any, size_map: SizeMap) -> int:
    """Make ``size_map`` gmsh's background size (rank 0, model tagged); the view's tag
    (remove it after meshing)."""
    view = gmsh.view.add("size_map")
    tri = size_map.triangles
    xy, s = size_map.points[tri], size_map.sizes[tri]  # (k, 3, 2), (k, 3)
    data = np.concatenate([xy[:, :, 0], xy[:, :, 1], np.zeros_like(s), s], axis=1)
    gmsh.view.addListData(view, "ST", len(tri), data.ravel().tolist())
    fld = gmsh.model.mesh.field.add("PostView")
    gmsh.model.mesh.field.setNumber(fld, "ViewTag", view)
    gmsh.model.mesh.field.setAsBackgroundMesh(fld)
    gmsh.option.setNumber("Mesh.CharacteristicLengthMax", float(np.max(size_map.sizes)))
    return view
