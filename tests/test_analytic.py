"""Tests of the closed-form reference solutions in :mod:`dolfinx_cell.analytic`.

Tolerances and where they come from:

* ``RT`` (1e-12, relative): round-off.  The fields are sums of at most
  ~n/2 + 1 Legendre modes whose individual terms are O(m**2) larger than the
  sum only for m <= 24, so accumulated error stays ~1e3 * eps = 2e-13.
* Finite differences: central differences have an error ``C h**2 + O(h**4)``;
  the tests check that halving ``h`` divides the error by 4 (so it tends to
  zero, i.e. the closed form is the limit) rather than using a fixed number.
* Table 4.5: see :func:`test_table_4_5`.
"""

from __future__ import annotations

import math
from fractions import Fraction
from functools import reduce
from operator import mul

import numpy as np
import pytest
from numpy.polynomial import legendre as npleg
from scipy.integrate import solve_ivp

from dolfinx_cell.analytic import (  # noqa: I001
    CreepCompliance,
    PronyParameters,
    SphereSolution,
    cos_power_legendre,
    creep_compliance,
    fluid3_as_prony,
    fluid3_creep,
    kv_as_prony,
    kv_creep,
    prony_creep,
    sls_as_prony,
    sls_creep,
    sphere_solution,
)

EPS = np.finfo(float).eps
RT = 1e-12
NUS = (0.3, 0.49, 0.499)


# ----------------------------------------------------------------------------- Legendre
@pytest.mark.parametrize("n", [0, 2, 4, 6, 12, 24, 40])
def test_legendre_coefficients_exact(n: int) -> None:
    coeffs = cos_power_legendre(n)
    assert sorted(coeffs) == list(range(0, n + 1, 2))
    # P_m(1) = 1, so the coefficients of x**n sum to exactly 1**n = 1.
    assert sum(coeffs.values()) == 1
    # Against numpy's conversion and the orthogonality integral (Gauss-Legendre
    # with n + 1 nodes integrates x**n P_m, degree <= 2n, exactly).
    ref = npleg.poly2leg([0.0] * n + [1.0])
    x, w = npleg.leggauss(n + 1)
    for m in range(n + 1):
        c = float(coeffs.get(m, 0))
        assert c == pytest.approx(ref[m], rel=RT, abs=RT)
        pm = npleg.legval(x, [0.0] * m + [1.0])
        assert c == pytest.approx((2 * m + 1) / 2 * np.sum(w * x**n * pm), rel=1e-11, abs=1e-13)
    # Eq. A.4 (/3), A.19 (/35) and the textbook x^6 expansion (/231).
    worked = {2: (3, 1, 2), 4: (35, 7, 20, 8), 6: (231, 33, 110, 72, 16)}
    if n in worked:
        den, *num = worked[n]
        assert coeffs == {2 * i: Fraction(v, den) for i, v in enumerate(num)}


