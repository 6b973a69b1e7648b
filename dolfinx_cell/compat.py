"""Every difference between the supported dolfinx releases, in one place.

Debian 12 ships dolfinx 0.5.2 and Debian 13 ships dolfinx 0.9.0. The rest of the
package calls only the helpers below (and the parts of the dolfinx API that did not
change between the two releases), so that porting to a new release means editing this
module alone.

The helpers cover: function spaces (Lagrange, vector Lagrange, mixed, quadrature),
evaluation of UFL expressions at quadrature points and their scatter into quadrature
functions, gmsh-to-mesh conversion, point evaluation, PETSc vector access, element
interpolation points, the cell-to-dof map and the JIT cache folder.

Importing this module prepares the JIT cache (:mod:`dolfinx_cell.jit`): a default cache
folder that cannot be written is replaced by a temporary one, and FFCx's cache locks get
owner records so that a compile interrupted by a signal does not block later runs.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import basix
import dolfinx
import dolfinx.jit
import numpy as np
import ufl
from dolfinx import fem, geometry
from mpi4py import MPI

from . import jit

__all__ = [
    "DOLFINX_VERSION",
    "LEGACY",
    "cell_dofs",
    "create_mixed_space",
    "create_quadrature_space",
    "create_scalar_space",
    "create_vector_space",
    "eval_expression",
    "bb_tree",
    "eval_points",
    "geometry_nodes",
    "gmsh_session",
    "interpolation_points",
    "jit_cache_dir",
    "model_to_mesh",
    "num_cells_with_ghosts",
    "petsc_vec",
    "quadrature_points",
]

DOLFINX_VERSION: str = dolfinx.__version__
_major_minor = tuple(int(p) for p in DOLFINX_VERSION.split(".")[:2])
#: True on the dolfinx 0.5 API (Debian 12), False on 0.9 and later (Debian 13).
LEGACY: bool = _major_minor < (0, 7)


def _jit_defaults() -> dict:
    """dolfinx's table of default JIT options: name -> (value, description)."""
    if LEGACY:
        return dolfinx.jit.DOLFINX_DEFAULT_JIT_PARAMETERS
    return dolfinx.jit.DOLFINX_DEFAULT_JIT_OPTIONS


def jit_cache_dir() -> Path:
    """The folder compiled forms and expressions go to (options files included).

    ``$XDG_CACHE_HOME/fenics`` (default ``~/.cache/fenics``) unless a
    ``dolfinx_jit_parameters.json``/``dolfinx_jit_options.json`` names another, or a
    temporary folder when that one cannot be written (see :func:`dolfinx_cell.jit.plan_cache`).
    """
    options = dolfinx.jit.get_parameters() if LEGACY else dolfinx.jit.get_options()
    return Path(options["cache_dir"])


def _prepare_jit_cache() -> None:
    """Replace an unwritable default cache folder; guard FFCx's cache locks (once)."""
    defaults = _jit_defaults()
    value, doc = defaults["cache_dir"]
    plan = jit.plan_cache(Path(str(value)))
    if plan.folder is not None and plan.folder != plan.wanted:
        defaults["cache_dir"] = (plan.folder, doc)
    jit.install(plan)


_prepare_jit_cache()


def _cell_name(mesh: Any) -> str:
    return mesh.topology.cell_name() if not LEGACY else mesh.ufl_cell().cellname()


def create_scalar_space(mesh: Any, family: str, degree: int) -> Any:
    """Scalar finite-element space (``family`` is "Lagrange" or "DG")."""
    if LEGACY:
        return fem.FunctionSpace(mesh, ({"Lagrange": "CG"}.get(family, family), degree))
    return fem.functionspace(mesh, (family, degree))


def create_vector_space(mesh: Any, family: str, degree: int, dim: int = 2) -> Any:
    """Vector-valued finite-element space with ``dim`` components."""
    if LEGACY:
        return fem.VectorFunctionSpace(
            mesh, ({"Lagrange": "CG"}.get(family, family), degree), dim=dim
        )
    return fem.functionspace(mesh, (family, degree, (dim,)))


