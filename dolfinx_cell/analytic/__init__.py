"""Closed-form reference solutions (pure numpy/scipy; no dolfinx import).

* :mod:`.sphere` -- Lur'e's elastic sphere under ``sigma_r = sigma0 cos(phi)**n``
  (thesis Appendix 1, any even ``n``).
* :mod:`.creep` -- 1D creep/recovery of the SLS, Kelvin-Voigt and
  three-parameter fluid, and the exact response of a generalized Maxwell
  model to piecewise-constant stress.
"""

from __future__ import annotations

from .creep import (
    CreepCompliance,
    PronyParameters,
    creep_compliance,
    fluid3_as_prony,
    fluid3_creep,
    kv_as_prony,
    kv_creep,
    prony_creep,
    sls_as_prony,
    sls_creep,
)
from .sphere import (
    SphereSolution,
    cos_power_legendre,
    legendre_and_derivative,
    sphere_solution,
)

__all__ = [
    "CreepCompliance",
    "PronyParameters",
    "SphereSolution",
    "cos_power_legendre",
    "creep_compliance",
    "fluid3_as_prony",
    "fluid3_creep",
    "kv_as_prony",
    "kv_creep",
    "legendre_and_derivative",
    "prony_creep",
    "sls_as_prony",
    "sls_creep",
    "sphere_solution",
]