# ----------------------------------------------------------------------------- n = 2
def _n2_closed_form(nu: float, s: float, r0: float, r: np.ndarray, phi: np.ndarray):
    """Appendix 1, case 1 (eq. A.5, A.13-A.18), with s = sigma0/G."""
    a0 = -s / (12 * (1 + nu))  # A.5 (times r0**0)
    a2 = -s / (3 * (10 * nu + 14))  # A.14 (A_2 r0**2)
    b2 = s * (7 + 2 * nu) / (3 * (10 * nu + 14))  # A.15 (B_2 r0**0)
    rho, c = r / r0, np.cos(phi)
    p2, dp2 = 0.5 * (3 * c**2 - 1), -3 * c * np.sin(phi)
    # A.16 at general r, and the derived u_phi = [a (m+5-4nu) rho^3 + b rho] dP2/dphi.
    u_r = r0 * (a0 * (-2 + 4 * nu) * rho + (a2 * 12 * nu * rho**3 + 2 * b2 * rho) * p2)
    u_phi = r0 * (a2 * (7 - 4 * nu) * rho**3 + b2 * rho) * dp2
    # A.18 (surface): w/r0 = s/(2(1+nu)) [(1-2nu)/3 + (4nu-7)(1+nu)/(3(5nu+7))
    #                                    + (7-4nu)(1+nu)/(5nu+7) cos^2 phi]
    w_surface = s / (2 * (1 + nu)) * ((1 - 2 * nu) / 3 + (4 * nu - 7) * (1 + nu) / (
        3 * (5 * nu + 7)) + (7 - 4 * nu) * (1 + nu) / (5 * nu + 7) * c**2)
    # A.17 form, as an internal consistency check of the reconstruction.
    w_a17 = s * (1 - 2 * nu) / (6 * (1 + nu)) + s / 6 * (7 - 4 * nu) / (5 * nu + 7) * (3 * c**2 - 1)
    np.testing.assert_allclose(w_surface, w_a17, rtol=RT, atol=RT * abs(s))
    return (a0, a2, b2), u_r, u_phi, w_surface


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49, 0.499, -0.5])
@pytest.mark.parametrize(("G", "sigma0", "r0"), [(1.0, 1.0, 1.0), (30.0, -2.5, 7.5)])
def test_n2_matches_appendix_closed_form(nu: float, G: float, sigma0: float, r0: float) -> None:
    sol = sphere_solution(2, nu, sigma0=sigma0, G=G, r0=r0)
    r, phi = r0 * np.linspace(0.0, 1.0, 9)[:, None], np.linspace(0.0, np.pi, 13)[None, :]
    (a0, a2, b2), u_r, u_phi, w_surface = _n2_closed_form(nu, sigma0 / G, r0, r, phi)
    assert sol.modes()[0] == pytest.approx((a0, 0.0), rel=RT, abs=0.0)
    assert sol.modes()[2] == pytest.approx((a2, b2), rel=RT)
    scale, (got_r, got_phi) = abs(sigma0) / G * r0, sol.displacement(r, phi)
    np.testing.assert_allclose(got_r, u_r, rtol=0, atol=RT * scale)
    np.testing.assert_allclose(got_phi, u_phi, rtol=0, atol=RT * scale)
    got_w, _ = sol.displacement(r0, phi)
    np.testing.assert_allclose(got_w / r0, w_surface, rtol=0, atol=RT * abs(sigma0) / G)


# ----------------------------------------------------------------------------- Table 4.5
TABLE_4_5 = {2: (0.0244, -0.0117), 4: (0.0245, -0.0087), 6: (0.0231, -0.0068)}
S_TABLE = 0.1355  # sigma0/G, quoted to 4 decimals
HALF_UNIT = 0.5e-4  # half a unit in the 4th decimal place


@pytest.mark.parametrize("n", sorted(TABLE_4_5))
def test_table_4_5(n: int) -> None:
    """Analytical rows of Table 4.5 (nu = 0.49, r0 = 1).

    The strains are printed to 4 decimal places (0.0244, -0.0087: three
    significant figures for some entries, two for others), so rounding
    contributes up to 0.5e-4.  sigma0/G = 0.1355 is itself rounded to 4
    decimals (true value within +-0.5e-4) and the strain is linear in it,
    which adds |strain per unit sigma0/G| * 0.5e-4 (<= 9.1e-6).
    """
    unit = sphere_solution(n, 0.49, sigma0=1.0, G=1.0)
    sol = sphere_solution(n, 0.49, sigma0=S_TABLE, G=1.0)
    values = (sol.strain_axis, sol.strain_equator)
    per_units = (unit.strain_axis, unit.strain_equator)
    for printed, value, per_unit in zip(TABLE_4_5[n], values, per_units):
        assert abs(value - printed) <= HALF_UNIT + abs(per_unit) * HALF_UNIT


def test_table_4_5_single_load_level() -> None:
    """All six entries are consistent with one sigma0/G that rounds to 0.1355."""
    lo, hi = -math.inf, math.inf
    for n, printed in TABLE_4_5.items():
        unit = sphere_solution(n, 0.49)
        for v, per_unit in zip(printed, (unit.strain_axis, unit.strain_equator)):
            a, b = sorted(((v - HALF_UNIT) / per_unit, (v + HALF_UNIT) / per_unit))
            lo, hi = max(lo, a), min(hi, b)
    assert lo < hi
    assert lo < S_TABLE + HALF_UNIT and hi > S_TABLE - HALF_UNIT


