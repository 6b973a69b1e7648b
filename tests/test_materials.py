"""Material constructors and the exact series reduction (no finite elements)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dolfinx_cell.analytic.creep import fluid3_creep, kv_creep, prony_creep, sls_creep
from dolfinx_cell.constitutive.fields import RadialProfile, Regionwise
from dolfinx_cell.constitutive.materials import (
    GeneralizedMaxwell,
    burgers,
    elastic,
    fluid3,
    kelvin_voigt,
    prony,
    sls,
    thesis_emulation,
)
from dolfinx_cell.constitutive.series import ConditioningWarning, in_series, operational_modulus

NU = 0.3
T = np.linspace(0.0, 40.0, 81)
EPS = np.finfo(float).eps


def creep(law: GeneralizedMaxwell, t=T, hist=((0.0, 1.0),)):
    return prony_creep(t, list(hist), float(law.E_inf),
                       [(float(b.modulus), float(b.tau)) for b in law.branches],
                       float(law.eta_inf))


def test_fluid3_exact_conversion_matches_series_and_closed_form():
    k, e1, e2 = 2.0, 3.0, 5.0
    f = fluid3(k, e1, e2, NU)
    # NOTES.md: η∞ = η1η2/(η1+η2), µM = η1² k/(η1+η2)², τM = (η1+η2)/k, µ∞ = 0
    assert f.eta_inf == pytest.approx(e1 * e2 / (e1 + e2), rel=1e-15)
    assert f.branches[0].modulus == pytest.approx(e1**2 * k / (e1 + e2) ** 2, rel=1e-15)
    assert f.branches[0].tau == pytest.approx((e1 + e2) / k, rel=1e-15)
    r = in_series(GeneralizedMaxwell(nu=NU, eta_inf=e1), kelvin_voigt(k, e2, NU))
    assert r.E_inf == 0.0 and len(r.branches) == 1
    assert r.eta_inf == pytest.approx(f.eta_inf, rel=1e-14)
    assert r.branches[0].modulus == pytest.approx(f.branches[0].modulus, rel=1e-12)
    assert r.branches[0].tau == pytest.approx(f.branches[0].tau, rel=1e-12)
    ref = fluid3_creep(T, 1.0, k, e1, e2, t_off=20.0)
    got = creep(f, hist=((0.0, 1.0), (20.0, 0.0)))
    assert np.max(np.abs(got - ref)) <= 1e-13 * np.max(np.abs(ref))
    # residual strain of the fluid: σ0 t_off/η1 plus the recovering Kelvin–Voigt part
    kv_left = (np.exp(k * 20.0 / e2) - 1.0) * np.exp(-k * T[-1] / e2) / k
    assert got[-1] == pytest.approx(20.0 / e1 + kv_left, rel=1e-12)


def test_sls_and_kv_closed_forms():
    law = sls(0.1, 0.2, 2.0, NU)
    ref = sls_creep(T, 0.01, 0.1, 0.2, 2.0, t_off=25.0)
    assert np.max(np.abs(creep(law, hist=((0, 0.01), (25.0, 0.0))) - ref)) <= 1e-14
    kv = kelvin_voigt(0.1, 2.0, NU)
    ref = kv_creep(T, 0.01, 0.1, 2.0, t_off=25.0)
    assert np.max(np.abs(creep(kv, hist=((0, 0.01), (25.0, 0.0))) - ref)) <= 1e-14


def test_burgers_creep_closed_form():
    E1, e1, E2, e2 = 1.0, 2.0, 3.0, 4.0
    b = burgers(E1, e1, E2, e2, NU)
    assert b.E_inf == 0.0 and b.eta_inf == 0.0 and len(b.branches) == 2
    ref = 1.0 / E1 + T / e1 + (1.0 - np.exp(-E2 * T / e2)) / E2
    assert np.max(np.abs(creep(b) - ref)) <= 50 * EPS * np.max(ref)


def test_series_operational_modulus_identity():
    """1/Q = Σ 1/Q_i at complex frequencies, for a three-element chain."""
    laws = [sls(1.0, 2.0, 3.0, NU), prony(0.5, [(1.0, 0.1), (2.0, 10.0)], NU),
            kelvin_voigt(4.0, 0.7, NU)]
    r = in_series(*laws)
    s = np.array([1e-3, 0.05 + 0.3j, 1.0, 7.0 - 2j, 1e3])
    ref = 1.0 / sum(1.0 / operational_modulus(law, s) for law in laws)
    assert np.max(np.abs(operational_modulus(r, s) - ref) / np.abs(ref)) <= 1e-12


def test_series_of_elastic_springs():
    r = in_series(elastic(2.0, NU), elastic(3.0, NU))
    assert r.E_inf == pytest.approx(1.2, rel=1e-15) and not r.branches


def test_series_rejects_bad_input():
    with pytest.raises(ValueError, match="Poisson"):
        in_series(elastic(1.0, 0.3), elastic(1.0, 0.2))
    with pytest.raises(ValueError, match="at least one"):
        in_series()


@pytest.mark.parametrize("big", [1e4, 1e6, 1e8, 1e10, 1e12])
def test_thesis_emulation_converges_in_1d(big):
    """The emulated KV and 3pF approach the exact laws as O(1/big) (no warning)."""
    k, e1, e2 = 2.0, 3.0, 5.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConditioningWarning)
        em = thesis_emulation("3pf", NU, big, k=k, eta1=e1, eta2=e2)
        kv = thesis_emulation("kv", NU, big, E=k, eta=e2)
    ref = fluid3_creep(T, 1.0, k, e1, e2)
    # the stiff springs add a compliance ~2/big; the 1/big spring limits the creep ~t²/(η1² big)
    bound = 10.0 * (1.0 / big + T[-1] ** 2 / (e1**2 * big)) + 1e3 * EPS * np.max(ref)
    assert np.max(np.abs(creep(em) - ref)) <= bound
    ref = kv_creep(T, 1.0, k, e2)
    assert np.max(np.abs(creep(kv) - ref)) <= 10.0 / big + 1e3 * EPS


def test_thesis_emulation_warns_beyond_double_precision():
    """big·eps above the physical moduli: the stiff spring is lost in round-off."""
    with pytest.warns(ConditioningWarning):
        thesis_emulation("kv", NU, 1e17, E=2.0, eta=5.0)


def test_validation_messages():
    with pytest.raises(ValueError, match="E0"):
        sls(-1.0, 1.0, 1.0, NU)
    with pytest.raises(ValueError, match="nu"):
        sls(1.0, 1.0, 1.0, 0.5)
    with pytest.raises(ValueError, match="eta"):
        kelvin_voigt(1.0, 0.0, NU)


@pytest.mark.parametrize(
    "field, fragment",
    [
        (RadialProfile(-1.0, 2.0, 0.8), "E0 must be > 0 everywhere, .* minimum is -1.0"),
        (Regionwise({"cortex": 1.0, "cyto": 0.0}), "minimum is 0.0"),
    ],
)
def test_field_parameters_are_validated(field, fragment):
    """A profile or regionwise field with a non-positive value is rejected before any mesh."""
    with pytest.raises(ValueError, match=fragment):
        sls(field, 0.2, 2.0, 0.49)
