"""Command line: ``python -m dolfinx_cell <scene> [options]``.

What a scene offers (its parameters and so its options, its run, its report, whether it
can be fitted) is the scene contract, :mod:`dolfinx_cell.scenes.contract` (and
``docs/scenes.md``); a scene is registered in one line of its :data:`SCENES`. The parsers
are in :mod:`dolfinx_cell.cli_options`, the ``fit`` command in :mod:`dolfinx_cell.cli_fit`.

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

import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

from . import PROGRESS_ENV
from .cli_fit import run_fit
from .cli_options import PROG, UsageError, parse, parse_params, rank, say, top_parser
from .errors import Interrupted, SolverError, ValidityStop
from .scenes.contract import SCENES

__all__ = ["SCENES", "UsageError", "main", "parse_params", "raise_interrupt", "run", "run_fit"]


def _quiet(verbose: bool) -> None:
    """Keep library logging (the JIT's compiler lines) at warning level; warnings as one
    line each; ``--verbose`` or ``DOLFINX_CELL_VERBOSE=1`` keeps it all (the demos and
    benchmarks share this: :func:`dolfinx_cell.logs.quiet`)."""
    from .logs import quiet

    quiet(verbose)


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
        if rank() == 0:
            top_parser().print_help()
        raise SystemExit(0)
    ns = top_parser().parse_args(list(argv[:1]))
    offer, params, args = parse(ns.scene, argv[1:])
    _quiet(args.verbose)
    if args.progress:
        os.environ[PROGRESS_ENV] = "1"
    result, accuracy = _run_with_accuracy(offer, params, args)
    if rank() == 0:
        series = () if args.series else offer.series
        if args.json:
            print(report.as_json({k: v for k, v in result.items() if k not in series}),
                  flush=True)
        else:
            table = report.table(ns.scene, result, offer.report, args.out)
            print(table + (f"\n  {accuracy}" if accuracy else ""), flush=True)
    for line in report.warnings(result):
        say(f"warning: {line}")
    return result


def _run_with_accuracy(offer: Any, params: Any, args: Any) -> tuple[dict, str]:
    """Run the scene; with the scene's spatial error estimate (``error`` in the result,
    and in ``<scene>.json`` with ``--out``) unless ``--no-space-error``; with
    ``--tol`` on the mesh that meets it (:mod:`dolfinx_cell.space_error`). Returns the
    result and the ``error: ...`` line (empty without an estimate)."""
    if not offer.space_observables or (args.no_space_error and args.tol is None):
        return offer.run(params, args.out), ""
    from mpi4py import MPI

    from . import space_error
    from .io import write_json

    comm = MPI.COMM_WORLD
    if args.tol is not None:
        from . import meshes, tolerance

        met = tolerance.meet(offer, params, args.tol, comm, refine=args.tol_mesh)
        params, result, est = met.params, met.result, met.estimate
        if args.out is not None:  # the files of the mesh that met the tolerance
            with meshes.adapted(met.size_map):
                result = offer.run(params, args.out)
        result["tol"] = met.as_dict(args.tol)
        if not result["tol"]["met"]:
            worst = "not estimated" if est.worst is None else f"≈ {est.worst:.2g}"
            say(f"warning: --tol {args.tol:g} not met: space {worst} after "
                f"{met.meshes_tried} meshes: ask for less, or raise the cell limit "
                f"({meshes.MAX_CELLS_ENV}={meshes.max_cells()})")
    else:
        result = offer.run(params, args.out)
        est = space_error.estimate(offer, params, result, comm)
    line, warn = space_error.error_line(result, est)
    result["error"] = {"space": est.as_dict(), "time_rtol": space_error.time_tolerance(result),
                       "line": line}
    if warn is not None:
        say(f"warning: {warn}")
    if args.out is not None:  # the run's summary, rewritten whole (atomically) with it
        import json
        from pathlib import Path

        path = Path(args.out) / f"{offer.name}.json"
        if path.is_file():
            saved = json.loads(path.read_text())
            saved["error"] = result["error"]
            write_json(path, saved, comm)
    return result, line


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
        say(f"stopped: {stop}")
        return 1
    except SolverError as exc:  # a solve that did not converge, after the input was valid
        if os.environ.get("DOLFINX_CELL_DEBUG") == "1":
            raise
        say(f"run failed: {exc} (DOLFINX_CELL_DEBUG=1 shows the traceback)")
        return 1
    except (Interrupted, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
        say(str(exc) if isinstance(exc, Interrupted) else "interrupted by SIGINT")
        return 128 + signum
    except BrokenPipeError:  # stdout closed early (| head): end quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + int(signal.SIGPIPE)
    except (UsageError, ValueError, OSError) as exc:
        if _runs_started() == started:  # nothing was solved: bad input or a bad folder
            say(f"error: {_reason(exc)}")
            return 2
        if os.environ.get("DOLFINX_CELL_DEBUG") == "1":
            raise
        say(f"run failed: {_reason(exc)}")  # after a solve (a full disk, ...)
        return 1
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return 0