# ----------------------------------------------------------------------------- surface
@pytest.mark.parametrize("n", [0, 2, 4, 6, 12, 24])
@pytest.mark.parametrize("nu", NUS)
def test_surface_traction(n: int, nu: float) -> None:
    sigma0, r0, phi = 2.0, 7.5, np.linspace(0.0, np.pi, 181)
    s_r, _, _, s_rphi = sphere_solution(n, nu, sigma0=sigma0, G=30.0, r0=r0).stress(r0, phi)
    np.testing.assert_allclose(s_r, sigma0 * np.cos(phi) ** n, rtol=0, atol=RT * sigma0)
    np.testing.assert_allclose(s_rphi, 0.0, rtol=0, atol=RT * sigma0)


@pytest.mark.parametrize("n", [0, 2, 4, 6, 12, 24])
@pytest.mark.parametrize("nu", NUS)
def test_mean_surface_displacement(n: int, nu: float) -> None:
    """Virial identity: int tr(sigma) dV = int x.t dA, and tr(sigma) = 3K div(u).

    Hence the surface mean of u_r is r0 sigma0 / (3K (n+1)), since the mean of
    cos(phi)**n over the sphere is 1/(n+1).
    """
    sigma0, G, r0 = 1.3, 2.0, 3.0
    sol = sphere_solution(n, nu, sigma0=sigma0, G=G, r0=r0)
    x, w = npleg.leggauss(n + 2)  # exact for the degree-n polynomial u_r(r0, x)
    u_r, _ = sol.displacement(r0, np.arccos(x))
    bulk = 2 * G * (1 + nu) / (3 * (1 - 2 * nu))
    expected = r0 * sigma0 / (3 * bulk * (n + 1))
    assert 0.5 * np.sum(w * u_r) == pytest.approx(expected, rel=1e-11)


@pytest.mark.parametrize("nu", NUS + (0.0, -0.4))
def test_n0_hydrostatic(nu: float) -> None:
    sigma0, G, r0 = -3.0, 5.0, 2.0
    sol = sphere_solution(0, nu, sigma0=sigma0, G=G, r0=r0)
    r, phi = np.linspace(0.0, r0, 7)[:, None], np.linspace(0.0, np.pi, 5)[None, :]
    u_r, u_phi = sol.displacement(r, phi)
    expected = sigma0 * r * (1 - 2 * nu) / (2 * G * (1 + nu)) + 0 * phi
    np.testing.assert_allclose(u_r, expected, rtol=RT, atol=RT * abs(sigma0) / G * r0)
    assert np.all(u_phi == 0.0)
    for comp in sol.stress(r, phi)[:3]:
        np.testing.assert_allclose(comp, sigma0, rtol=RT)
    np.testing.assert_allclose(sol.stress(r, phi)[3], 0.0, atol=RT * abs(sigma0))
    assert sol.strain_axis == pytest.approx(sol.strain_equator, rel=RT)


# ----------------------------------------------------------------------------- geometry
@pytest.mark.parametrize("n", [2, 8])
def test_cylindrical_components_and_scaling(n: int) -> None:
    sol = sphere_solution(n, 0.45, sigma0=0.7, G=3.0, r0=2.0)
    ref = sphere_solution(n, 0.45, sigma0=0.7, G=3.0, r0=1.0)
    rho, z = np.linspace(0.0, 1.4, 8)[:, None], np.linspace(-1.4, 1.4, 9)[None, :]
    u_rho, u_z = sol.displacement_rz(rho, z)
    # Scaling: lengths scale with r0 at fixed sigma0/G.
    scaled = 2.0 * np.array(ref.displacement_rz(rho / 2.0, z / 2.0))
    np.testing.assert_allclose((u_rho, u_z), scaled, rtol=RT, atol=RT)
    # Even modes: mirror symmetry about z = 0; no radial motion on the axis.
    mirrored = sol.displacement_rz(rho, -z)
    np.testing.assert_allclose(mirrored, (u_rho, -u_z), rtol=RT, atol=RT)
    np.testing.assert_allclose(u_rho[0], 0.0, atol=RT)
    # Poles and equator agree with the spherical radial component.
    assert sol.displacement_rz(0.0, 2.0)[1] == pytest.approx(2.0 * sol.strain_axis, rel=RT)
    assert sol.displacement_rz(2.0, 0.0)[0] == pytest.approx(2.0 * sol.strain_equator, rel=RT)
    assert sol.displacement_rz(0.0, 0.0) == (0.0, 0.0)  # centre: fixed, stresses finite
    assert all(np.isfinite(c) for c in sol.stress(0.0, 0.3))


