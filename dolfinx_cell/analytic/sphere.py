"""Lur'e's solution for an elastic sphere under the optical-stretcher load.

A homogeneous, isotropic, linear elastic solid sphere of radius ``r0``
(shear modulus ``G``, Poisson ratio ``nu``) carries on its surface the
axisymmetric traction

    sigma_r(r0, phi) = sigma0 * cos(phi)**n,    sigma_rphi(r0, phi) = 0,

for an even integer ``n >= 0``, where ``phi`` is the polar angle measured
from the symmetry (z, laser) axis.  This is Appendix 1 of Teo (2008),
generalised from the worked cases n = 2, 4, 6 to any even ``n``.

Representation
--------------
Everything is nondimensionalised by ``r0``: ``rho = r / r0``.  With
``x = cos(phi)`` and Legendre polynomials ``P_m`` (even ``m <= n``)::

    u_r / r0    = sum_m [a_m (m+1)(m-2+4nu) rho**(m+1) + b_m m rho**(m-1)] P_m(x)
    u_phi / r0  = sum_m [a_m (m+5-4nu) rho**(m+1)      + b_m   rho**(m-1)] dP_m/dphi
    sigma_r/2G  = sum_m [a_m (m+1)(m**2-m-2-2nu) rho**m + b_m m(m-1) rho**(m-2)] P_m
    sigma_rphi/2G = sum_m [a_m (m**2+2m-1+2nu) rho**m   + b_m (m-1) rho**(m-2)] dP_m/dphi

with ``a_m = A_m r0**m`` and ``b_m = B_m r0**(m-2)`` the nondimensional
forms of Lur'e's constants (eq. A.1-A.3).  The ``b_m`` term is the gradient
of the harmonic ``rho**m P_m``; the ``a_m`` term is
``(m+5-4nu) rho**2 grad(h) - ((4m+2)(1-2nu)+2m) x h`` with the same
harmonic ``h``, which satisfies Navier's equations identically.  Its
tangential component gives the ``u_phi`` formula above (derived here; the
thesis only prints ``u_r``).  The divergence of the field is
``-2(1-2nu)(2m+3)(m+1) a_m rho**m P_m`` and the hoop strains follow from
``eps_phi = (d u_phi/dphi + u_r)/r`` and ``eps_theta = (u_phi cot(phi) + u_r)/r``.

Boundary conditions: ``cos(phi)**n = sum_m c_m P_m`` with exact rational
``c_m``; for each ``m >= 2`` the pair (``sigma_r`` coefficient
``= c_m sigma0 / 2G``, ``sigma_rphi`` coefficient ``= 0``) is a 2x2 linear
system for ``(a_m, b_m)``; for ``m = 0`` only ``a_0`` appears.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..validation import check_even_n, check_finite, check_nu, check_positive

__all__ = [
    "SphereSolution",
    "cos_power_legendre",
    "legendre_and_derivative",
    "sphere_solution",
]


def cos_power_legendre(n: int) -> dict[int, Fraction]:
    """Exact Legendre coefficients of ``x**n`` for even ``n``.

    Uses the closed form

        x**n = sum_{m even <= n} (2m+1) n! / (2**k k! (n+m+1)!!) P_m(x),

    with ``k = (n - m) / 2``.

    Args:
        n: Even integer >= 0.

    Returns:
        Mapping ``m -> c_m`` (exact fractions) for ``m = 0, 2, ..., n``.

    Raises:
        ValueError: If ``n`` is not an even integer >= 0.
    """
    n = check_even_n(n)
    coeffs: dict[int, Fraction] = {}
    for m in range(0, n + 1, 2):
        k = (n - m) // 2
        double_fact = math.prod(range(n + m + 1, 0, -2))
        coeffs[m] = Fraction(
            (2 * m + 1) * math.factorial(n), 2**k * math.factorial(k) * double_fact
        )
    return coeffs


def legendre_and_derivative(m_max: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate ``P_m(x)`` and ``P_m'(x)`` for ``m = 0..m_max`` by recurrence.

    Args:
        m_max: Highest degree (>= 0).
        x: Points, any shape (normally ``|x| <= 1``).

    Returns:
        ``(P, dP)`` with shape ``(m_max + 1,) + x.shape``; ``dP`` is the
        derivative with respect to ``x``.
    """
    x = np.asarray(x, dtype=float)
    p = np.empty((m_max + 1,) + x.shape)
    dp = np.empty_like(p)
    p[0] = 1.0
    dp[0] = 0.0
    if m_max >= 1:
        p[1] = x
        dp[1] = 1.0
    for k in range(1, m_max):
        # Bonnet: (k+1) P_{k+1} = (2k+1) x P_k - k P_{k-1};
        # derivative: P'_{k+1} = P'_{k-1} + (2k+1) P_k.
        p[k + 1] = ((2 * k + 1) * x * p[k] - k * p[k - 1]) / (k + 1)
        dp[k + 1] = dp[k - 1] + (2 * k + 1) * p[k]
    return p, dp


