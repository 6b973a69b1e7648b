"""Command line: ``python -m dolfinx_cell <scene> [options]``.

Each scene lives in a module ``dolfinx_cell/scenes/<scene>.py`` that provides ``Params``
(its frozen parameter dataclass), ``run(params, out) -> dict``, ``REPORT`` (the key
results for a person, see :mod:`dolfinx_cell.io.report`) and, where needed, ``SERIES`` (the
time-series entries of its result) and ``FLAGS`` (field -> option, where an option is
not ``--field-name``). The module is imported only when its scene is asked for. The
scene's options are generated from ``Params`` (:mod:`dolfinx_cell.params`): a new
parameter is one dataclass field. Adding a scene is one line in :data:`SCENES`.

Options every scene gets: ``--out DIR`` (write the run's files there, see
:mod:`dolfinx_cell.io.runfiles`), ``--json`` (the summary as one JSON object on stdout;
time series only with ``--series``), ``--progress`` and ``--verbose`` (compiler output
and library logging, otherwise kept at warning level). Negative numbers work with or
without ``=`` (``--sigma0 -1``, ``--sigma0=-1``).

Exit status and the one line on stderr (rank 0 only, never a traceback):

====  ==============================================  =====================================
 0    the run finished                                (a warning line if the model left
                                                      its range of validity)
 1    a solve failed, or an error after a solve       ``dolfinx_cell: run failed: ...``
      (a full disk: the partial files are kept)
 1    the run stopped: its model left its range        ``dolfinx_cell: stopped: ...`` (files
                                                      complete up to the stop)
 2    nothing was solved: bad input, an unusable      ``dolfinx_cell: error: ...``
      output or working folder, or the folder in
      use by another run of the scene
130   interrupted by SIGINT (Ctrl-C)                  ``dolfinx_cell: interrupted by ...``
143   interrupted by SIGTERM (Ctrl-C under mpirun)    ``dolfinx_cell: interrupted by ...``
141   stdout closed early (``| head``)                nothing
====  ==============================================  =====================================

The interrupt line says where the steps computed so far are (the ``.partial`` files), or
that the run had completed and its files are complete (a signal that arrives while the
files are written waits for them). Output never fails on an encoding: characters the
terminal's encoding lacks are written as ``\\uXXXX``.

Under ``mpiexec`` the exit status is ``mpiexec``'s own, not the ranks': Open MPI's
``mpiexec`` (4.1 and 5.0 alike) sets its status to 1 in its own signal handler when it
receives SIGINT or SIGTERM, before it forwards the signal and the ranks end with 130 or
143, so an interrupted parallel run exits 1 and no rank can change that. Open MPI 4.1
also kills the ranks 1 s after it forwards the signal, which may cut the stderr line
(``--mca odls_base_sigkill_timeout 10`` gives them longer).
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from . import PROGRESS_ENV
from .errors import Interrupted, SolverError, ValidityStop
from .params import add_params_arguments, params_from_namespace

__all__ = ["SCENES", "UsageError", "main", "parse_params", "raise_interrupt", "run", "run_fit"]

PROG = "dolfinx_cell"

#: scene name -> (module, one-line description). Modules are imported lazily.
SCENES: dict[str, tuple[str, str]] = {
    "sphere": ("dolfinx_cell.scenes.sphere", "elastic sphere under σ0 cosⁿθ (Appendix 1)"),
    "block": ("dolfinx_cell.scenes.block", "viscoelastic block creep benchmark (sect. 3.2.5)"),
    "stretcher": ("dolfinx_cell.scenes.stretcher", "optical stretcher, fibroblasts (ch. 4)"),
    "pipette": ("dolfinx_cell.scenes.pipette", "tapered micropipette, neutrophil (ch. 5)"),
    "compression": ("dolfinx_cell.scenes.compression",
                    "cell pressed between rigid parallel plates (moving walls)"),
}
GENERAL = ("--out", "--json", "--series", "--progress", "--verbose")


class UsageError(Exception):
    """Bad command-line input (reported in one line, exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, raised instead of printed."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def _rank() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def _say(text: str) -> None:
    """One line on stderr, rank 0 only."""
    if _rank() == 0:
        print(f"{PROG}: {' '.join(text.split())}", file=sys.stderr, flush=True)


def _top_parser() -> _Parser:
    epilog = "scenes:\n" + "\n".join(f"  {k:10s} {v[1]}" for k, v in SCENES.items())
    epilog += f"\n\n'{PROG} fit <scene> --data FILE --free NAME[,...]' fits its parameters."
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
            raise UsageError(f"scene '{scene}' is not available: {module} has no {attr}")
    return mod


def _scene_parser(scene: str, mod: Any) -> tuple[_Parser, list[str]]:
    """The options of one scene (its Params fields, then the general ones) and the
    options that take a value."""
    p = _Parser(prog=f"{PROG} {scene}", description=SCENES[scene][1], allow_abbrev=False)
    valued = add_params_arguments(p, mod.Params, getattr(mod, "FLAGS", None))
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
    return p, valued + ["--out"]


def _join_values(argv: Sequence[str], valued: Sequence[str]) -> list[str]:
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


def _parse(scene: str, argv: Sequence[str]) -> tuple[Any, Any, argparse.Namespace]:
    mod = _load(scene)
    parser, valued = _scene_parser(scene, mod)
    args = parser.parse_args(_join_values(argv, valued))
    if args.out is not None and not str(args.out).strip():
        raise UsageError("--out must name a folder, got an empty name")
    return mod, params_from_namespace(mod.Params, args), args


def parse_params(scene: str, argv: Sequence[str]) -> Any:
    """The scene's ``Params`` built (and so validated) from its options ``argv``.

    Raises:
        UsageError, ValueError: bad input, in one line.
    """
    return _parse(scene, argv)[1]


def _quiet(verbose: bool) -> None:
    """Keep library logging (the JIT's compiler lines) at warning level; warnings as one
    line each; ``--verbose`` or ``DOLFINX_CELL_VERBOSE=1`` keeps it all (the demos and
    benchmarks share this: :func:`dolfinx_cell.logs.quiet`)."""
    from .logs import quiet

    quiet(verbose)


FIT_VALUED = ("--data", "--batch", "--free", "--bounds", "--observable")


def _fit_module(scene: str) -> Any | None:
    """The scene's module if it can be fitted: it declares ``simulate`` and its
    ``OBSERVABLES`` (:func:`dolfinx_cell.fitting.model.fittable`), else None."""
    from .fitting.model import fittable

    mod = _load(scene)
    return mod if fittable(mod) else None


def _fittable() -> list[str]:
    """The scenes of :data:`SCENES` that can be fitted (each module is imported)."""
    out = []
    for scene in SCENES:
        try:
            if _fit_module(scene) is not None:
                out.append(scene)
        except UsageError:  # a scene that is not available
            continue
    return out


def _fit_parser(scene: str, mod: Any) -> tuple[_Parser, list[str]]:
    """A scene's options (the starting point and the fixed parameters), then the fit's."""
    p, valued = _scene_parser(scene, mod)
    p.prog = f"{PROG} fit {scene}"
    p.description = f"fit parameters of: {SCENES[scene][1]}"
    g = p.add_argument_group("fit")
    g.add_argument("--data", metavar="FILE", help="CSV with columns t, the observable and "
                   "optionally sigma ('# units: t=s, ...' as a comment; see docs/fitting.md)")
    g.add_argument("--batch", metavar="DIR", help="fit every *.csv in DIR (over the MPI "
                   "ranks); writes fits.csv and fits.json with --out")
    g.add_argument("--free", metavar="NAME[,NAME...]", required=True,
                   help="the parameters to fit (fields of the scene, e.g. E,eta)")
    g.add_argument("--bounds", metavar="NAME=LO:HI", action="append", default=[],
                   help="bounds of a free parameter (repeatable; default start*1e±3 for a "
                        "positive one)")
    g.add_argument("--observable", metavar="NAME", default=None,
                   help=f"the data column to fit (one of {', '.join(mod.OBSERVABLES)}; "
                        "default: the file's one column besides t and sigma)")
    return p, valued + list(FIT_VALUED)


def _bounds(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``--bounds NAME=LO:HI`` options as name -> (lo, hi); a name given twice is refused
    (whether the values suit the parameter is the fit's check)."""
    out: dict[str, tuple[float, float]] = {}
    given: dict[str, str] = {}
    for item in items:
        name, _, span = item.partition("=")
        lo, sep, hi = span.partition(":")
        name = name.strip()
        try:
            if not (name and sep):
                raise ValueError
            bound = (float(lo), float(hi))
        except ValueError:
            raise UsageError(f"--bounds must be NAME=LO:HI, got {item!r}") from None
        if name in out:
            raise UsageError(f"--bounds given twice for {name} ({given[name]!r} and {item!r}); "
                             "give one")
        out[name], given[name] = bound, item
    return out


def run_fit(argv: Sequence[str]) -> dict:
    """``fit <scene> [options]``: parse, fit, print and return the result (see README).

    Raises:
        UsageError, ValueError: bad input (nothing has been solved).
    """
    from .fitting import fit, read_csv
    from .fitting.batch import fit_batch
    from .fitting.model import free_parameters
    from .fitting.output import finite, write_batch, write_fit
    from .io import check_writable, report

    if not argv or argv[0] in ("-h", "--help"):
        if _rank() == 0:
            print(f"usage: {PROG} fit <scene> --data FILE --free NAME[,NAME...] [options]\n"
                  f"scenes: {', '.join(_fittable())}; '{PROG} fit <scene> --help' lists the "
                  "options")
        raise SystemExit(0)
    scene = argv[0]
    mod = _fit_module(scene) if scene in SCENES else None
    if mod is None:
        why = "it declares no observables" if scene in SCENES else "no such scene"
        raise UsageError(f"fit: scene {scene!r} cannot be fitted ({why}); one of: "
                         f"{', '.join(_fittable())}")
    parser, valued = _fit_parser(scene, mod)
    args = parser.parse_args(_join_values(argv[1:], valued))
    params = params_from_namespace(mod.Params, args)
    free = [n.strip() for n in args.free.split(",") if n.strip()]
    bounds = _bounds(args.bounds)
    free_parameters(params, free, bounds)  # names and bounds, before any file or solve
    if (args.data is None) == (args.batch is None):
        raise UsageError("fit needs exactly one of --data FILE and --batch DIR")
    data = None if args.data is None else read_csv(args.data, args.observable,
                                                   tuple(mod.OBSERVABLES))
    _quiet(args.verbose)
    folder = check_writable(args.out) if args.out is not None else None
    if data is None:  # --batch
        rows = fit_batch(mod, params, args.batch, free, bounds, args.observable,
                         progress=args.progress)
        if folder is not None:
            write_batch(folder, rows, free)
        result: dict = {"scene": scene, "free": free, "fits": rows}
        if _rank() == 0:
            ok = sum(r["status"] == "ok" for r in rows)
            print(report.as_json(finite(result)) if args.json else
                  f"fit {scene}: {ok} of {len(rows)} files fitted" +
                  "".join(f"\n  {r['file']}: {r['status']} {r['reason']}".rstrip()
                          for r in rows), flush=True)
        return result
    from mpi4py import MPI

    # one curve: every forward run uses all ranks (a batch gives each rank its own fits)
    result = fit(mod, params, data, free, bounds, comm=MPI.COMM_WORLD,
                 progress=args.progress).as_dict()
    result["scene"] = scene
    if folder is not None:
        write_fit(folder, result)
    if _rank() == 0:
        print(report.as_json(finite(result)) if args.json else report.fit_table(result),
              flush=True)
    for flag in result["flags"]:
        _say(f"warning: {flag}")
    return result


def run(argv: Sequence[str]) -> dict:
    """Parse ``argv`` (without the program name), run the scene, print and return its result.

    Raises:
        UsageError, ValueError: bad input (nothing has been solved).
    """
    from .io import report

    if not argv:
        raise UsageError(f"a scene is required; one of: {', '.join(SCENES)} (see --help)")
    if argv[0] == "fit":
        return run_fit(argv[1:])
    if argv[0] in ("-h", "--help"):
        if _rank() == 0:
            _top_parser().print_help()
        raise SystemExit(0)
    ns = _top_parser().parse_args(list(argv[:1]))
    mod, params, args = _parse(ns.scene, argv[1:])
    _quiet(args.verbose)
    if args.progress:
        os.environ[PROGRESS_ENV] = "1"
    result = mod.run(params, args.out)
    if _rank() == 0:
        series = () if args.series else getattr(mod, "SERIES", ())
        if args.json:
            print(report.as_json({k: v for k, v in result.items() if k not in series}),
                  flush=True)
        else:
            print(report.table(ns.scene, result, getattr(mod, "REPORT", ()), args.out),
                  flush=True)
    for line in report.warnings(result):
        _say(f"warning: {line}")
    return result


def raise_interrupt(signum: int, frame: Any) -> None:
    """The signal handler of :func:`main` outside a run's time loop: end with
    :class:`~dolfinx_cell.errors.Interrupted` (exit 130 or 143)."""
    raise Interrupted(signum, f"interrupted by {signal.Signals(signum).name}")


def _runs_started() -> int:
    """Time loops started so far in this process (0 if the runner was never loaded)."""
    runner = sys.modules.get("dolfinx_cell.runner")
    return 0 if runner is None else int(runner.runs_started())


def _safe_output() -> None:
    """Never fail on an encoding: what stdout/stderr cannot encode is written as
    ``\\uXXXX`` (a C or Latin-1 locale, ``PYTHONIOENCODING=ascii``)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a detached or closed stream
                pass


def _missing_folder() -> str:
    """Why the working folder is unusable ("" if it is fine); MPI and PETSc would fail
    on it with many lines, so it is checked before either is loaded."""
    try:
        os.getcwd()
    except FileNotFoundError:
        return "the current folder no longer exists (it was deleted); cd to an existing one"
    except OSError as exc:
        return f"the current folder cannot be read ({exc.strerror})"
    return ""


def _reason(exc: BaseException) -> str:
    """One line for an error: an OSError's reason and file, else its message."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}: '{exc.filename}'" if exc.filename else exc.strerror
    return str(exc)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else argv
    _safe_output()
    missing = _missing_folder()
    if missing:
        if os.environ.get("OMPI_COMM_WORLD_RANK", os.environ.get("PMI_RANK", "0")) == "0":
            print(f"{PROG}: error: {missing}", file=sys.stderr, flush=True)
        return 2
    # PETSc's own signal handler would abort on SIGTERM/SIGPIPE; the package handles both
    os.environ["PETSC_OPTIONS"] = (os.environ.get("PETSC_OPTIONS", "")
                                   + " -no_signal_handler").strip()
    old = {s: signal.signal(s, raise_interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    started = _runs_started()
    try:
        run(argv)
    except ValidityStop as stop:  # the model left its range: the files are complete
        _say(f"stopped: {stop}")
        return 1
    except SolverError as exc:  # a solve that did not converge, after the input was valid
        if os.environ.get("DOLFINX_CELL_DEBUG") == "1":
            raise
        _say(f"run failed: {exc} (DOLFINX_CELL_DEBUG=1 shows the traceback)")
        return 1
    except (Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
        _say(str(exc) if isinstance(exc, Interrupted) else "interrupted by SIGINT")
        return 128 + signum
    except BrokenPipeError:  # stdout closed early (| head): end quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + int(signal.SIGPIPE)
    except (UsageError, ValueError, OSError) as exc:
        if _runs_started() == started:  # nothing was solved: bad input or a bad folder
            _say(f"error: {_reason(exc)}")
            return 2
        if os.environ.get("DOLFINX_CELL_DEBUG") == "1":
            raise
        _say(f"run failed: {_reason(exc)}")  # after a solve (a full disk, ...)
        return 1
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return 0