def _u_cartesian(sol: SphereSolution, pts: np.ndarray) -> np.ndarray:
    x, y, z = pts[..., 0], pts[..., 1], pts[..., 2]
    rho = np.hypot(x, y)
    (u_rho, u_z), safe = sol.displacement_rz(rho, z), np.where(rho > 0, rho, 1.0)
    return np.stack([u_rho * x / safe, u_rho * y / safe, u_z], axis=-1)


def _navier_residual(sol: SphereSolution, pts: np.ndarray, h: float, nu: float):
    """FD residual of lap(u) + grad(div u)/(1-2nu), and max |u| (round-off scale)."""
    e = np.eye(3) * h

    def u(shift):
        return _u_cartesian(sol, pts + shift)

    hess = np.empty(pts.shape[:-1] + (3, 3, 3))  # [..., component, i, j]
    for i in range(3):
        hess[..., :, i, i] = (u(e[i]) - 2 * u(0.0) + u(-e[i])) / h**2
        for j in range(i + 1, 3):
            f = (u(e[i] + e[j]) - u(e[i] - e[j]) - u(e[j] - e[i]) + u(-e[i] - e[j])) / (4 * h**2)
            hess[..., :, i, j] = hess[..., :, j, i] = f
    lap = np.einsum("...kii->...k", hess)
    grad_div = np.einsum("...jji->...i", hess)
    return lap + grad_div / (1 - 2 * nu), np.max(np.abs(u(0.0)))


@pytest.mark.parametrize("n", [2, 4, 6, 12])
@pytest.mark.parametrize("nu", NUS)
def test_navier_equilibrium(n: int, nu: float) -> None:
    """The central-difference residual must be pure O(h^2) truncation (or round-off).

    Each stencil's error is h^2/12 u'''' + O(h^4), so R(h/2) = R(h)/4 up to a relative
    O((d h)^2) correction, d = n + 1 the polynomial degree; a field violating Navier's
    equations would leave R -> const (ratio 1).  For n <= 2 (cubic field) the stencils are
    exact: only round-off ~ eps |u| / h^2, times 1/(1-2nu) and ~16 stencil terms, remains.
    """
    sol, h = sphere_solution(n, nu, sigma0=1.0, G=1.0), 0.02
    pts = np.random.default_rng(7).uniform(-0.5, 0.5, size=(25, 3))
    r1, umax = _navier_residual(sol, pts, h, nu)
    r2, _ = _navier_residual(sol, pts, h / 2, nu)
    floor = 16 * EPS * umax / (h / 2) ** 2 / (1 - 2 * nu)
    if n <= 2:
        assert np.max(np.abs(r1)) <= floor and np.max(np.abs(r2)) <= floor
        return
    rich = (4 * r2 - r1) / 3  # O(h^4) part
    assert np.max(np.abs(rich)) <= ((n + 1) * h) ** 2 * np.max(np.abs(r1)) + floor
    assert np.max(np.abs(r2)) / np.max(np.abs(r1)) == pytest.approx(0.25, abs=0.01)
    # Negative control: with a wrong Poisson ratio the residual does not shrink.
    w1, _ = _navier_residual(sol, pts, h, nu - 0.05)
    w2, _ = _navier_residual(sol, pts, h / 2, nu - 0.05)
    assert np.max(np.abs(w2)) / np.max(np.abs(w1)) > 0.9


def _fd_stress(sol: SphereSolution, r: np.ndarray, phi: np.ndarray, h: float) -> np.ndarray:
    """Stress from central differences of the displacement (spherical strains)."""
    u_r, u_phi = sol.displacement(r, phi)
    urp, upp = sol.displacement(r + h, phi)
    urm, upm = sol.displacement(r - h, phi)
    urP, upP = sol.displacement(r, phi + h)
    urM, upM = sol.displacement(r, phi - h)
    e_r = (urp - urm) / (2 * h)
    e_phi = ((upP - upM) / (2 * h) + u_r) / r
    e_theta = (u_r + u_phi / np.tan(phi)) / r
    e_rphi = 0.5 * ((urP - urM) / (2 * h) / r + (upp - upm) / (2 * h) - u_phi / r)
    lam = 2 * sol.G * sol.nu / (1 - 2 * sol.nu)
    tr = e_r + e_phi + e_theta
    two_g = 2 * sol.G
    return np.array([lam * tr + two_g * e for e in (e_r, e_phi, e_theta)] + [two_g * e_rphi])


