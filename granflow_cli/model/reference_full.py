r"""mpmath reference for the full model's velocity on the asymptotic phi (7); never fast.

The same solution as :mod:`granflow_cli.model.full_velocity` (docs/model.md section 7.4),
evaluated at ``dps`` digits (default 30) from mpmath's own special functions, so that it
shares no code with the float64 path:

* ``A(xi) = Gamma(6/7) (x/7)^{1/7} sqrt(xi) J_{-1/7}(z)`` and
  ``B(xi) = Gamma(8/7) (x/7)^{-1/7} sqrt(xi) J_{1/7}(z)``, ``z = (2x/7) xi^{7/2}``, through
  ``mpmath.besselj`` (the float64 path sums their power series);
* their integrals through ``mpmath.hyp1f2``:
  ``int_0^xi A = xi 1F2(1/7; 8/7, 6/7; -p)``, ``int_0^xi B = (xi^2/2) 1F2(2/7; 9/7, 8/7; -p)``,
  ``p = (x/7)^2 xi^7``;
* the first zero of w below the surface by ``mpmath.findroot`` (bisection-safe Anderson)
  on the Bessel cross product.

Functions take floats or mpmath numbers and return mpmath numbers (``*_mp``) or float64
arrays (``u_full_profile_mp``).
"""

import mpmath as mp
import numpy as np


def _ab(x, xi):
    """A(xi), B(xi) through Bessel J (limits at xi = 0: A = 1, B = 0)."""
    if xi == 0:
        return mp.mpf(1), mp.mpf(0)
    z = 2 * x / 7 * xi ** mp.mpf(3.5)
    A = mp.gamma(mp.mpf(6) / 7) * (x / 7) ** (mp.mpf(1) / 7) * mp.sqrt(xi) * \
        mp.besselj(-mp.mpf(1) / 7, z)
    B = mp.gamma(mp.mpf(8) / 7) * (x / 7) ** (-mp.mpf(1) / 7) * mp.sqrt(xi) * \
        mp.besselj(mp.mpf(1) / 7, z)
    return A, B


def _integrals(x, xi):
    """int_0^xi A, int_0^xi B through 1F2."""
    p = (x / 7) ** 2 * xi**7
    ia = xi * mp.hyp1f2(mp.mpf(1) / 7, mp.mpf(8) / 7, mp.mpf(6) / 7, -p)
    ib = xi**2 / 2 * mp.hyp1f2(mp.mpf(2) / 7, mp.mpf(9) / 7, mp.mpf(8) / 7, -p)
    return ia, ib


def ratio_full_mp(eta, y_m, dps=30):
    r"""``R = w(0)/w'(1)`` of the closed form on (7), at dps digits (monotone or not).

    .. math:: R = -\left[L\,B(1) + y_m\,A(1)\right]
    """
    with mp.workdps(dps + 10):
        eta, y_m = mp.mpf(eta), mp.mpf(y_m)
        L = 1 - y_m
        A1, B1 = _ab(eta * L, mp.mpf(1))
        return -(L * B1 + y_m * A1)


def first_zero_mp(eta, y_m, dps=30):
    """y of the first zero of w = u' below the surface, or None when w > 0 on [0, 1).

    Outer zero (``2x/7 > j_{1/7,1}``, the first zero of J_{1/7}: the outer w has as many
    zeros as J_{1/7} below 2x/7): the zero of ``B1 A(xi) - A1 B(xi)`` next below ``xi = 1``,
    bracketed in ``z`` by ``[z1 - pi, z1 - pi/sqrt(1 + b/(z1 - pi)^2)]`` (b = 1/4 - 1/49)
    when ``z1 > pi``, else searched on (0, 1 - pi/(2x)) where it is the only zero.
    Inner zero (``R > 0``): the linear w vanishes at ``y_m + L B1/A1``.
    """
    with mp.workdps(dps + 10):
        eta, y_m = mp.mpf(eta), mp.mpf(y_m)
        L = 1 - y_m
        x = eta * L
        A1, B1 = _ab(x, mp.mpf(1))
        z1 = 2 * x / 7
        if z1 > mp.besseljzero(mp.mpf(1) / 7, 1):

            def f_z(z):
                xi = (z / z1) ** (mp.mpf(2) / 7)
                A, B = _ab(x, xi)
                return B1 * A - A1 * B

            if z1 > mp.pi:
                lo = z1 - mp.pi
                hi = z1 - mp.pi / mp.sqrt(1 + (mp.mpf(1) / 4 - mp.mpf(1) / 49) / lo**2)
            else:
                lo = mp.mpf(0)
                hi = z1 * (1 - mp.pi / (2 * x)) ** mp.mpf(3.5)
            zz = mp.findroot(f_z, (lo, hi), solver="anderson")
            return y_m + L * (zz / z1) ** (mp.mpf(2) / 7)
        R = -(L * B1 + y_m * A1)
        if R > 0:
            return y_m + L * B1 / A1
        return None


def u_full_mp(y, eta, y_m, gamma_s_prime=-1, dps=30):
    r"""u(y) of the full model on (7) at dps digits (the solution of w'' + k^2 w = 0 with
    w(1) = 0, w'(1) = gamma_s'; meaningful where the flow is monotone).

    Below y_m ``u = g R y + g A1 y^2/2``; above
    ``u(y_m) + L^2 g [A1 int_0^xi B - B1 int_0^xi A]``.
    """
    with mp.workdps(dps + 10):
        y, eta, y_m, g = mp.mpf(y), mp.mpf(eta), mp.mpf(y_m), mp.mpf(gamma_s_prime)
        L = 1 - y_m
        x = eta * L
        A1, B1 = _ab(x, mp.mpf(1))
        R = -(L * B1 + y_m * A1)
        if y <= y_m:
            return g * R * y + g * A1 * y**2 / 2
        u_m = y_m * (g * R + g * A1 * y_m / 2)
        ia, ib = _integrals(x, (y - y_m) / L)
        return u_m + L**2 * g * (A1 * ib - B1 * ia)


def w_full_mp(y, eta, y_m, gamma_s_prime=-1, dps=30):
    """u'(y) = w of the same solution at dps digits."""
    with mp.workdps(dps + 10):
        y, eta, y_m, g = mp.mpf(y), mp.mpf(eta), mp.mpf(y_m), mp.mpf(gamma_s_prime)
        L = 1 - y_m
        x = eta * L
        A1, B1 = _ab(x, mp.mpf(1))
        if y <= y_m:
            return -L * g * B1 + g * A1 * (y - y_m)
        A, B = _ab(x, (y - y_m) / L)
        return -L * g * (B1 * A - A1 * B)


def u_full_profile_mp(y, eta, y_m, gamma_s_prime=-1, dps=30):
    """:func:`u_full_mp` on an array of y, returned as float64."""
    return np.array([float(u_full_mp(v, eta, y_m, gamma_s_prime, dps))
                     for v in np.asarray(y, float)])
