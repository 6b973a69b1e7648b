"""Checks of scalar inputs, shared by the analytic solutions, the materials and the scenes.

Import-light (no dolfinx). Each check returns the value converted, or raises ValueError
with one message that names the field and the value it got.
"""

from __future__ import annotations

import math
import numbers

__all__ = ["check_even_n", "check_finite", "check_nu", "check_positive"]


def check_even_n(n: object, name: str = "n") -> int:
    """``n`` as an int after checking it is an even integer >= 0 (not a bool)."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or int(n) < 0 or int(n) % 2:
        raise ValueError(f"{name} must be an even integer >= 0, got {name}={n}")
    return int(n)


def check_nu(nu: object, name: str = "nu") -> float:
    """``nu`` as a float after checking −1 < ν < 0.5 (NaN and non-numbers fail)."""
    try:
        value = float(nu)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if not -1.0 < value < 0.5:
        raise ValueError(f"{name} must lie in (-1, 0.5), got {name}={nu}")
    return value


def check_positive(name: str, value: object, allow_zero: bool = False) -> float:
    """``value`` as a float after checking it is finite and > 0 (>= 0 with ``allow_zero``)."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        out = math.nan
    if not (math.isfinite(out) and (out >= 0.0 if allow_zero else out > 0.0)):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {name}={value}")
    return out


def check_finite(name: str, value: object) -> float:
    """``value`` as a float after checking it is a finite real number."""
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        out = math.nan
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {name}={value}")
    return out