@pytest.mark.parametrize("n", [2, 4, 6, 12, 24])
@pytest.mark.parametrize("nu", NUS)
def test_stress_matches_fd_of_displacement(n: int, nu: float) -> None:
    """Closed-form stresses are the h -> 0 limit of FD stresses (error ratio 1/4)."""
    sol = sphere_solution(n, nu, sigma0=1.5, G=2.0, r0=3.0)
    rng = np.random.default_rng(3)
    r, phi = 3.0 * rng.uniform(0.2, 1.0, 40), rng.uniform(0.1, np.pi - 0.1, 40)
    exact, h = np.array(sol.stress(r, phi)), 1e-3
    e1, e2 = (_fd_stress(sol, r, phi, step) - exact for step in (h, h / 2))
    assert np.max(np.abs(e2)) / np.max(np.abs(e1)) == pytest.approx(0.25, abs=0.01)
    # Richardson combination removes the h^2 term: residual O(h^4) + round-off.
    assert np.max(np.abs((4 * e2 - e1) / 3)) <= 1e-3 * np.max(np.abs(e1))


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: sphere_solution(3, 0.3), r"n must be an even integer in \[0, 100\], got n=3"),
        (lambda: sphere_solution(102, 0.3), r"n must be an even integer in \[0, 100\], got n=102"),
        (lambda: sphere_solution(-2, 0.3), "n=-2"),
        (lambda: sphere_solution(2.0, 0.3), "n must be an even integer"),
        (lambda: sphere_solution(True, 0.3), "n must be an even integer"),
        (lambda: sphere_solution(2, 0.5), r"nu must lie in \(-1, 0.5\), got nu=0.5"),
        (lambda: sphere_solution(2, -1.0), "nu=-1.0"),
        (lambda: sphere_solution(2, math.nan), "nu must lie"),
        (lambda: sphere_solution(2, 0.3, E=-1), "E must be > 0, got E=-1"),
        (lambda: sphere_solution(2, 0.3, G=0.0), "G must be > 0, got G=0.0"),
        (lambda: sphere_solution(2, 0.3, E=1.0, G=1.0), "exactly one of E or G"),
        (lambda: sphere_solution(2, 0.3, r0=0.0), "r0 must be > 0"),
        (lambda: sphere_solution(2, 0.3, sigma0=math.inf), "sigma0 must be finite"),
        (lambda: SphereSolution(n=5, nu=0.3, G=1.0, sigma0=1.0), "n=5"),
        (lambda: SphereSolution(n=2, nu=0.3, G=-1.0, sigma0=1.0), "G must be > 0"),
        (lambda: prony_creep(1.0, [(0.0, 1.0)], -1.0), "mu_inf must be >= 0, got mu_inf=-1.0"),
        (lambda: prony_creep(1.0, [(0.0, 1.0)], 1.0, [(1.0, 0.0)]), r"branches\[0\] tau"),
        (lambda: prony_creep(1.0, [(0.0, 1.0)], 1.0, eta_inf=-2), "eta_inf must be >= 0"),
        (lambda: prony_creep(1.0, [(0.0, 1.0)], 0.0), "no stiffness"),
        (lambda: prony_creep(1.0, [(1.0, 1.0), (1.0, 0.0)], 1.0), "strictly increasing"),
        (lambda: sls_creep(1.0, 1.0, 0.0, 1.0, 1.0), "mu0 must be > 0, got mu0=0.0"),
        (lambda: kv_creep(1.0, 1.0, 1.0, -3.0), "eta must be > 0, got eta=-3.0"),
        (lambda: fluid3_creep(1.0, 1.0, 1.0, 1.0, 1.0, t_off=0.0), "t_off must be > 0"),
        (lambda: kv_creep(1.0, "x", 1.0, 1.0), "sigma0 must be finite"),
    ],
)
def test_validation(call, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()


def test_sphere_moduli_and_frozen() -> None:
    assert sphere_solution(2, 0.25, E=5.0).G == pytest.approx(2.0, rel=RT)
    assert sphere_solution(2, 0.25).G == 1.0
    with pytest.raises(AttributeError):
        sphere_solution(2, 0.25).n = 4  # type: ignore[misc]


# ----------------------------------------------------------------------------- creep
# Literal creep compliances (NOTES.md, thesis eq. 57-67), zero for t < 0.
def _j_sls(t, mu0, mu1, eta1):
    tau, tp = eta1 * (mu0 + mu1) / (mu0 * mu1), np.maximum(t, 0)
    return np.where(t >= 0, (1 - mu1 / (mu0 + mu1) * np.exp(-tp / tau)) / mu0, 0.0)


def _j_kv(t, E, eta):
    return np.where(t >= 0, (1 - np.exp(-E * np.maximum(t, 0) / eta)) / E, 0.0)


def _j_3pf(t, k, eta1, eta2):
    tp = np.maximum(t, 0)
    return np.where(t >= 0, tp / eta1 + (1 - np.exp(-k * tp / eta2)) / k, 0.0)


# (creep function, Prony equivalent, literal J, parameters, t_off, J(0+), J(inf) or
#  None for a fluid, strain left long after unloading per unit sigma0)
CREEP_CASES = {
    "sls-benchmark": (sls_creep, sls_as_prony, _j_sls, (0.1, 0.2, 2.0), 17.3, 1 / 0.3, 10.0, 0.0),
    "sls": (sls_creep, sls_as_prony, _j_sls, (1.0, 5.0, 0.3), 0.7, 1 / 6.0, 1.0, 0.0),
    "kv-neutrophil": (kv_creep, kv_as_prony, _j_kv, (30.3, 407.8), 30.0, 0.0, 1 / 30.3, 0.0),
    "kv": (kv_creep, kv_as_prony, _j_kv, (2.0, 0.5), 3.0, 0.0, 0.5, 0.0),
}
_F3 = (fluid3_creep, fluid3_as_prony, _j_3pf)  # Table 4.2 cortex (2.5 s), cytoplasm, (0.2 s)
for _name, _p, _t_off in [("3pf-cortex", (150.0, 1500.0, 7.5), 2.5), ("3pf-cyto",
                          (20.0, 120.0, 65.0), 0.2), ("3pf-0.2s", (135.0, 60.0, 8.0), 2.5)]:
    CREEP_CASES[_name] = (*_F3, _p, _t_off, 0.0, None, _t_off / _p[1])
F3 = [c[3] for c in CREEP_CASES.values() if c[0] is fluid3_creep]


@pytest.mark.parametrize("unload", [False, True])
@pytest.mark.parametrize("case", sorted(CREEP_CASES))
def test_creep_formula_and_prony(case: str, unload: bool) -> None:
    """Each closed form equals the literal formula and the generalized-Maxwell solver."""
    func, to_prony, j_lit, p, t_off, *_ = CREEP_CASES[case]
    t_off, sigma0 = (t_off if unload else None), 0.01
    t = np.linspace(-1.0, 8.0 * (t_off or 5.0), 301)
    got = func(t, sigma0, *p, t_off=t_off)
    expected = sigma0 * j_lit(t, *p)
    hist = [(0.0, sigma0)]
    if unload:
        expected = expected - sigma0 * j_lit(t - t_off, *p)
        hist.append((t_off, 0.0))
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(got, expected, rtol=0, atol=RT * scale)
    pp = to_prony(*p)
    np.testing.assert_allclose(prony_creep(t, hist, pp.mu_inf, pp.branches, pp.eta_inf), got,
                               rtol=0, atol=RT * scale)
    assert np.all(got[t < 0] == 0.0)


@pytest.mark.parametrize("case", sorted(CREEP_CASES))
def test_creep_limits_and_unloading(case: str) -> None:
    """t -> 0+, t -> inf, the jump -sigma0 J(0+) at t_off, and the residual strain."""
    func, _, _, p, t_off, j0, j_inf, residual = CREEP_CASES[case]
    sigma0 = 2.0
    assert func(0.0, sigma0, *p) == pytest.approx(sigma0 * j0, rel=RT, abs=0.0)
    big = 1e6 * t_off
    if j_inf is not None:
        assert func(big, sigma0, *p) == pytest.approx(sigma0 * j_inf, rel=RT)
    else:  # 3pF: slope sigma0/eta1 plus sigma0/k; cancellation costs eps*k*big/eta1 < 1e-10
        k, eta1, _ = p
        assert func(big, sigma0, *p) - sigma0 * big / eta1 == pytest.approx(sigma0 / k, rel=1e-9)
    before = func(t_off * (1 - 1e-14), sigma0, *p, t_off=t_off)
    at = func(t_off, sigma0, *p, t_off=t_off)
    # Only the instantaneous compliance can jump; 1e-14 of t_off of creep adds <= 1e-12.
    assert at - before == pytest.approx(-sigma0 * j0, rel=1e-9, abs=1e-12 * abs(at))
    late = func(big, sigma0, *p, t_off=t_off)
    assert late == pytest.approx(sigma0 * residual, rel=1e-9, abs=RT * sigma0)


def test_kv_recovery_eq_67_and_sls_time_constant() -> None:
    E, eta, t_off, sigma0 = 30.3, 407.8, 30.0, 2.5
    t = np.linspace(t_off, 120.0, 50)
    eq67 = sigma0 / E * (np.exp(E * t_off / eta) - 1) * np.exp(-E * t / eta)
    np.testing.assert_allclose(kv_creep(t, sigma0, E, eta, t_off=t_off), eq67, rtol=1e-11)
    # Benchmark SLS of sect. 3.2.5: tau_c = 30.
    eps = sls_creep(30.0, 0.01, 0.1, 0.2, 2.0)
    assert eps == pytest.approx(0.1 * (1 - 2 / 3 * math.exp(-1)), rel=RT)


def _q_3pf(s, k, eta1, eta2):
    """s * (Laplace transform of the relaxation modulus) of the 3pF: 1/(s J(s))."""
    return 1.0 / (s * (1 / (eta1 * s**2) + 1 / (s * (k + eta2 * s))))


def _q_prony(s, pp: PronyParameters):
    return pp.mu_inf + pp.eta_inf * s + sum(mu * s * tau / (1 + s * tau) for mu, tau in pp.branches)


@pytest.mark.parametrize("p", F3)
def test_fluid3_equivalence(p) -> None:
    """NOTES.md's claim: 3pF == dashpot eta1*eta2/(eta1+eta2) || Maxwell(mu_M, tau_M)."""
    k, eta1, eta2 = p
    pp = fluid3_as_prony(*p)
    assert pp.mu_inf == 0.0
    assert pp.eta_inf == pytest.approx(eta1 * eta2 / (eta1 + eta2), rel=RT)
    ((mu_m, tau_m),) = pp.branches
    assert mu_m == pytest.approx(eta1**2 * k / (eta1 + eta2) ** 2, rel=RT)
    assert tau_m == pytest.approx((eta1 + eta2) / k, rel=RT)
    s = np.array([1e-3, 0.1, 1.0, 7.0, 1e3]) * k / eta2 * np.array([[1.0], [1 + 2j]])
    np.testing.assert_allclose(_q_prony(s, pp), _q_3pf(s, *p), rtol=1e-11)
    cc = creep_compliance(pp)
    assert cc.j0 == 0.0
    assert cc.fluidity == pytest.approx(1 / eta1, rel=1e-12)
    assert sorted(cc.rates) == pytest.approx([0.0, k / eta2], rel=1e-12, abs=0.0)


# ----------------------------------------------------------------------------- prony
BRANCHES = [(1.0, 0.1), (0.3, 2.0), (2.0, 30.0)]
HISTORY = [(0.0, 1.0), (1.5, -0.5), (4.0, 2.0), (10.0, 0.0)]


def _ode_reference(t_eval, history, mu_inf, branches, eta_inf):
    """Integrate sigma = mu_inf eps + eta_inf eps' + sum h_j, h_j' = mu_j eps' - h_j/tau_j."""
    mu, tau = np.array(branches).T
    y, out, prev = np.zeros(1 + mu.size), np.zeros_like(t_eval), 0.0  # y = (eps, h_1..h_p)
    bounds = [h[0] for h in history] + [t_eval[-1] + 1.0]
    for (t0, sig), t1 in zip(history, bounds[1:]):
        if eta_inf == 0.0:  # instantaneous elastic jump
            de = (sig - prev) / (mu_inf + mu.sum())
            y = y + np.concatenate([[de], mu * de])

        def rhs(_t, y, sig=sig):
            h = y[1:]  # eps' from d/dt of the stress balance (eta_inf = 0) or from it directly
            de = ((sig - mu_inf * y[0] - h.sum()) / eta_inf if eta_inf > 0.0
                  else np.sum(h / tau) / (mu_inf + mu.sum()))
            return np.concatenate([[de], mu * de - h / tau])

        mask = (t_eval >= t0) & (t_eval < t1)
        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-12, atol=1e-14,
                        t_eval=np.append(t_eval[mask], t1))
        out[mask], y, prev = sol.y[0, :-1], sol.y[:, -1], sig
    return out