def create_mixed_space(mesh: Any, u_degree: int, p_degree: int, dim: int = 2) -> Any:
    """Taylor–Hood type mixed space: vector Lagrange ``u_degree`` x scalar Lagrange ``p_degree``."""
    if LEGACY:
        cell = mesh.ufl_cell()
        ve = ufl.VectorElement("Lagrange", cell, u_degree, dim=dim)
        pe = ufl.FiniteElement("Lagrange", cell, p_degree)
        return fem.FunctionSpace(mesh, ufl.MixedElement([ve, pe]))
    import basix.ufl as bu

    cell = _cell_name(mesh)
    ve = bu.element("Lagrange", cell, u_degree, shape=(dim,))
    pe = bu.element("Lagrange", cell, p_degree)
    return fem.functionspace(mesh, bu.mixed_element([ve, pe]))


def create_quadrature_space(mesh: Any, degree: int, shape: tuple[int, ...] = ()) -> Any:
    """Quadrature space of the given degree (default scheme), scalar or vector-valued.

    The points are those of :func:`quadrature_points` and of a ``dx`` measure built with
    ``metadata={"quadrature_degree": degree}``.
    """
    if LEGACY:
        cell = mesh.ufl_cell()
        if shape == ():
            el = ufl.FiniteElement("Quadrature", cell, degree, quad_scheme="default")
        else:
            (dim,) = shape
            el = ufl.VectorElement("Quadrature", cell, degree, dim=dim, quad_scheme="default")
        return fem.FunctionSpace(mesh, el)
    import basix.ufl as bu

    el = bu.quadrature_element(_cell_name(mesh), value_shape=shape, degree=degree)
    return fem.functionspace(mesh, el)


def quadrature_points(mesh: Any, degree: int) -> np.ndarray:
    """Reference-cell points of the default quadrature rule of ``degree``."""
    cell = getattr(basix.CellType, _cell_name(mesh))
    points, _ = basix.make_quadrature(cell, degree)
    return np.asarray(points)


def interpolation_points(V: Any) -> np.ndarray:
    """Reference interpolation points of the element of ``V``."""
    pts = V.element.interpolation_points
    return np.asarray(pts() if callable(pts) else pts)


def num_cells_with_ghosts(mesh: Any) -> int:
    """Number of local cells including ghosts."""
    imap = mesh.topology.index_map(mesh.topology.dim)
    return int(imap.size_local + imap.num_ghosts)


def cell_dofs(V: Any) -> np.ndarray:
    """Cell-to-(block)dof map as an array of shape (num_cells, dofs_per_cell)."""
    dl = V.dofmap.list
    if hasattr(dl, "array") and hasattr(dl, "links"):  # AdjacencyList (0.5)
        n = V.mesh.topology.index_map(V.mesh.topology.dim)
        return np.asarray(dl.array).reshape(n.size_local + n.num_ghosts, -1)
    return np.asarray(dl)


def compile_expression(expr: Any, points: np.ndarray) -> Any:
    """Compile a UFL expression for evaluation at reference ``points``."""
    return fem.Expression(expr, points)


def eval_expression(compiled: Any, mesh: Any, cells: np.ndarray | None = None) -> np.ndarray:
    """Evaluate a compiled expression on ``cells`` (default: all, ghosts included).

    Returns:
        Array of shape (num_cells, num_points * value_size).
    """
    if cells is None:
        cells = np.arange(num_cells_with_ghosts(mesh), dtype=np.int32)
    values = compiled.eval(cells) if LEGACY else compiled.eval(mesh, cells)
    return np.asarray(values).reshape(len(cells), -1)


def expression_evaluator(compiled: Any, mesh: Any, cells: np.ndarray) -> tuple[Any, np.ndarray]:
    """A no-argument callable that re-evaluates ``compiled`` on ``cells`` into one buffer.

    The buffer is allocated once by a first ``Expression.eval`` and then passed back as its
    ``values`` argument, so a per-step evaluation allocates nothing.

    Returns:
        (callable, buffer), the buffer viewed with shape (num_cells, num_points * value_size).
    """
    cells = np.ascontiguousarray(cells, dtype=np.int32)
    if LEGACY:
        out = compiled.eval(cells)
        return (lambda: compiled.eval(cells, out)), out.reshape(len(cells), -1)
    out = compiled.eval(mesh, cells)
    return (lambda: compiled.eval(mesh, cells, out)), out.reshape(len(cells), -1)


def model_to_mesh(model: Any, comm: MPI.Comm, rank: int, gdim: int) -> tuple[Any, Any, Any]:
    """Convert the gmsh model held on ``rank`` into a distributed mesh.

    Returns:
        (mesh, cell_tags, facet_tags).
    """
    from dolfinx.io import gmshio

    out = gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    if hasattr(out, "mesh"):  # MeshData (0.10 and later)
        return out.mesh, out.cell_tags, out.facet_tags
    return out[0], out[1], out[2]


