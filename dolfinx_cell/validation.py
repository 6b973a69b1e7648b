"""Checks of scalar inputs, shared by the analytic solutions, the materials and the scenes.

Import-light (no dolfinx). Each check returns the value converted, or raises ValueError
with one message that names the field and the value it got.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

__all__ = ["DEGREE_MAX", "MAGNITUDE_MAX", "MAGNITUDE_MIN", "N_MAX", "RTOL_DEFAULT", "check_even_n",
           "check_finite", "check_int", "check_magnitudes", "check_mesh_cells", "check_nu",
           "check_positive", "check_steps", "check_unused"]


#: the largest load exponent n of σ0 cosⁿθ (beyond it the load is a point force in effect)
N_MAX = 100
#: the largest Lagrange degree a scene accepts
DEGREE_MAX = 4
#: the default tolerance of adaptive time steps: the displacement's local error per step
#: relative to its largest value (the global error measured stays below it, see stepping)
RTOL_DEFAULT = 1e-3


def check_steps(dt: object, rtol: object, dt_max: float, where: str = "") -> None:
    """``dt`` is None (adaptive steps) or a step in (0, dt_max]; ``rtol`` lies in
    [1e-12, 0.5] and is left at its default when ``dt`` is given."""
    if dt is not None and (isinstance(dt, bool) or not isinstance(dt, numbers.Real)
                           or not (math.isfinite(float(dt)) and 0 < float(dt) <= dt_max)):
        raise ValueError(f"dt must lie in (0, {dt_max:g}]{where} or be none (adaptive steps), "
                         f"got dt={dt}")
    if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real) \
            or not 1e-12 <= float(rtol) <= 0.5:
        raise ValueError(f"rtol must be a number in [1e-12, 0.5], got rtol={rtol}")
    if dt is not None and rtol != RTOL_DEFAULT:
        raise ValueError(f"rtol={rtol:g} has no effect with a fixed dt={dt:g} (give one of "
                         "them: dt for fixed steps, rtol for adaptive steps)")


def check_mesh_cells(kind: str, h: float, h_surface: float | None = None,
                     refine_width: float = 0.3, **geometry: float) -> float:
    """Refuse a scene's mesh sizes whose estimated cell count exceeds the mesh limit.

    Call it after ``h`` and ``h_surface`` have been checked to be sizes. The limit and the
    estimate are those of :mod:`dolfinx_cell.meshes.sizes` (``MAX_CELLS``, overridden by
    the environment variable ``DOLFINX_CELL_MAX_CELLS``), so a run is refused in one line
    before anything is meshed, and every allowed mesh is built in seconds.

    Args:
        kind: the scene's mesh builder (``quarter_disk``, ``half_disk``, ``rectangle``).
        h, h_surface: the scene's interior and surface sizes (None: no refinement);
        refine_width: the width of the refined band; all three as fractions of the
            scene's length R (the radius, or the block's width).
        geometry: the body in units of R (default: ``radius=1``).

    Returns:
        The estimated number of cells.
    """
    from .meshes.sizes import check_cells

    return check_cells(kind, geometry or {"radius": 1.0}, h, h_surface, refine_width,
                       shown={"h": h, "h_surface": h_surface})


def check_even_n(n: object, name: str = "n") -> int:
    """``n`` as an int after checking it is an even integer in [0, N_MAX] (not a bool)."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 0 <= int(n) <= N_MAX \
            or int(n) % 2:
        raise ValueError(f"{name} must be an even integer in [0, {N_MAX}], got {name}={n}")
    return int(n)


def check_int(name: str, value: object, low: int, high: int) -> int:
    """``value`` as an int after checking it is an integer in [low, high] (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or not low <= int(value) <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {name}={value}")
    return int(value)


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


#: every number of a scene's parameters is 0 or has a magnitude in [MAGNITUDE_MIN, MAGNITUDE_MAX]
MAGNITUDE_MIN, MAGNITUDE_MAX = 1e-12, 1e12


def check_magnitudes(params: object) -> None:
    """Every number of the dataclass ``params`` is finite and 0 or of a magnitude in
    [1e-12, 1e12] (tuples of numbers included): the admissible range of every field.

    In the package's units (µm, s, Pa) no physical parameter comes near these bounds,
    and inside them no product of two fields (a modulus over a step length, a stress
    over a modulus) can overflow the step matrix or a result.
    """
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        flat = _numbers(value)
        for v in flat:
            if not (math.isfinite(v) and (v == 0 or MAGNITUDE_MIN <= abs(v) <= MAGNITUDE_MAX)):
                raise ValueError(f"{f.name} must be finite, and 0 or of a magnitude in "
                                 f"[{MAGNITUDE_MIN:g}, {MAGNITUDE_MAX:g}], got "
                                 f"{f.name}={_show(value)}")


def check_unused(params: object, used: set[str], reason: str) -> None:
    """Refuse a field of ``params`` that differs from its default but has no effect.

    Args:
        params: a scene's parameter dataclass.
        used: the names of the fields that the chosen options use; the others must keep
            their defaults.
        reason: the choice that makes them unused, e.g. ``"model='kv'"``.
    """
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        if f.name in used or f.default is dataclasses.MISSING:
            continue
        value = getattr(params, f.name)
        if value != f.default:
            raise ValueError(f"{f.name}={_show(value)} has no effect with {reason}")


def _numbers(value: object) -> list[float]:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, numbers.Real):
        return [float(value)]
    if isinstance(value, (tuple, list)):
        return [v for item in value for v in _numbers(item)]
    return []


def _show(value: object) -> str:
    if isinstance(value, (tuple, list)):
        return ",".join(_show(v) for v in value)
    return str(value)