@pytest.mark.parametrize("mu_inf", [0.0, 0.5])
@pytest.mark.parametrize("eta_inf", [0.0, 0.7])
def test_prony_against_ode(mu_inf: float, eta_inf: float) -> None:
    """Integrator tolerance 1e-12 over ~1e3 steps bounds the reference error by ~1e-9."""
    t = np.linspace(-1.0, 40.0, 400)
    got = prony_creep(t, HISTORY, mu_inf, BRANCHES, eta_inf)
    ref = _ode_reference(t, HISTORY, mu_inf, BRANCHES, eta_inf)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * np.max(np.abs(ref)))
    assert np.all(got[t < 0] == 0.0)


@pytest.mark.parametrize("mu_inf", [0.0, 0.5])
@pytest.mark.parametrize("eta_inf", [0.0, 0.7])
def test_prony_poles_and_laplace(mu_inf: float, eta_inf: float) -> None:
    """Rates are minus the roots of N(s), and L[J](s) = 1/(s Q(s)) exactly."""
    pp, poly = PronyParameters(mu_inf, tuple(BRANCHES), eta_inf), np.polynomial.Polynomial
    cc = creep_compliance(pp)
    factors = [poly([1.0, tau]) for _, tau in BRANCHES]  # 1 + s tau_j
    den = reduce(mul, factors)  # N(s) = Q(s) D(s), D = prod(1 + s tau_j)
    num = poly([mu_inf, eta_inf]) * den
    num = num + sum(poly([0.0, mu * tau]) * (den // f) for (mu, tau), f in zip(BRANCHES, factors))
    roots = num.roots()
    assert np.all(np.abs(roots.imag) <= 1e-10 * np.abs(roots))
    assert np.sort(cc.rates) == pytest.approx(np.sort(-roots.real), rel=1e-9, abs=1e-12)
    s = np.array([0.05, 0.3, 1.0, 4.0, 25.0]) * np.array([[1.0], [1 - 0.7j]])
    lj = cc.j0 / s + sum(w / (s * (s + lam)) for w, lam in zip(cc.weights, cc.rates))
    np.testing.assert_allclose(lj, 1.0 / (s * _q_prony(s, pp)), rtol=1e-11)
    assert all(w >= 0.0 for w in cc.weights)
    assert cc.j0 == pytest.approx(0.0 if eta_inf else 1 / (mu_inf + 3.3), rel=RT)
    if mu_inf > 0:
        assert cc.equilibrium == pytest.approx(1 / mu_inf, rel=1e-12)
    else:
        assert cc.fluidity == pytest.approx(1 / (eta_inf + sum(m * t for m, t in BRANCHES)))


def test_prony_maxwell_fluid_and_scalar() -> None:
    eps = prony_creep(np.array([0.0, 3.0]), [(0.0, 2.0)], 0.0, [(4.0, 0.5)])
    np.testing.assert_allclose(eps, [2.0 / 4.0, 2.0 / 4.0 + 2.0 * 3.0 / 2.0], rtol=RT)
    assert np.ndim(prony_creep(1.0, [(0.0, 1.0)], 1.0)) == 0
    assert prony_creep(1.0, [(0.0, 1.0)], 2.0) == pytest.approx(0.5, rel=RT)
    assert isinstance(creep_compliance(PronyParameters(2.0)), CreepCompliance)