@contextlib.contextmanager
def gmsh_session() -> Iterator[Any]:
    """Import gmsh and keep it initialised for the block (gmsh 4.8 to 4.13).

    gmsh 4.8 (Debian 12) has no ``isInitialized`` and no ``interruptible`` option, so
    this helper initialises unconditionally unless a newer gmsh says it already is.

    The SIGINT handler in force stays in force through the block: gmsh 4.8 resets SIGINT to
    the default (the process dies at once, with no message and no cleanup) when it is first
    imported, and restores the handler of that first import in ``finalize``; gmsh 4.13
    does the same unless ``interruptible=False``. A signal during meshing is therefore
    handled like one at any other time, once gmsh returns (seconds at the mesh limit).
    """
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    handler = signal.getsignal(signal.SIGINT) if main else None

    def keep_handler() -> None:
        if handler is not None and signal.getsignal(signal.SIGINT) is not handler:
            signal.signal(signal.SIGINT, handler)

    import gmsh

    already = bool(gmsh.isInitialized()) if hasattr(gmsh, "isInitialized") else False
    if not already:
        try:
            gmsh.initialize(interruptible=False)
        except TypeError:
            gmsh.initialize()
    keep_handler()
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        yield gmsh
    finally:
        if not already:
            gmsh.finalize()
        keep_handler()


def petsc_vec(u: Any) -> Any:
    """The PETSc vector that wraps the dofs of Function ``u``."""
    return u.vector if LEGACY else u.x.petsc_vec


def bb_tree(mesh: Any) -> Any:
    """Bounding-box tree of the mesh's cells (build once, reuse for point evaluation)."""
    tdim = mesh.topology.dim
    if LEGACY:
        return geometry.BoundingBoxTree(mesh, tdim)
    return geometry.bb_tree(mesh, tdim)


def eval_points(u: Any, points: np.ndarray, tree: Any = None) -> np.ndarray:
    """Evaluate Function ``u`` at physical ``points`` (shape (m, 2) or (m, 3)), on every rank.

    Each point is evaluated on the lowest rank that owns a cell containing it and the
    result is shared, so every rank returns the same array of shape (m, value_size).
    Points that lie in no cell give NaN.
    """
    mesh = u.function_space.mesh
    comm = mesh.comm
    pts = np.zeros((len(points), 3))
    pts[:, : np.asarray(points).shape[1]] = points
    tree = bb_tree(mesh) if tree is None else tree
    if LEGACY:
        cand = geometry.compute_collisions(tree, pts)
    else:
        cand = geometry.compute_collisions_points(tree, pts)
    cells = geometry.compute_colliding_cells(mesh, cand, pts)
    n_owned = mesh.topology.index_map(mesh.topology.dim).size_local
    vs = int(np.prod(u.ufl_shape)) if u.ufl_shape else 1
    local = np.full((len(pts), vs), np.nan)
    found = np.zeros(len(pts), dtype=np.int32)
    for i in range(len(pts)):
        links = cells.links(i)
        links = links[links < n_owned]
        if len(links) > 0:
            local[i] = np.asarray(u.eval(pts[i], links[:1])).reshape(vs)
            found[i] = 1
    # Lowest rank that found each point provides its value.
    owner_key = np.where(found == 1, comm.rank, comm.size).astype(np.int32)
    owner = np.empty_like(owner_key)
    comm.Allreduce(owner_key, owner, op=MPI.MIN)
    mine = np.where(owner == comm.rank, 1.0, 0.0)[:, None]
    contrib = np.where(mine > 0, local, 0.0)
    total = np.empty_like(contrib)
    comm.Allreduce(contrib, total, op=MPI.SUM)
    total[owner == comm.size] = np.nan
    return total


def geometry_nodes(mesh: Any) -> np.ndarray:
    """Cell-to-geometry-node map as an array of shape (num_cells, nodes_per_cell)."""
    dm = mesh.geometry.dofmap
    if hasattr(dm, "array") and hasattr(dm, "links"):  # AdjacencyList (0.5)
        return np.asarray(dm.array).reshape(num_cells_with_ghosts(mesh), -1)
    return np.asarray(dm)
