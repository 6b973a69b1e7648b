"""The layers look only down: every import between two folders (or top-level modules) of
the package goes from a higher layer to a lower one.

A *unit* is a folder of ``dolfinx_cell/`` (``scene``, ``discrete``, …), the mesh builders
(the top-level folder ``meshes/``, installed as ``dolfinx_cell.meshes``), or one top-level
module (``compat``, ``runner``, ``cli``, …; the package's ``__init__`` is ``dolfinx_cell``).
:data:`LAYERS` lists them bottom to top; a unit may import its own modules and those of
units in lower layers, nothing in its own layer or above. Imports are read with ``ast``
from the source of every module, at module level and inside functions alike (a lazy
import is still a dependence). :func:`test_the_rule_can_fail` shows that the check
reports a violating import.

The rule in words (README, "Design"): the base modules (exceptions, the JIT cache, the
dolfinx version differences, logging) < the mesh builders < the scalar checks < the
constitutive law, the closed forms and the parameter-group machinery < the options'
generation < ``scene/`` (descriptions: loads, obstacle geometry, parameter groups, time
grids; it never imports ``discrete/``) < ``io/`` (files, reports) < ``discrete/`` (the
equations and solvers) < the runner < ``scenes/`` (the experiments and their contract) <
``fitting/`` and the spatial error estimate < the command line.
"""

from __future__ import annotations

from pathlib import Path

from import_graph import package_imports, package_modules

ROOT = Path(__file__).resolve().parents[1]
PKG = "dolfinx_cell"

#: bottom to top; a unit imports only units of lower layers
LAYERS: list[set[str]] = [
    {"dolfinx_cell", "errors", "jit", "logs"},  # base: no package imports below them
    {"compat"},  # every dolfinx version difference (uses jit)
    {"meshes"},  # mesh builders and their size rules
    {"validation"},  # checks of scalar inputs (the mesh-size estimate)
    {"constitutive", "analytic", "param_groups"},  # the law; closed forms; Params machinery
    {"params"},  # command-line options generated from a Params
    {"scene"},  # descriptions: loads, obstacles, parameter groups, time grids
    {"io"},  # files, reports, interrupts
    {"discrete"},  # equations and solvers
    {"runner", "demo_support"},  # the one time loop; the demos' shared set-up
    {"scenes"},  # the experiments and the scene contract
    {"fitting", "cli_options", "space_error"},  # inverse problems; the command line's
    # parsers; the spatial error estimate (a companion run of a scene)
    {"cli_fit", "adapt"},  # the fit command; meshes adapted to a scene's error
    {"tolerance"},  # --tol: the time steps and a mesh (adapted or uniform) that meet it
    {"cli"},  # the command line
    {"__main__"},  # python -m dolfinx_cell
]


def modules() -> dict[str, Path]:
    """Every module of the package by its installed name (``meshes/`` included)."""
    return package_modules()


def unit(module: str) -> str:
    """The folder or top-level module that ``module`` belongs to (``dolfinx_cell.scene.loads``
    -> ``scene``, ``dolfinx_cell.cli`` -> ``cli``, ``dolfinx_cell`` itself -> ``dolfinx_cell``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else PKG


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that module ``name`` imports (module or function level)."""
    return package_imports(name, path, known)


def unit_edges() -> dict[tuple[str, str], list[str]]:
    """(importing unit, imported unit) -> the module imports behind it, e.g.
    ``dolfinx_cell.scene.loads -> dolfinx_cell.discrete.loads``."""
    mods = modules()
    known = set(mods)
    edges: dict[tuple[str, str], list[str]] = {}
    for name, path in mods.items():
        for target in imports(name, path, known):
            a, b = unit(name), unit(target)
            if a != b:
                edges.setdefault((a, b), []).append(f"{name} -> {target}")
    return edges


def violations(edges: dict[tuple[str, str], list[str]], layers: list[set[str]]) -> list[str]:
    """The imports that do not go down: into the same or a higher layer, or from or to a
    unit no layer holds."""
    level = {u: k for k, layer in enumerate(layers) for u in layer}
    out = []
    for (a, b), where in sorted(edges.items()):
        if a not in level or b not in level:
            out.append(f"{a} -> {b}: {'unplaced ' + (a if a not in level else b)} "
                       f"({where[0]})")
        elif level[a] <= level[b]:
            out.append(f"{a} (layer {level[a]}) -> {b} (layer {level[b]}): {where[0]}")
    return out


def test_imports_go_down_the_layers():
    assert violations(unit_edges(), LAYERS) == []


def test_every_unit_has_a_layer():
    """A new folder or top-level module is placed in a layer (else its imports are not
    checked), and no layer names one that does not exist."""
    mods = modules()
    units = {unit(m) for m in mods}
    placed = set().union(*LAYERS)
    assert units - placed == set(), "place these in LAYERS"
    assert placed - units == set(), "these are in LAYERS but not in the package"


def test_scene_never_imports_discrete():
    """The descriptions sit below the equations: nothing in scene/ imports discrete/, at
    module level or inside a function."""
    assert [w for (a, b), w in unit_edges().items() if a == "scene" and b == "discrete"] == []


def test_the_rule_can_fail():
    """The check reports an import that goes up (scene/ -> discrete/, the former
    two-way dependence of the scene description and the equations), one within a layer
    (constitutive/ -> analytic/) and one from a unit no layer holds; the real graph plus
    such an edge fails."""
    edges = dict(unit_edges())
    edges[("scene", "discrete")] = ["dolfinx_cell.scene.loads -> dolfinx_cell.discrete.problem"]
    edges[("constitutive", "analytic")] = ["dolfinx_cell.constitutive.x -> dolfinx_cell.analytic.y"]
    edges[("plugins", "scene")] = ["dolfinx_cell.plugins.a -> dolfinx_cell.scene"]
    found = violations(edges, LAYERS)
    assert len(found) == 3, found
    assert found[0].startswith("constitutive (layer 4) -> analytic (layer 4)")
    assert found[1].startswith("plugins -> scene: unplaced plugins")
    assert found[2].startswith("scene (layer 6) -> discrete (layer 8)")


def test_the_parser_sees_lazy_and_relative_imports(tmp_path):
    """An import inside a function and a relative one are both read."""
    path = tmp_path / "mod.py"
    path.write_text("from ..discrete import problem\n"
                    "def f():\n    from .. import runner\n    import dolfinx_cell.io\n")
    known = {"dolfinx_cell", "dolfinx_cell.discrete", "dolfinx_cell.discrete.problem",
             "dolfinx_cell.runner", "dolfinx_cell.io"}
    found = imports("dolfinx_cell.scene.mod", path, known)
    assert found == {"dolfinx_cell.discrete", "dolfinx_cell.discrete.problem",
                     "dolfinx_cell.runner", "dolfinx_cell.io"}
