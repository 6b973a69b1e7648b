"""Shared test helpers: the round-off tolerance rule (see tests/README.md).

Two floating-point results of one quantity reached along different paths differ by
round-off whose size depends on the CPU and the libraries: AVX2 or AVX-512 loops in
numpy, BLAS and MUMPS, fused multiply-add, the libm variant chosen at run time, the FFCx
and gmsh versions. A tolerance read off one machine's difference fails on another, so a
round-off tolerance comes from a bound: :func:`roundoff_tol`, with the derivation of its
arguments in a comment where it is used (or, for a few closed-form checks, a bound
derived in the test's own docstring). Tests reach it through the fixture of the same
name, so a test module needs no import of this file, and subprocesses that import a test
module by its package path still work.

The command line runs in the test's own process through the fixture :func:`cli_main`
(a fresh ``python -m dolfinx_cell`` costs about a second of imports), with the process
state a run changes put back afterwards (:func:`cli_state`).
"""

from __future__ import annotations

import logging
import math
import os
import signal
import warnings

import pytest

__all__ = ["EPS", "ROUNDOFF_C", "roundoff_tol"]

EPS = 2.0**-52  # machine epsilon of binary64, 2.2e-16 (twice the unit roundoff)
# both sides of a comparison carry an error (x2), and each operation rounds a few times (x2)
ROUNDOFF_C = 4.0


def roundoff_tol(steps: float = 1.0, cond: float = 1.0, scale: float = 1.0) -> float:
    """The absolute round-off tolerance ``C · steps · cond · ε · scale`` (C = 4).

    Use it when two results of one quantity come from different floating-point paths
    (a restored state against a recomputed one, serial against MPI, two formulations or
    solvers, different assembly or summation orders, a discrete value against a closed
    form that is exact in exact arithmetic). Do not use it for values exact by
    construction (an integer count, a copied value, the same code on the same inputs on
    one machine: assert equality) nor for discretization errors (those come from
    convergence rates).

    The errors are added linearly with worst-case amplification (a random walk would
    give √steps), so the bound holds on any x86-64 CPU; measured differences are 40 to
    10⁵ times below it in this suite. Never tighten a tolerance to a measured difference,
    and never loosen one beyond this bound.

    Args:
        steps: the number of operations in sequence whose errors add up, each carried on
            with an amplification of at most one (the time steps of a stable scheme, the
            solves, the terms of a sum). Floored at 1.
        cond: how much one operation amplifies a relative perturbation: the 2-norm
            condition number of a step matrix on its free dofs (constrained rows removed),
            times any later amplification (e.g. 2T/Δt for a Newmark velocity error
            integrated into the displacement). Floored at 1.
        scale: the magnitude the errors are relative to (the compared quantity's
            largest absolute value, or the largest term of a sum that cancels).

    Returns:
        The tolerance, in the units of ``scale``.

    Raises:
        ValueError: an argument is negative or not finite.
    """
    for name, value in (("steps", steps), ("cond", cond), ("scale", scale)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"roundoff_tol: {name} must be finite and >= 0, got {name}={value}")
    return ROUNDOFF_C * max(steps, 1.0) * max(cond, 1.0) * EPS * scale


@pytest.fixture(name="roundoff_tol")
def _roundoff_tol_fixture():
    """:func:`roundoff_tol` itself, for a test that asks for it by name."""
    return roundoff_tol


@pytest.fixture
def cli_state():
    """Put back what a run of ``dolfinx_cell.cli.main`` in this process changes.

    A run appends ``-no_signal_handler`` to ``PETSC_OPTIONS``, ``--progress`` sets
    ``DOLFINX_CELL_PROGRESS`` (every later run would report its steps), :func:`quiet
    <dolfinx_cell.logs.quiet>` filters library logging below warning level (the root
    logger included) and prints warnings in one line, and ``main`` installs its own
    SIGINT/SIGTERM handlers. After the test, every environment variable, those loggers'
    and the root handlers' filters, ``warnings.showwarning`` and the handlers of SIGINT,
    SIGTERM and SIGPIPE are as they were before it.
    """
    from dolfinx_cell.logs import LIBRARY_LOGGERS

    env = dict(os.environ)
    loggers = [logging.getLogger(n) if n else logging.getLogger() for n in LIBRARY_LOGGERS]
    filters = [(t, list(t.filters)) for t in loggers + list(logging.getLogger().handlers)]
    show = warnings.showwarning
    signals = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGPIPE)}
    yield
    own = {"PYTEST_CURRENT_TEST"}  # pytest's, set for each phase
    for name in set(os.environ) - set(env) - own:
        del os.environ[name]
    os.environ.update({k: v for k, v in env.items() if os.environ.get(k) != v and k not in own})
    for target, kept in filters:
        target.filters[:] = kept
    warnings.showwarning = show
    for s, handler in signals.items():
        if handler is not None:  # None: a handler not installed from Python, left alone
            signal.signal(s, handler)


@pytest.fixture
def cli_main(cli_state, capfd, monkeypatch, tmp_path):
    """``dolfinx_cell.cli.main`` run in this process, in ``tmp_path`` as current folder.

    Returns ``run(argv) -> (status, stdout, stderr)``. The output is captured at the file
    descriptors, so a line a C library writes counts too; the process state a run changes
    is restored afterwards (:func:`cli_state`). A test about the process itself (a signal,
    MPI, the real stdout's encoding, a closed pipe) still starts ``python -m dolfinx_cell``.
    """
    from dolfinx_cell import cli

    monkeypatch.chdir(tmp_path)

    def run(argv: list[str]) -> tuple[int, str, str]:
        status = cli.main(list(argv))
        out, err = capfd.readouterr()
        return status, out, err

    return run