@dataclass(frozen=True)
class SphereSolution:
    """Elastic sphere under ``sigma_r = sigma0 cos(phi)**n`` on ``r = r0``.

    The displacement and stress fields are polynomials in Cartesian
    coordinates; evaluating outside the sphere returns their analytic
    continuation (useful for mesh nodes that sit a round-off outside).

    Attributes:
        n: Even load exponent, ``n >= 0``.
        nu: Poisson ratio, ``-1 < nu < 0.5``.
        G: Shear modulus, ``> 0``.
        sigma0: Peak surface traction (tension positive).
        r0: Sphere radius, ``> 0``.
    """

    n: int
    nu: float
    G: float
    sigma0: float
    r0: float = 1.0

    def __post_init__(self) -> None:
        """Validate the parameters (raises ``ValueError``)."""
        check_even_n(self.n)
        check_nu(self.nu)
        check_positive("G", self.G)
        check_finite("sigma0", self.sigma0)
        check_positive("r0", self.r0)

    def modes(self) -> dict[int, tuple[float, float]]:
        """Nondimensional Lur'e constants for every even mode ``m <= n``.

        Returns:
            Mapping ``m -> (a_m, b_m)`` with ``a_m = A_m r0**m`` and
            ``b_m = B_m r0**(m-2)`` (see the module docstring); both carry the
            factor ``sigma0 / G``.  ``b_0 = 0``.
        """
        nu = float(self.nu)
        s = float(self.sigma0) / (2.0 * float(self.G))
        out: dict[int, tuple[float, float]] = {}
        for m, c in cos_power_legendre(self.n).items():
            rhs = float(c) * s
            if m == 0:
                # sigma_r/2G = a_0 (-2 - 2nu) = c_0 sigma0/2G.
                out[0] = (-rhs / (2.0 * (1.0 + nu)), 0.0)
                continue
            # [[s11, s12], [t11, t12]] (a, b)^T = (rhs, 0)^T, solved by Cramer.
            s11 = (m + 1) * (m * m - m - 2 - 2 * nu)
            s12 = m * (m - 1)
            t11 = m * m + 2 * m - 1 + 2 * nu
            t12 = m - 1
            det = s11 * t12 - s12 * t11  # = -2 (m-1)(m^2+m+1+nu(2m+1)) != 0
            out[m] = (rhs * t12 / det, -rhs * t11 / det)
        return out

    def _fields(
        self, r: np.ndarray, phi: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Nondimensional displacement and stress fields.

        Returns:
            ``(u_r, u_phi, s_r, s_phi, s_theta, s_rphi)`` with displacements
            divided by ``r0`` and stresses divided by ``2G``.
        """
        r_arr, phi_arr = np.broadcast_arrays(
            np.asarray(r, dtype=float), np.asarray(phi, dtype=float)
        )
        rho = r_arr / float(self.r0)
        x = np.cos(phi_arr)
        sin_phi = np.sin(phi_arr)
        nu = float(self.nu)
        p, dp = legendre_and_derivative(self.n, x)
        shape = rho.shape
        u_r = np.zeros(shape)
        u_phi = np.zeros(shape)
        s_r = np.zeros(shape)
        s_phi = np.zeros(shape)
        s_theta = np.zeros(shape)
        s_rphi = np.zeros(shape)
        for m, (a, b) in self.modes().items():
            pm = p[m]
            dpm_dphi = -sin_phi * dp[m]  # dP_m(cos phi)/dphi
            cot_dpm = -x * dp[m]  # cot(phi) dP_m/dphi, regular on the axis
            d2pm = -m * (m + 1) * pm - cot_dpm  # Legendre ODE in phi
            rho_m = rho**m
            # Radial profiles; "_over" = profile / rho (kept polynomial).
            u_over = a * (m + 1) * (m - 2 + 4 * nu) * rho_m
            v_over = a * (m + 5 - 4 * nu) * rho_m
            sr = a * (m + 1) * (m * m - m - 2 - 2 * nu) * rho_m
            srp = a * (m * m + 2 * m - 1 + 2 * nu) * rho_m
            if m >= 2:
                rho_m2 = rho ** (m - 2)
                u_over = u_over + b * m * rho_m2
                v_over = v_over + b * rho_m2
                sr = sr + b * m * (m - 1) * rho_m2
                srp = srp + b * (m - 1) * rho_m2
            # lambda div(u) / 2G = nu/(1-2nu) div(u); div of the b-term is 0.
            lam_div = -2.0 * nu * (2 * m + 3) * (m + 1) * a * rho_m
            u_r += rho * u_over * pm
            u_phi += rho * v_over * dpm_dphi
            s_r += sr * pm
            s_rphi += srp * dpm_dphi
            s_phi += lam_div * pm + v_over * d2pm + u_over * pm
            s_theta += lam_div * pm + v_over * cot_dpm + u_over * pm
        return u_r, u_phi, s_r, s_phi, s_theta, s_rphi

    def displacement(self, r: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spherical displacement components.

        Args:
            r: Radial distance from the centre (same units as ``r0``).
            phi: Polar angle from the symmetry axis, radians.

        Returns:
            ``(u_r, u_phi)`` broadcast to the common shape of ``r`` and ``phi``.
        """
        u_r, u_phi, *_ = self._fields(r, phi)
        scale = float(self.r0)
        return u_r * scale, u_phi * scale

    def displacement_rz(self, rho: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylindrical displacement components at cylindrical coordinates.

        Args:
            rho: Distance from the symmetry axis (``>= 0`` for the usual
                meridian half-plane; negative values give the mirror image).
            z: Coordinate along the symmetry axis, origin at the centre.

        Returns:
            ``(u_rho, u_z)`` broadcast to the common shape of ``rho`` and ``z``.
        """
        rho_arr, z_arr = np.broadcast_arrays(
            np.asarray(rho, dtype=float), np.asarray(z, dtype=float)
        )
        r = np.hypot(rho_arr, z_arr)
        phi = np.arctan2(rho_arr, z_arr)
        u_r, u_phi = self.displacement(r, phi)
        s, c = np.sin(phi), np.cos(phi)
        return u_r * s + u_phi * c, u_r * c - u_phi * s

    def stress(
        self, r: np.ndarray, phi: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Spherical stress components.

        Args:
            r: Radial distance from the centre.
            phi: Polar angle from the symmetry axis, radians.

        Returns:
            ``(sigma_r, sigma_phi, sigma_theta, sigma_rphi)``.
        """
        _, _, s_r, s_phi, s_theta, s_rphi = self._fields(r, phi)
        two_g = 2.0 * float(self.G)
        return s_r * two_g, s_phi * two_g, s_theta * two_g, s_rphi * two_g

    @property
    def strain_axis(self) -> float:
        """``u_r(r0, 0) / r0``: relative change of the axial diameter."""
        u_r, _ = self.displacement(float(self.r0), 0.0)
        return float(u_r) / float(self.r0)

    @property
    def strain_equator(self) -> float:
        """``u_r(r0, pi/2) / r0``: relative change of the equatorial diameter."""
        u_r, _ = self.displacement(float(self.r0), 0.5 * math.pi)
        return float(u_r) / float(self.r0)


def sphere_solution(
    n: int,
    nu: float,
    sigma0: float = 1.0,
    E: float | None = None,
    G: float | None = None,
    r0: float = 1.0,
) -> SphereSolution:
    """Build a :class:`SphereSolution` from either Young's or shear modulus.

    Args:
        n: Even load exponent, ``n >= 0``.
        nu: Poisson ratio in ``(-1, 0.5)``.
        sigma0: Peak surface traction (tension positive).
        E: Young's modulus (``> 0``); give at most one of ``E`` and ``G``.
        G: Shear modulus (``> 0``); defaults to 1 if neither is given.
        r0: Sphere radius (``> 0``).

    Returns:
        The solution object.

    Raises:
        ValueError: For invalid parameters or if both ``E`` and ``G`` are given.
    """
    n = check_even_n(n)
    nu_f = check_nu(nu)
    if E is not None and G is not None:
        raise ValueError(f"give exactly one of E or G, got E={E!r} and G={G!r}")
    if E is not None:
        shear = check_positive("E", E) / (2.0 * (1.0 + nu_f))
    elif G is not None:
        shear = check_positive("G", G)
    else:
        shear = 1.0
    return SphereSolution(
        n=n,
        nu=nu_f,
        G=shear,
        sigma0=check_finite("sigma0", sigma0),
        r0=check_positive("r0", r0),
    )
