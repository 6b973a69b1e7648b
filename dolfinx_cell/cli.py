"""Command line: ``python -m dolfinx_cell <scene> [options]``.

Each scene lives in a module ``dolfinx_cell/scenes/<scene>.py`` that provides ``Params``
(its frozen parameter dataclass), ``run(params, out) -> dict`` and, where an option is
not ``--field-name``, ``FLAGS`` (field -> option); the module is imported only when its
scene is asked for. The scene's options are generated from ``Params``
(:mod:`dolfinx_cell.params`): a new parameter is one dataclass field. Adding a scene is
one line in :data:`SCENES`.

Options every scene gets: ``--out DIR`` (write files there; without it nothing is
written) and ``--json`` (print the result as one JSON object on stdout, rank 0 only).
Bad input is reported as one line ``dolfinx_cell: error: <message>`` on stderr with
exit status 2, before anything is solved. A solve that fails is one line
``dolfinx_cell: run failed: <message>`` with status 1; a run that stopped because its
model left its range (:class:`~dolfinx_cell.errors.ValidityStop`) is one line
``dolfinx_cell: <reason>`` with status 1 (its files are complete up to the stop).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from . import PROGRESS_ENV
from .errors import SolverError, ValidityStop
from .params import add_params_arguments, params_from_namespace

__all__ = ["SCENES", "UsageError", "main", "parse_params", "run"]

PROG = "dolfinx_cell"

#: scene name -> (module, one-line description). Modules are imported lazily.
SCENES: dict[str, tuple[str, str]] = {
    "sphere": ("dolfinx_cell.scenes.sphere", "elastic sphere under σ0 cosⁿθ (Appendix 1)"),
    "block": ("dolfinx_cell.scenes.block", "viscoelastic block creep benchmark (sect. 3.2.5)"),
    "stretcher": ("dolfinx_cell.scenes.stretcher", "optical stretcher, fibroblasts (ch. 4)"),
    "pipette": ("dolfinx_cell.scenes.pipette", "tapered micropipette, neutrophil (ch. 5)"),
}


class UsageError(Exception):
    """Bad command-line input (reported in one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, raised instead of printed."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _rank() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def _top_parser() -> _Parser:
    epilog = "scenes:\n" + "\n".join(f"  {k:10s} {v[1]}" for k, v in SCENES.items())
    p = _Parser(prog=PROG, description="Axisymmetric single-cell mechanics on FEniCSx.",
                epilog=epilog + f"\n\n'{PROG} <scene> --help' lists a scene's options.",
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", choices=list(SCENES), metavar="scene", help="one of: " +
                   ", ".join(SCENES))
    p.add_argument("options", nargs=argparse.REMAINDER, help="the scene's options")
    return p


def _load(scene: str) -> Any:
    module = SCENES[scene][0]
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            raise UsageError(
                f"scene '{scene}' is not available: module {module} is missing"
            ) from None
        raise
    for attr in ("Params", "run"):
        if not hasattr(mod, attr):
            raise UsageError(f"scene '{scene}' is not available: {module} has no {attr}()")
    return mod


def _scene_parser(scene: str, mod: Any) -> _Parser:
    """The options of one scene: its Params fields, then --out, --json, --progress."""
    p = _Parser(prog=f"{PROG} {scene}", description=SCENES[scene][1])
    add_params_arguments(p, mod.Params, getattr(mod, "FLAGS", None))
    p.add_argument("--out", default=None, metavar="DIR",
                   help=f"write {scene}.json, {scene}.csv and XDMF fields into DIR "
                        "(default: write nothing)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--progress", action="store_true",
                   help="report the time steps on stderr (rank 0) as the run goes")
    return p


def parse_params(scene: str, argv: Sequence[str]) -> Any:
    """The scene's ``Params`` built (and so validated) from its options ``argv``.

    Raises:
        UsageError, ValueError: bad input, in one line.
    """
    mod = _load(scene)
    return params_from_namespace(mod.Params, _scene_parser(scene, mod).parse_args(list(argv)))


def run(argv: Sequence[str]) -> dict:
    """Parse ``argv`` (without the program name), run the scene and return its result.

    Raises:
        UsageError, ValueError: bad input (nothing has been solved).
    """
    top = _top_parser()
    if not argv:
        raise UsageError(f"a scene is required; one of: {', '.join(SCENES)} (see --help)")
    if argv[0] in ("-h", "--help"):
        if _rank() == 0:
            top.print_help()
        raise SystemExit(0)
    ns = top.parse_args(list(argv[:1]))
    mod = _load(ns.scene)
    args = _scene_parser(ns.scene, mod).parse_args(list(argv[1:]))
    if args.progress:
        os.environ[PROGRESS_ENV] = "1"
    result = mod.run(params_from_namespace(mod.Params, args), args.out)
    if _rank() == 0:
        if args.json:
            print(json.dumps(result, sort_keys=True, default=float), flush=True)
        else:
            for k, v in result.items():
                print(f"{k}: {v}")
            sys.stdout.flush()
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0, or 2 on bad input)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        run(argv)
    except (UsageError, ValueError) as exc:
        if _rank() == 0:
            msg = " ".join(str(exc).split())  # one line
            print(f"{PROG}: error: {msg}", file=sys.stderr, flush=True)
        return 2
    except ValidityStop as stop:  # the model left its range: the files are complete
        if _rank() == 0:
            print(f"{PROG}: {' '.join(str(stop).split())}", file=sys.stderr, flush=True)
        return 1
    except SolverError as exc:  # a solve that did not converge, after the input was valid
        if os.environ.get("DOLFINX_CELL_DEBUG") == "1":
            raise
        if _rank() == 0:
            msg = " ".join(str(exc).split())
            print(f"{PROG}: run failed: {msg} (DOLFINX_CELL_DEBUG=1 shows the traceback)",
                  file=sys.stderr, flush=True)
        return 1
    return 0
