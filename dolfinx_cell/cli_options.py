"""The command line's parsers: a scene's options, generated from its ``Params``.

What a scene offers comes from the scene contract (:mod:`dolfinx_cell.scenes.contract`):
its options are its flat parameters (:mod:`dolfinx_cell.params`, one section per
parameter group), then the options every scene gets (``--out``, ``--json``,
``--series``, ``--progress``, ``--verbose``). Errors are one line
(:class:`UsageError`). Import-light: a scene module is imported only when asked for.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from .params import add_params_arguments, params_from_namespace
from .scenes import contract

__all__ = ["GENERAL", "PROG", "UsageError", "join_values", "load_scene", "parse",
           "parse_params", "rank", "say", "scene_parser", "top_parser"]

PROG = "dolfinx_cell"
GENERAL = ("--out", "--json", "--series", "--progress", "--verbose", "--tol", "--tol-mesh",
           "--no-space-error")


class UsageError(Exception):
    """Bad command-line input (reported in one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, raised instead of printed."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def rank() -> int:
    """This process's rank in MPI's world (MPI is loaded here, not on import)."""
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def say(text: str) -> None:
    """One line on stderr, rank 0 only."""
    if rank() == 0:
        print(f"{PROG}: {' '.join(text.split())}", file=sys.stderr, flush=True)


def top_parser() -> argparse.ArgumentParser:
    """``dolfinx_cell <scene> ...``: the registered scenes and their descriptions."""
    scenes = contract.SCENES
    epilog = "scenes:\n" + "\n".join(f"  {k:10s} {v[1]}" for k, v in scenes.items())
    epilog += f"\n\n'{PROG} fit <scene> --data FILE --free NAME[,...]' fits its parameters."
    p = _Parser(prog=PROG, description="Axisymmetric single-cell mechanics on FEniCSx.",
                epilog=epilog + f"\n\n'{PROG} <scene> --help' lists a scene's options.",
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", choices=list(scenes), metavar="scene", help="one of: " +
                   ", ".join(scenes))
    p.add_argument("options", nargs=argparse.REMAINDER, help="the scene's options")
    return p


def load_scene(scene: str) -> contract.Offer:
    """The scene's offer (:func:`dolfinx_cell.scenes.contract.load`).

    Raises:
        UsageError: not registered, its module missing, or not a complete scene.
    """
    try:
        return contract.load(scene)
    except contract.SceneUnavailable as exc:
        raise UsageError(str(exc)) from None


def scene_parser(offer: contract.Offer, prog: str | None = None,
                 description: str | None = None) -> tuple[argparse.ArgumentParser, list[str]]:
    """The options of one scene (its flat parameters, then the general ones) and the
    options that take a value."""
    scene = offer.name
    p = _Parser(prog=prog or f"{PROG} {scene}", description=description or offer.description,
                allow_abbrev=False)
    valued = add_params_arguments(p, offer.Params, offer.flags)
    p.add_argument("--out", default=None, metavar="DIR",
                   help=f"write {scene}.json, {scene}.csv and {scene}.xdmf (fields) into DIR "
                        "(default: write nothing)")
    p.add_argument("--json", action="store_true",
                   help="print the summary as one JSON object (time series with --series)")
    p.add_argument("--series", action="store_true", help="with --json: include time series")
    p.add_argument("--progress", action="store_true",
                   help="report the time steps on stderr (rank 0) as the run goes")
    p.add_argument("--verbose", action="store_true",
                   help="show compiler output and library log messages")
    if offer.space_observables:
        p.add_argument("--tol", type=float, default=None, metavar="TOL",
                       help="one accuracy for the run: rtol = TOL/2 for the time steps and "
                            "a mesh refined until the estimated spatial error of "
                            f"{', '.join(offer.space_observables)} is <= TOL/2 (relative)")
        p.add_argument("--tol-mesh", choices=("auto", "adapted", "uniform"), default="auto",
                       help="with --tol: refine the mesh where the error is (adapted, where "
                            "the scene admits it), everywhere alike (uniform), or as the "
                            f"scene does best (auto: {offer.tol_mesh[0]})")
        p.add_argument("--no-space-error", action="store_true",
                       help="skip the spatial error estimate (a companion run at degree "
                            "p+1 on the same mesh, or on the mesh halved: 2-8x the run's "
                            "time)")
    return p, valued + ["--out"] + (["--tol", "--tol-mesh"] if offer.space_observables
                                    else [])


def join_values(argv: Sequence[str], valued: Sequence[str]) -> list[str]:
    """``--opt -1`` -> ``--opt=-1``, so that a negative number reaches the field's check."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in valued and i + 1 < len(argv) and argv[i + 1].startswith("-") \
                and argv[i + 1] not in valued and argv[i + 1] not in GENERAL \
                and argv[i + 1] not in ("-h", "--help"):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def parse(scene: str, argv: Sequence[str]) -> tuple[contract.Offer, Any, argparse.Namespace]:
    """The scene's offer, its ``Params`` from ``argv`` and the parsed options."""
    offer = load_scene(scene)
    parser, valued = scene_parser(offer)
    args = parser.parse_args(join_values(argv, valued))
    if args.out is not None and not str(args.out).strip():
        raise UsageError("--out must name a folder, got an empty name")
    return offer, params_from_namespace(offer.Params, args), args


def parse_params(scene: str, argv: Sequence[str]) -> Any:
    """The scene's ``Params`` built (and so validated) from its options ``argv``.

    Raises:
        UsageError, ValueError: bad input, in one line.
    """
    return parse(scene, argv)[1]
