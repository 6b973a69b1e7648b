"""The scene contract: what a scene module provides, and the registry of scenes.

A scene is one module. The command line (``python -m dolfinx_cell <scene>``), ``fit`` and
the tangent sensitivities of fits learn what it offers from the names below, through
:func:`load` / :func:`offer`, and from nothing else; ``docs/scenes.md`` has a complete
example. Registering a scene is one line of :data:`SCENES` (or :func:`register` for a
module outside the package).

**To run** (``python -m dolfinx_cell <scene>``):

``Params``
    its parameters: a frozen dataclass, best made with
    :func:`~dolfinx_cell.param_groups.parameters`, with a default for every field and
    the units in each field's comment (the options and their help are generated from it,
    :mod:`dolfinx_cell.params`). The shared groups of
    :mod:`dolfinx_cell.scene.parameters` (mesh, time stepping, contact, kinematics) nest
    in it with :func:`~dolfinx_cell.param_groups.group` and check themselves; its own
    ``validate()`` keeps the rules that span several fields.
``scene(params) -> Scene``
    the experiment (:class:`~dolfinx_cell.scene.Scene`).
``observers(params) -> list``
    fresh observers (:data:`dolfinx_cell.runner.Observer`: ``obs(sim) -> dict`` of
    scalars, optionally ``start(sim)`` and ``stop(row)``) whose rows make the record.
``REPORT`` (recommended)
    ``((result key, label, unit), ...)``: what the command line prints
    (:mod:`dolfinx_cell.io.report`).

Optional: ``summarize(params, record) -> dict`` (the summary, ``<scene>.json`` and
``--json``; default :func:`default_summary`: the last row's values, ``series`` and
``params``); ``SERIES`` (summary keys ``--json`` prints only with ``--series``; default
``("series",)`` with the default summary); ``FLAGS`` (field -> option, where it is not
``--field-name``); ``xdmf_fields(params) -> {name: callable(sim)}`` (fields written
beside the displacement); ``figures(params, record, folder, stem)`` (figures beside the
files); ``run(params, out=None, comm=COMM_WORLD) -> dict``, which replaces the run
derived from the names above (:meth:`Offer.run`).

**To be fitted** (``python -m dolfinx_cell fit <scene>``): ``OBSERVABLES``, the record's
columns that data may hold (the first is the default). ``simulate(params, grid=None,
comm=COMM_WORLD, previous=None, extra=()) -> Record`` replaces the derived one
(:meth:`Offer.simulate`).

**Spatial accuracy** (:mod:`dolfinx_cell.space_error`, ``--tol``): ``SPACE_OBSERVABLES``,
the summary's values whose spatial error a run estimates; ``adapt_observable(params) ->
(column, "peak" | "end", (r, z) | None)``, the record's column whose decisive state a
mesh adapted to the run's error is refined for (it needs ``simulate`` with ``extra``;
without it ``--tol`` refines the mesh uniformly); ``decisive_end(params, summary) ->
Params | None``, a run that ends once those values are decided (the estimate's
companion stops there); ``TOL_MESH = ("adapted" | "uniform", why)``, how ``--tol``
refines the mesh by default (adapted).

**Tangent sensitivities** (material parameters of a quasistatic scene without contact,
:mod:`dolfinx_cell.fitting.tangent`): ``TANGENT_FIELDS``, the parameters that change
only the material, and ``linear_observable(params, name) -> (sim, u) -> float``, the
observable as a function linear in a displacement ``u``; ``material_of(params)``
replaces the default ``scene(params).material``.

A scene whose run stops early (an observer's ``stop``) raises
:class:`~dolfinx_cell.errors.ValidityStop` from the derived ``run`` and ``simulate``
(the command line: exit 1, files complete up to the stop).

Import-light: the scene modules are imported only when asked for.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, is_dataclass
from typing import Any, Protocol

__all__ = ["SCENES", "Offer", "SceneContract", "SceneUnavailable", "default_summary",
           "fittable_scenes", "load", "offer", "register"]

#: scene name -> (module, one-line description); modules are imported when asked for
SCENES: dict[str, tuple[str, str]] = {
    "sphere": ("dolfinx_cell.scenes.sphere", "elastic sphere under σ0 cosⁿθ (Appendix 1)"),
    "block": ("dolfinx_cell.scenes.block", "viscoelastic block creep benchmark (sect. 3.2.5)"),
    "stretcher": ("dolfinx_cell.scenes.stretcher", "optical stretcher, fibroblasts (ch. 4)"),
    "pipette": ("dolfinx_cell.scenes.pipette", "tapered micropipette, neutrophil (ch. 5)"),
    "compression": ("dolfinx_cell.scenes.compression",
                    "cell pressed between rigid parallel plates (moving walls)"),
    "indentation": ("dolfinx_cell.scenes.indentation", "AFM: a bead or a cone pushed into a cell"),
    "aspiration": ("dolfinx_cell.scenes.aspiration", "a cell sucked into a straight pipette"),
}


class SceneUnavailable(ValueError):
    """A scene that is not registered, or whose module is missing or breaks the contract."""


class SceneContract(Protocol):
    """The names a scene module provides (see the module docstring); the optional ones
    are listed there. This class documents the layout for type checkers; a scene module
    does not subclass it."""

    Params: type
    REPORT: tuple[tuple[str, str, str], ...]

    def scene(self, params: Any) -> Any:
        """The experiment of ``params``."""

    def observers(self, params: Any) -> Sequence[Any]:
        """Fresh observers of a run of ``params``."""


def register(name: str, module: str, description: str) -> None:
    """Register a scene module (e.g. one of a user's own package) under ``name``.

    Raises:
        ValueError: ``name`` is taken by another module or is not a command-line word.
    """
    if not name or not name.replace("_", "").replace("-", "").isalnum() or name == "fit":
        raise ValueError(f"a scene name is one word (letters, digits, - and _), not 'fit', "
                         f"got {name!r}")
    if name in SCENES and SCENES[name][0] != module:
        raise ValueError(f"scene {name!r} is already registered for {SCENES[name][0]}")
    SCENES[name] = (module, description)


def default_summary(params: Any, record: Any) -> dict[str, Any]:
    """The summary of a scene without ``summarize``: the last row's values, every row as
    ``series`` and the flat parameters as ``params``."""
    from ..param_groups import flat_dict

    last = dict(record.rows[-1]) if record.rows else {}
    return {**last, "series": list(record.rows), "params": flat_dict(params)}


@dataclass(frozen=True)
class Offer:
    """What one scene module offers, with the contract's defaults filled in."""

    name: str  # the scene's name (registered, or the module's last name)
    module: Any  # the scene module
    description: str = ""  # the one-line description of the registry

    @property
    def Params(self) -> type:  # noqa: N802 (the contract's name)
        return self.module.Params

    @property
    def report(self) -> tuple[tuple[str, str, str], ...]:
        return tuple(getattr(self.module, "REPORT", ()))

    @property
    def series(self) -> tuple[str, ...]:
        if hasattr(self.module, "SERIES"):
            return tuple(self.module.SERIES)
        own = hasattr(self.module, "run") or hasattr(self.module, "summarize")
        return () if own else ("series",)

    @property
    def flags(self) -> Mapping[str, str]:
        return dict(getattr(self.module, "FLAGS", {}))

    @property
    def observables(self) -> tuple[str, ...]:
        return tuple(getattr(self.module, "OBSERVABLES", ()))

    @property
    def space_observables(self) -> tuple[str, ...]:
        """The summary's values whose spatial error a run estimates
        (:mod:`dolfinx_cell.space_error`; empty: none)."""
        return tuple(getattr(self.module, "SPACE_OBSERVABLES", ()))

    @property
    def tol_mesh(self) -> tuple[str, str | None]:
        """How ``--tol`` refines the scene's mesh by default, and why: the scene's
        ``TOL_MESH = ("adapted" | "uniform", why)``; default adapted."""
        way, why = getattr(self.module, "TOL_MESH", ("adapted", None))
        if way not in ("adapted", "uniform"):
            raise SceneUnavailable(f"scene '{self.name}': TOL_MESH must be adapted or "
                                   f"uniform, got {way!r}")
        return str(way), why

    def decisive_end(self, params: Any, summary: dict[str, Any]) -> Any:
        """The parameters of a run of ``params`` that ends once the spatial observables
        of a run with ``summary`` are decided, from the scene's ``decisive_end(params,
        summary)``; None: at t_end (or the scene does not say)."""
        own = getattr(self.module, "decisive_end", None)
        return own(params, summary) if callable(own) else None

    def adapt_observable(self, params: Any) -> tuple[str, str, Any] | None:
        """What a mesh adapted to the run's error (``--tol``) is refined for: the record's
        column, its decisive state (``peak`` or ``end``) and the (r, z) where it is read
        (None: a resultant), from the scene's ``adapt_observable(params)``; None: the
        scene offers none, and ``--tol`` refines its mesh uniformly."""
        own = getattr(self.module, "adapt_observable", None)
        if not callable(own):
            return None
        column, at, near = own(params)
        return str(column), str(at), near

    @property
    def fittable(self) -> bool:
        """Whether ``fit`` is offered: it declares observables and can be simulated."""
        return bool(self.observables) and (callable(getattr(self.module, "simulate", None))
                                            or self._derivable)

    @property
    def tangent_fields(self) -> tuple[str, ...]:
        """The parameters with tangent-linear sensitivities (empty: none)."""
        if not callable(getattr(self.module, "linear_observable", None)):
            return ()
        return tuple(getattr(self.module, "TANGENT_FIELDS", ()))

    @property
    def _derivable(self) -> bool:
        return callable(getattr(self.module, "scene", None)) and callable(
            getattr(self.module, "observers", None))

    def check(self) -> Offer:
        """Raise :class:`SceneUnavailable` if the module cannot be run (no ``Params``, or
        neither ``run`` nor ``scene`` and ``observers``)."""
        mod, where = self.module, getattr(self.module, "__name__", repr(self.module))
        missing = [] if is_dataclass(getattr(mod, "Params", None)) else ["Params"]
        if not (callable(getattr(mod, "run", None)) or self._derivable):
            missing.append("run (nor scene and observers)")
        if missing:
            raise SceneUnavailable(f"scene '{self.name}' is not available: {where} has no "
                                   f"{' and no '.join(missing)}")
        return self

    def run(self, params: Any, out: Any = None, comm: Any = None) -> dict[str, Any]:
        """Run the scene for ``params`` and return its summary (files in ``out``).

        Raises:
            ValidityStop: the run stopped early (its files are complete up to the stop).
        """
        from mpi4py import MPI

        comm = MPI.COMM_WORLD if comm is None else comm
        own = getattr(self.module, "run", None)
        if callable(own):
            return own(params, out, comm)
        from .. import runner
        from ..errors import ValidityStop

        mod = self.module
        summarize = getattr(mod, "summarize", None)
        xdmf = getattr(mod, "xdmf_fields", None)
        figures: Callable[..., None] | None = getattr(mod, "figures", None)
        rec = runner.run(
            mod.scene(params), list(mod.observers(params)), out, comm,
            fields=None if xdmf is None else xdmf(params),
            summarize=lambda r: (summarize or default_summary)(params, r),
            finish=None if figures is None else (
                lambda r, folder, stem: figures(params, r, folder, stem)))
        if rec.stopped is not None:
            raise ValidityStop(rec.stopped, rec.summary)
        return rec.summary

    def simulate(self, params: Any, grid: Any = None, comm: Any = None, previous: Any = None,
                 extra: Sequence[Any] = ()) -> Any:
        """The record of a run of ``params`` on ``grid`` (default: the scene's own), with no
        files; the mesh of the ``previous`` simulation is reused when the geometry is the
        same, and ``extra`` observers are added (what a fit evaluates).

        Raises:
            SceneUnavailable: the scene cannot be simulated.
            ValidityStop: the run stopped early.
        """
        from mpi4py import MPI

        comm = MPI.COMM_WORLD if comm is None else comm
        own = getattr(self.module, "simulate", None)
        if callable(own):
            if extra:
                return own(params, grid, comm, previous, extra=tuple(extra))
            return own(params, grid, comm, previous)
        if not self._derivable:
            raise SceneUnavailable(f"scene '{self.name}' cannot be simulated: it has no "
                                   "simulate, nor scene and observers")
        import dataclasses

        from .. import runner
        from ..errors import ValidityStop
        from ..scene import Outputs

        scene = dataclasses.replace(self.module.scene(params), outputs=Outputs(xdmf=False))
        rec = runner.rerun(scene, [*self.module.observers(params), *extra], grid, comm,
                           previous)
        if rec.stopped is not None:
            raise ValidityStop(rec.stopped, rec.summary)
        return rec

    def material_of(self, params: Any) -> Any:
        """The scene's material law for ``params`` (what the tangent differentiates)."""
        own = getattr(self.module, "material_of", None)
        return own(params) if callable(own) else self.module.scene(params).material

    def linear_observable(self, params: Any, name: str) -> Callable[[Any, Any], float]:
        """``(sim, u) -> value`` of the observable ``name``, linear in ``u``."""
        return self.module.linear_observable(params, name)


def offer(module: Any, name: str | None = None) -> Offer:
    """What the scene ``module`` offers (an :class:`Offer` passes through)."""
    if isinstance(module, Offer):
        return module
    if name is None:
        mod_name = getattr(module, "__name__", "")
        found = [k for k, (m, _) in SCENES.items() if m == mod_name]
        name = found[0] if found else mod_name.rsplit(".", 1)[-1]
    return Offer(name, module, SCENES.get(name, ("", ""))[1])


def load(name: str) -> Offer:
    """The registered scene ``name``, its module imported and checked.

    Raises:
        SceneUnavailable: not registered, its module is missing, or it breaks the contract.
    """
    if name not in SCENES:
        raise SceneUnavailable(f"no such scene {name!r}; one of: {', '.join(SCENES)}")
    module, description = SCENES[name]
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            raise SceneUnavailable(
                f"scene '{name}' is not available: module {module} is missing") from None
        raise
    return Offer(name, mod, description).check()


def fittable_scenes() -> list[str]:
    """The registered scenes that ``fit`` offers (each module is imported)."""
    out = []
    for name in SCENES:
        try:
            if load(name).fittable:
                out.append(name)
        except SceneUnavailable:
            continue
    return out
