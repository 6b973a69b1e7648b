"""Exceptions of the package (import-light: no dolfinx here, so the CLI can catch them)."""

__all__ = ["SolverError"]


class SolverError(RuntimeError):
    """A linear or nonlinear solve did not converge."""
