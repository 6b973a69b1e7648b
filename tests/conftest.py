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
"""

from __future__ import annotations

import math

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
