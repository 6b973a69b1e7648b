"""Exceptions of the package (import-light: no dolfinx here, so the CLI can catch them)."""

from __future__ import annotations

from typing import Any

__all__ = ["SolverError", "ValidityStop"]


class SolverError(RuntimeError):
    """A linear or nonlinear solve did not converge."""


class ValidityStop(RuntimeError):
    """A model left its range (an inverted cell, ...): the run stopped as a complete record.

    Attributes:
        result: the result dict up to the stop (as the scene's run function returns it).
    """

    def __init__(self, message: str, result: dict[str, Any] | None = None):
        """Store the one-line ``message`` and the partial ``result``."""
        super().__init__(message)
        self.result = {} if result is None else result
