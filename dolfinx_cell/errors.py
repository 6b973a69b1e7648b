"""Exceptions of the package (import-light: no dolfinx here, so the CLI can catch them)."""

from __future__ import annotations

from typing import Any

__all__ = ["Interrupted", "SolverError", "ValidityStop"]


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


class Interrupted(BaseException):
    """The run was interrupted by SIGINT or SIGTERM (on any rank); its files are kept.

    A BaseException, like KeyboardInterrupt, so that no ``except Exception`` swallows it.

    Attributes:
        signum: the signal number (2: SIGINT, 15: SIGTERM).
        exit_status: the conventional status of a process ended by it, 128 + signum.
    """

    def __init__(self, signum: int, message: str = ""):
        """Store ``signum`` and a one-line ``message``."""
        super().__init__(message or f"interrupted by signal {signum}")
        self.signum = int(signum)
        self.exit_status = 128 + self.signum
