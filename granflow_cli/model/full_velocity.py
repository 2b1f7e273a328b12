r"""Velocity of the full model (4b) on the asymptotic volume fraction (7), and (12) against it.

The full model (docs/model.md section 7).  With ``w = u'`` and the corrected (4b), the
shear stress of (1a) is ``sigma = mu_s sgn(w) p_c - mu_s l*^2 Pi(phi) w''/|w|`` and the
momentum balance integrates to ``sigma(y) = sigma(1) + tan(theta) M(y)``, ``M = int_y^1 phi``.
Where ``w > 0`` and the surface is traction-free this is the linear equation

.. math:: w'' + k^2(y)\, w = 0, \qquad k^2 = \kappa\,\frac{M}{\Pi(\phi)}, \qquad
          \kappa = \frac{\tan\theta - \mu_s}{\mu_s \ell^{*2}},
          \qquad w(1) = 0,\ w'(1) = \gamma_s'.

On the asymptotic profile (7) ``phi = phi_max`` below ``y_m`` (``Pi`` infinite, ``k = 0``: w
is linear there) and, above, ``k^2 = eta^2 xi^5`` with ``xi = (y - y_m)/L``, ``L = 1 - y_m``
and eta of (10b) (``eta^2 = kappa phi_max^4 L / (2 alpha*)``).  With ``x = eta L`` the
outer equation ``d^2w/dxi^2 + x^2 xi^5 w = 0`` has the solutions
``sqrt(xi) J_{+-1/7}(z)``, ``z = (2x/7) xi^(7/2)``.  Normalised at ``xi = 0``,

.. math::
    \hat A(\xi) = \Gamma(\tfrac67)\,(x/7)^{1/7}\sqrt\xi\,J_{-1/7}(z)
               = \Gamma(\tfrac67)\sum_k \frac{(-q\xi^7)^k}{k!\,\Gamma(k + 6/7)},\qquad
    \hat B(\xi) = \Gamma(\tfrac87)\,(x/7)^{-1/7}\sqrt\xi\,J_{1/7}(z)
               = \Gamma(\tfrac87)\,\xi\sum_k \frac{(-q\xi^7)^k}{k!\,\Gamma(k + 8/7)},

``q = (x/7)^2``, with ``A(0) = 1, A'(0) = 0, B(0) = 0, B'(0) = 1`` (Wronskian 1).  The
surface conditions and the continuity of w, w' at ``y_m`` give, with ``A1 = A(1)``,
``B1 = B(1)``:

.. math::
    w(y_m) = -L\gamma_s' B_1,\quad w'(y_m) = \gamma_s' A_1,\quad
    R_{full} = \frac{u'(0)}{u''(1)} = -\left[L\,\Gamma(\tfrac87)(x/7)^{-1/7} J_{1/7}(2x/7)
             + y_m\,\Gamma(\tfrac67)(x/7)^{1/7} J_{-1/7}(2x/7)\right].

``u`` is ``int_0^y w``: a quadratic below ``y_m`` and, above, the term-by-term integral of
the series (``int A = xi sum .../(7k+1)``, ``int B = xi^2 sum .../(7k+2)``).

Flow reversal.  Where w reaches 0 inside (0, 1) the sign of the ``p_c`` term flips and
``w'' + k^2 w = 0`` no longer holds (docs/model.md 7.3); such a point is flagged
``FLOW_REVERSAL`` with the depth of the first zero below the surface, and its ratio and
profile are NaN (on (7) the continuation needs ``(tan theta + mu_s)/(tan theta - mu_s)``,
which the (y_m, eta) space does not carry).  The outer solution has no zero in (0, 1)
exactly when ``2x/7 < j_{1/7,1}`` (``x < X_OUTER_ZERO = 9.1767``), so monotone flows have
small x and the series (used up to ``X_SERIES = 12``, where ``q < 3``) loses under one digit
to cancellation.  For larger x the first zero is found from ``J_{+-1/7}`` (scipy.special.jv)
inside a bracket of width below ``pi`` given by Sturm comparison.

The comparison with (12).  At the full model's own ratio, C solves (13) (:func:`solve_c`)
and u of (12) is :func:`u_profile` (or, for C above ``C_LAYER``, where the inner solution is
two exponential boundary layers, a quadrature on panels fitted to those layers: u_profile
needs ``(2.5 C + 5)/4`` uniform panels).  ``u_l2_error`` is

.. math:: E = \frac{\| u_{12}/u_{12}(1) - u_f/u_f(1) \|_2}{\| u_f/u_f(1) \|_2}

on [0, 1], by composite Gauss-Legendre quadrature on panels that resolve both profiles
(the boundary layers of (12), its outer oscillation ``eta h <= 2``, and any mesh the caller
passes: the numerical phi's solver mesh), never on the output grid.

Pure functions on numpy arrays (numpy, scipy only).

Over 400 lines: the closed form, its first zero, and the comparison with (12) at the
full model's own ratio (with its layer-fitted quadrature) are one computation.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gamma, i0e, i1e, jv, k0e

from .ratio import solve_c
from .special import outer_factors_scalar
from .status import MESSAGES, Status
from .velocity import u_profile

#: Gamma(6/7) and Gamma(8/7) of the normalised solutions.
GAMMA_67 = float(gamma(6.0 / 7.0))
GAMMA_87 = float(gamma(8.0 / 7.0))


def _bisect(f, a, b):
    """The root of ``f`` in the bracket ``[a, b]``, to the last bit (bisection: this
    module is imported by every sweep, and scipy.optimize costs 0.3-0.6 s to import)."""
    negative_at_a = f(a) < 0
    while True:
        m = 0.5 * (a + b)
        if m in (a, b):
            return m
        if (f(m) < 0) == negative_at_a:
            a = m
        else:
            b = m


#: First zero of J_{1/7}: the outer w has a zero in (y_m, 1) iff 2x/7 > J17_ZERO.
J17_ZERO = _bisect(lambda z: float(jv(1.0 / 7.0, z)), 2.0, 3.2)
#: eta L above which the outer w changes sign (3.5 * J17_ZERO = 9.17671...).
X_OUTER_ZERO = 3.5 * J17_ZERO
#: eta L up to which the power series is used (q = (x/7)^2 < 2.94: the alternating sum
#: loses under one digit); above it the flow always reverses and only the first zero is
#: computed, from scipy.special.jv.
X_SERIES = 12.0
#: Terms of the series: the first omitted one is below 1e-19 relative at X_SERIES.
N_TERMS = 20
#: 1/4 - nu^2 for nu = 1/7: sqrt(z) J_{+-1/7}(z) solve v'' + (1 + B_LIOUVILLE/z^2) v = 0.
B_LIOUVILLE = 0.25 - 1.0 / 49.0

#: Above this C, (12) is evaluated on layer-fitted panels instead of u_profile's uniform
#: ones (measured equal to 1e-13 between 1e3 and 5e4, tests/model/test_full_velocity.py).
C_LAYER = 2000.0
#: Above this C* = C e^{-5 y_m/2} the layer of (12) at y_m (width ~ 20/C*) would span too
#: few float64 numbers for a quadrature: the point is NOT_RESOLVED.
CS_RESOLVED_MAX = 1e12
#: Most outer panels of the L2 quadrature (eta L / 2 of them): eta L up to 2e5.
MAX_OUTER_PANELS = 100_000
#: Layer panels of (12): Delta(C - s) = 2 each, out to e^{-50} of the layer's peak.
_LAYER_STEP = 2.0
_LAYER_SPAN = 50.0

_K = np.arange(N_TERMS, dtype=float)
_FACT = gamma(_K + 1.0)
_A_COEF = GAMMA_67 * (-1.0) ** _K / (_FACT * gamma(_K + 6.0 / 7.0))
_B_COEF = GAMMA_87 * (-1.0) ** _K / (_FACT * gamma(_K + 8.0 / 7.0))
_DA_COEF = _A_COEF * 7.0 * _K            # d/dxi of A = sum a_k 7k q^k xi^{7k-1}
_DB_COEF = _B_COEF * (7.0 * _K + 1.0)    # d/dxi of B = sum b_k (7k+1) q^k xi^{7k}
_IA_COEF = _A_COEF / (7.0 * _K + 1.0)
_IB_COEF = _B_COEF / (7.0 * _K + 2.0)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
_GL16_X, _GL16_W = np.polynomial.legendre.leggauss(16)


def _horner(coef, p):
    """sum_k coef[k] p^k on an array p."""
    out = np.full(np.shape(p), coef[-1])
    for c in coef[-2::-1]:
        out = out * p + c
    return out


def _series(x, xi, derivatives=True):
    r"""``A, B`` and (``derivatives``) ``dA/dxi, dB/dxi`` of the module docstring (series).

    x and xi broadcast; meant for ``x <= X_SERIES``, ``0 <= xi <= 1``.
    """
    q = (np.asarray(x, float) / 7.0) ** 2
    xi = np.asarray(xi, float)
    xi6 = xi**6
    p = q * xi6 * xi
    A = _horner(_A_COEF, p)
    B = xi * _horner(_B_COEF, p)
    if not derivatives:
        return A, B
    dA = q * xi6 * _horner(_DA_COEF[1:], p)
    dB = _horner(_DB_COEF, p)
    return A, B, dA, dB


def _series_integrals(x, xi):
    r"""``int_0^xi A`` and ``int_0^xi B`` (series), on arrays of the same shape."""
    q = (np.asarray(x, float) / 7.0) ** 2
    p = q * xi**7
    return xi * _horner(_IA_COEF, p), xi * xi * _horner(_IB_COEF, p)


def _surface_values(x):
    """``A1 = A(1)``, ``B1 = B(1)`` for any x >= 0 (series up to X_SERIES, jv above)."""
    x = np.asarray(x, float)
    small = x <= X_SERIES
    A1 = np.empty(x.shape)
    B1 = np.empty(x.shape)
    if small.any():
        a, b = _series(x[small], 1.0, derivatives=False)
        A1[small], B1[small] = a, b
    big = ~small
    if big.any():
        xb = x[big]
        z1 = 2.0 * xb / 7.0
        A1[big] = GAMMA_67 * (xb / 7.0) ** (1.0 / 7.0) * jv(-1.0 / 7.0, z1)
        B1[big] = GAMMA_87 * (xb / 7.0) ** (-1.0 / 7.0) * jv(1.0 / 7.0, z1)
    return A1, B1


def ratio_closed_form(eta, y_m):
    r"""``w(0)/w'(1)`` of ``w'' + k^2 w = 0`` on the profile (7), in closed form.

    .. math:: R = -\left[L\,\Gamma(\tfrac87)(x/7)^{-1/7} J_{1/7}(2x/7)
                  + y_m\,\Gamma(\tfrac67)(x/7)^{1/7} J_{-1/7}(2x/7)\right],\quad
              x = \eta L,\ L = 1 - y_m

    This is the full model's ratio only where the flow is monotone (no zero of w in
    (0, 1)); past a first zero the equation changes (docs/model.md 7.3), and
    :func:`full_velocity_asymptotic` reports NaN there.  As ``x -> 0``, R -> -1.

    Parameters
    ----------
    eta : float or ndarray -- eta of (10b) [1], > 0
    y_m : float or ndarray -- matching point y*_m of (7a) [1], in (0, 1)

    Returns
    -------
    R : ndarray -- [1]; NaN for invalid input
    """
    eta, y_m = np.broadcast_arrays(np.asarray(eta, float), np.asarray(y_m, float))
    ok = np.isfinite(eta) & (eta > 0) & (y_m > 0) & (y_m < 1)
    L = 1.0 - np.where(ok, y_m, 0.5)
    A1, B1 = _surface_values(np.where(ok, eta, 1.0) * L)
    return np.where(ok, -(L * B1 + np.where(ok, y_m, 0.5) * A1), np.nan)


#: Factor on the rounding estimate of the ratio's series: Horner's rounding (one eps
#: per term and step) and the coefficients' own rounding (Gamma of scipy, a few eps).
RATIO_BOUND_SAFETY = 8.0
_EPS = float(np.finfo(float).eps)
#: |coefficients| times 1 + 2k: the series of |A1|, |B1| and of x d/dx (q = (x/7)^2),
#: the scale of the rounding of the sum and of the rounding of x = eta L.
_A_SIZE = np.abs(_A_COEF) * (1.0 + 2.0 * _K)
_B_SIZE = np.abs(_B_COEF) * (1.0 + 2.0 * _K)


def ratio_error_bound(x, y_m, R):
    r"""Bound of ``|R / R_exact - 1|`` of :func:`ratio_closed_form`'s series (x <= X_SERIES).

    .. math:: rac{\epsilon\,[8 (L \sum_k |b_k| (1 + 2k) q^k + y_m \sum_k |a_k| (1 + 2k)
              q^k) + |R|]}{|R|}, \quad q = (x/7)^2

    The alternating sums of A1 and B1 round to eps times the sum of their terms'
    magnitudes; ``x d/dx`` of term k is 2k times it, so the same sums with (1 + 2k) also
    carry the rounding of ``x = eta L``; the last ``|R|`` is the rounding of R itself.
    The series is cut where the first omitted term is below 1e-19 (:data:`N_TERMS`).

    Parameters
    ----------
    x, y_m, R : ndarray -- eta L, the matching point and the ratio [1]

    Returns
    -------
    ndarray -- [1]; NaN above X_SERIES (no monotone flow there) or where R is NaN

    References
    ----------
    docs/model.md section 7.4 (the closed form on (7)).
    """
    x, y_m, R = (np.asarray(v, float) for v in (x, y_m, R))
    q = (x / 7.0) ** 2
    size = (1.0 - y_m) * _horner(_B_SIZE, q) + y_m * _horner(_A_SIZE, q)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = _EPS * (RATIO_BOUND_SAFETY * size + np.abs(R)) / np.abs(R)
    return np.where(x <= X_SERIES, bound, np.nan)


def _outer_zero_series(x, A1, B1):
    """xi of the zero of ``B1 A(xi) - A1 B(xi)`` in (0, 1) (x <= X_SERIES, B1 < 0).

    Bisection then Newton on the bracket [0, 1 - pi/(2x)]: the cross product is B1 < 0 at
    xi = 0, and positive within pi/x of xi = 1 (zeros of w are at least pi/eta apart,
    k <= eta), with exactly one zero in between for x <= X_SERIES (docs/model.md 7.4).
    """
    lo = np.zeros(x.shape)
    hi = 1.0 - np.pi / (2.0 * x)
    for _ in range(12):                       # bisection to 2e-4, then Newton
        mid = 0.5 * (lo + hi)
        A, B = _series(x, mid, derivatives=False)
        neg = B1 * A - A1 * B < 0
        lo, hi = np.where(neg, mid, lo), np.where(neg, hi, mid)
    xi = 0.5 * (lo + hi)
    for _ in range(6):
        A, B, dA, dB = _series(x, xi)
        xi = np.clip(xi - (B1 * A - A1 * B) / (B1 * dA - A1 * dB), lo, hi)
    return xi


def _outer_zero_bessel(x):
    """xi of the first zero of w below the surface for x > X_SERIES (Bessel form).

    In ``z = (2x/7) xi^(7/2)`` the outer w is ``sqrt(xi)`` times the cross product
    ``f(z) = J_{1/7}(z1) J_{-1/7}(z) - J_{-1/7}(z1) J_{1/7}(z)``, ``z1 = 2x/7``, and
    ``sqrt(z) f`` solves ``v'' + (1 + b/z^2) v = 0``: its zeros are less than pi apart and,
    on [z1 - pi, z1], more than ``pi / sqrt(1 + b/(z1 - pi)^2)`` apart (Sturm
    comparison).  That bracket holds the first zero below z1; Illinois refines it.
    """
    z1 = 2.0 * x / 7.0
    jp1, jm1 = jv(1.0 / 7.0, z1), jv(-1.0 / 7.0, z1)

    def f(z):
        return jp1 * jv(-1.0 / 7.0, z) - jm1 * jv(1.0 / 7.0, z)

    a = z1 - np.pi
    b = z1 - np.pi / np.sqrt(1.0 + B_LIOUVILLE / a**2)
    fa, fb = f(a), f(b)
    # Each element iterates until its own bracket is closed, then is left alone, so a
    # point's result does not depend on the other points of the batch.
    for _ in range(80):
        act = np.flatnonzero(~((np.abs(b - a) <= 4e-16 * z1) | (fb == 0.0)))
        if not act.size:
            break
        aa, bb, ffa, ffb = a[act], b[act], fa[act], fb[act]
        c = bb - ffb * (bb - aa) / (ffb - ffa)
        c = np.where(np.isfinite(c) & (c > np.minimum(aa, bb)) & (c < np.maximum(aa, bb)),
                     c, 0.5 * (aa + bb))
        fc = jp1[act] * jv(-1.0 / 7.0, c) - jm1[act] * jv(1.0 / 7.0, c)
        keep_a = np.sign(fc) == np.sign(ffb)
        # Illinois: the end kept twice has its value halved
        a[act], fa[act] = np.where(keep_a, aa, bb), np.where(keep_a, 0.5 * ffa, ffb)
        b[act], fb[act] = c, fc
    zz = np.where(np.abs(fb) <= np.abs(fa), b, a)
    return (zz / z1) ** (2.0 / 7.0)


@dataclass(frozen=True, eq=False)
class FullVelocityAsymptotic:
    """Result of :func:`full_velocity_asymptotic`; arrays of the broadcast shape S.

    Attributes
    ----------
    ratio_full : ndarray (S) -- u'(0)/u''(1) of the full model [1]; NaN unless monotone
    ratio_full_error_bound : ndarray (S) -- bound of ``|ratio_full / exact - 1|``
        (:func:`ratio_error_bound`) [1]; NaN where ratio_full is
    u_full : ndarray (S + (n_y,)) -- u* on y at the given gamma_s' [1]; NaN unless monotone
    u_full_normalized : ndarray (S + (n_y,)) -- u/u(1) [1]
    u_surface : ndarray (S) -- u(1) [1]
    monotone : ndarray (S) of bool -- no zero of u' in (0, 1)
    first_zero : ndarray (S) -- y of the first zero of u' below the surface [1]; NaN when
        monotone or invalid
    x : ndarray (S) -- eta L [1]
    C_at_ratio_full : ndarray (S) -- the C of (13) at ratio_full (largest root) [1]
    n_roots : ndarray (S) of int -- roots of (13) at ratio_full
    C_sensitivity : ndarray (S) -- d ln C / d ln|R| at that root [1]
    u_l2_error : ndarray (S) -- relative L2 difference of u/u(1), (12) against the full
        model, on [0, 1] [1]
    status : ndarray (S) of int8 -- :class:`Status`: VALID, VALID_ILL_CONDITIONED (C of
        few digits), FLOW_REVERSAL, NO_ROOT_AT_RATIO_FULL, ROOT_NOT_CONVERGED,
        OUTER_NOT_MONOTONE (eta L >= pi: numbers kept), NOT_RESOLVED, Y_M_OUT_OF_RANGE,
        NO_COMPRESSIBLE_SOLUTION, ETA_UNDEFINED.  Without the comparison
        (``compare=False``) its fields are NaN and the status is the full model's alone.
    """

    ratio_full: np.ndarray
    u_full: np.ndarray
    u_full_normalized: np.ndarray
    u_surface: np.ndarray
    monotone: np.ndarray
    first_zero: np.ndarray
    x: np.ndarray
    C_at_ratio_full: np.ndarray
    n_roots: np.ndarray
    C_sensitivity: np.ndarray
    u_l2_error: np.ndarray
    status: np.ndarray
    ratio_full_error_bound: np.ndarray = None

    def message(self, index=()):
        """The explanation of the status at ``index`` (a tuple into S), with numbers."""
        st = Status(int(self.status[index]))
        text = MESSAGES[st]
        x = float(self.x[index])
        if st == Status.FLOW_REVERSAL:
            text += (f": first zero of u' at y = {float(self.first_zero[index]):.6g} "
                     f"(eta L = {x:.6g})")
        elif st == Status.OUTER_NOT_MONOTONE:
            text += f" (eta L = {x:.6g}); C = {float(self.C_at_ratio_full[index]):.6g} kept"
        elif st == Status.NO_ROOT_AT_RATIO_FULL:
            text += f": ratio_full = {float(self.ratio_full[index]):.6g}"
        return text


def _validate_y(y):
    y = np.asarray(y, float)
    if y.ndim != 1:
        raise ValueError(f"y must be one-dimensional, got shape {y.shape}")
    if y.size and not (np.all(np.isfinite(y)) and y.min() >= 0.0 and y.max() <= 1.0):
        raise ValueError("y must lie in [0, 1]")
    return y


def _validate_gamma(gamma_s_prime):
    try:
        g = float(gamma_s_prime)
    except (TypeError, ValueError):
        raise ValueError(f"gamma_s_prime must be a real number, got {gamma_s_prime!r}") from None
    if not (math.isfinite(g) and g < 0.0):
        raise ValueError("gamma_s_prime = u''(1) must be negative and finite (a downslope "
                         f"flow with u'(1) = 0 has u'' < 0 at the surface), got {g!r}")
    return g


def _profile7(y, x, y_m, g, A1, B1, R):
    """u of the full model on (7): y (n_y,) for the points' arrays (m,), shape (m, n_y).

    Inner: ``u = g R y + g A1 y^2/2``; outer ``u(y_m) + L^2 g [A1 IB(xi) - B1 IA(xi)]``
    (the series only where y > y_m).
    """
    col = (slice(None), None)
    L, ym, a1, b1 = 1.0 - y_m[col], y_m[col], A1[col], B1[col]
    wp_m = g * a1
    w0 = g * R[col]
    yy = y[None, :]
    u = w0 * yy + 0.5 * wp_m * yy * yy
    rows, cols = np.nonzero(yy > ym)
    if rows.size:
        Lr = L[rows, 0]
        xi = np.minimum((y[cols] - y_m[rows]) / Lr, 1.0)
        IA, IB = _series_integrals(x[rows], xi)
        u_m = ym[rows, 0] * (w0[rows, 0] + 0.5 * wp_m[rows, 0] * ym[rows, 0])
        u[rows, cols] = u_m + Lr * Lr * g * (a1[rows, 0] * IB - b1[rows, 0] * IA)
    return u


def full_velocity_asymptotic(y, eta, y_m, gamma_s_prime=-1.0, *, compare=True):
    r"""Velocity of the full model (4b) on the asymptotic phi (7), closed form, vectorised.

    .. math:: w'' + \eta^2 \left(\frac{y - y_m}{L}\right)^5 w = 0 \ (y > y_m), \quad
              w'' = 0 \ (y \le y_m), \quad w(1) = 0,\ w'(1) = \gamma_s',\quad w = u'

    with ``w`` and ``w'`` continuous at ``y_m`` (the full equation has no shear-work jump;
    docs/model.md 7.4).  See the module docstring for the Bessel ``J_{+-1/7}`` closed form.
    Then, with ``compare``, the analytic (12) at the full model's own ratio: C of (13) and
    the relative L2 difference of u/u(1) on [0, 1].

    Parameters
    ----------
    y : array_like (n_y,) -- heights y* in [0, 1] [1] (any order)
    eta : float or ndarray (S) -- eta of (10b) [1]
    y_m : float or ndarray (S) -- matching point y*_m of (7a) [1]
    gamma_s_prime : float -- u''(1) [1], negative; default -1.  Only u and u(1) scale with it.
    compare : bool -- compute C_at_ratio_full and u_l2_error (default True)

    Returns
    -------
    FullVelocityAsymptotic -- status precedence: input regime, FLOW_REVERSAL,
    NO_ROOT_AT_RATIO_FULL, ROOT_NOT_CONVERGED, NOT_RESOLVED, OUTER_NOT_MONOTONE,
    VALID_ILL_CONDITIONED, VALID.

    Raises
    ------
    ValueError -- y not 1-D in [0, 1], or gamma_s_prime not negative.

    References
    ----------
    Eqs. (1a), (3b), (4b) (corrected), (7), (10b), (12), (13) of the paper;
    docs/model.md section 7.
    """
    y = _validate_y(y)
    g = _validate_gamma(gamma_s_prime)
    eta, y_m = np.broadcast_arrays(np.asarray(eta, float), np.asarray(y_m, float))
    shape = eta.shape
    eta, y_m = eta.ravel(), y_m.ravel()
    n = eta.size
    status = np.full(n, Status.VALID, np.int8)
    status[~(y_m > 0)] = Status.Y_M_OUT_OF_RANGE
    status[y_m >= 1] = Status.NO_COMPRESSIBLE_SOLUTION
    ok_y = (y_m > 0) & (y_m < 1)
    status[ok_y & ~(np.isfinite(eta) & (eta > 0))] = Status.ETA_UNDEFINED
    ok = status == Status.VALID
    ym = np.where(ok, y_m, 0.5)
    L = 1.0 - ym
    x = np.where(ok, eta, 1.0) * L
    A1, B1 = _surface_values(x)
    R = -(L * B1 + ym * A1)
    first_zero = np.full(n, np.nan)
    # The outer w has as many zeros in (y_m, 1) as J_{1/7} has below 2x/7 (Sturm
    # interlacing): one at least iff x > X_OUTER_ZERO.  B1 < 0 is that test up to
    # X_SERIES (2x/7 < j_{1/7,2}); above it there is always a zero.
    outer_zero = ok & (((x <= X_SERIES) & (B1 < 0)) | (x > X_SERIES))
    small = outer_zero & (x <= X_SERIES)
    if small.any():
        xi = _outer_zero_series(x[small], A1[small], B1[small])
        first_zero[small] = ym[small] + L[small] * xi
    big = outer_zero & ~small
    if big.any():
        first_zero[big] = ym[big] + L[big] * _outer_zero_bessel(x[big])
    inner_zero = ok & ~outer_zero & (R > 0)
    first_zero[inner_zero] = ym[inner_zero] + L[inner_zero] * B1[inner_zero] / A1[inner_zero]
    reversal = outer_zero | inner_zero
    status[reversal] = Status.FLOW_REVERSAL
    monotone = ok & ~reversal
    ratio = np.where(monotone, R, np.nan)
    u = np.full((n, y.size), np.nan)
    u_surface = np.full(n, np.nan)
    m = np.flatnonzero(monotone)
    if m.size:
        args = (x[m], ym[m], g, A1[m], B1[m], R[m])
        u[m] = _profile7(y, *args)
        u_surface[m] = _profile7(np.ones(1), *args)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        u_norm = u / u_surface[:, None]
    C = np.full(n, np.nan)
    n_roots = np.zeros(n, np.int64)
    sens = np.full(n, np.nan)
    l2 = np.full(n, np.nan)
    if compare and m.size:
        cs = solve_c(eta[m], ym[m], ratio[m])
        C[m], n_roots[m], sens[m] = cs.C, cs.n_roots, cs.sensitivity
        st = _comparison_status(cs.status, x[m])
        found = np.flatnonzero(np.isfinite(cs.C))
        if found.size:
            pts = m[found]

            def full_at(yq, idx):
                args = (x[idx], ym[idx], g, A1[idx], B1[idx], R[idx])
                return _profile7(yq, *args) / u_surface[idx][:, None]

            errs, resolved = _l2_groups(pts, eta, ym, C, ratio, full_at)
            l2[pts] = errs
            st[found] = np.where(resolved, st[found], Status.NOT_RESOLVED)
        status[m] = st
    return FullVelocityAsymptotic(
        ratio_full=ratio.reshape(shape), u_full=u.reshape(shape + (y.size,)),
        u_full_normalized=u_norm.reshape(shape + (y.size,)),
        u_surface=u_surface.reshape(shape), monotone=monotone.reshape(shape),
        first_zero=first_zero.reshape(shape), x=np.where(ok, x, np.nan).reshape(shape),
        C_at_ratio_full=C.reshape(shape), n_roots=n_roots.reshape(shape),
        C_sensitivity=sens.reshape(shape), u_l2_error=l2.reshape(shape),
        status=status.reshape(shape),
        ratio_full_error_bound=np.where(monotone, ratio_error_bound(x, ym, R),
                                        np.nan).reshape(shape))


def _comparison_status(c_status, x):
    """Status of the comparison from solve_c's status and eta L, before the L2 check."""
    c_status = np.asarray(c_status)
    st = np.where(c_status == Status.VALID_ILL_CONDITIONED, Status.VALID_ILL_CONDITIONED,
                  Status.VALID).astype(np.int8)
    st = np.where(np.asarray(x) >= np.pi, Status.OUTER_NOT_MONOTONE, st)
    st = np.where(c_status == Status.NO_ROOT, Status.NO_ROOT_AT_RATIO_FULL, st)
    st = np.where(c_status == Status.ROOT_NOT_CONVERGED, Status.ROOT_NOT_CONVERGED, st)
    return st.astype(np.int8)


#: The quadrature of a point is built for the power of LEVEL_BASE above its C and its eta:
#: coarse buckets keep the batches of u_profile calls large (one call per bucket and y_m).
LEVEL_BASE = 16.0


def _levels(v):
    """``ceil(log_16(max(v, 1)))``: the bucket of a C or an eta."""
    return np.ceil(np.log(np.maximum(v, 1.0)) / math.log(LEVEL_BASE)).astype(np.int64)


def _l2_groups(pts, eta, y_m, C, ratio, full_at, mesh=()):
    """u_l2_error at the points ``pts``, in groups that share a quadrature.

    A point's quadrature depends on its own y_m (where it splits), the power of 16 above
    its C (the layer panels) and above its eta (the outer panels), never on the other
    points of the batch: a point has the same result alone and in any batch.
    ``full_at(yq, idx)`` returns the full model's u/u(1) at the nodes yq for the points
    idx, shape (len(idx), len(yq)).  Returns (errors, resolved) for pts, in order.
    """
    errs = np.full(pts.size, np.nan)
    resolved = np.ones(pts.size, bool)
    ym_p, C_p, eta_p = y_m[pts], C[pts], eta[pts]
    good = ((C_p * np.exp(-2.5 * ym_p) <= CS_RESOLVED_MAX)
            & (np.ceil(eta_p * (1.0 - ym_p) / 2.0) <= MAX_OUTER_PANELS))
    resolved[~good] = False
    keys = np.stack((ym_p, _levels(C_p), _levels(eta_p)), axis=1)[good]
    if not keys.size:
        return errs, resolved
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = np.ravel(inverse)
    good_sel = np.flatnonzero(good)
    for j, (ym, c_level, e_level) in enumerate(uniq):
        sel = good_sel[inverse == j]
        idx = pts[sel]
        yq, wq = _quadrature(float(ym), LEVEL_BASE ** c_level, LEVEL_BASE ** e_level, mesh)
        y_all = np.append(yq, 1.0)
        u12 = _u12(y_all, C[idx], eta[idx], float(ym), ratio[idx])
        with np.errstate(divide="ignore", invalid="ignore"):
            u12n = u12[:, :-1] / u12[:, -1:]
        uf = full_at(yq, idx)
        ok_row = np.all(np.isfinite(u12n), axis=1) & np.all(np.isfinite(uf), axis=1)
        resolved[sel[~ok_row]] = False
        d2 = np.sum(wq * (u12n - uf) ** 2, axis=1)
        n2 = np.sum(wq * uf**2, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            errs[sel] = np.where(ok_row, np.sqrt(d2 / n2), np.nan)
    return errs, resolved


def _layer_breaks(C, y_m):
    """Break points of [0, y_m] fitted to the two layers of (12)'s inner w.

    The I0 part of w decays like ``e^{s - C}`` from the base and the K0 part like
    ``e^{C* - s}`` from y_m, ``s = C e^{-5y/2}``: breaks every 2 in ``C - s`` from the base
    and in ``s - C*`` from y_m, out to 50 (``e^{-50}`` of the peak), then uniform panels of
    width ``<= 4 / (2.5 s + 5)`` in between (at most 64: when C is large w is negligible
    there), and at least 8 panels on [0, y_m].
    """
    Cs = C * math.exp(-2.5 * y_m)
    span = min(_LAYER_SPAN, C - Cs)
    tau = np.append(np.arange(0.0, span, _LAYER_STEP), span)
    base = -0.4 * np.log1p(-tau / C)                      # s = C - tau
    top = y_m - 0.4 * np.log1p(tau / Cs)                  # s = C* + tau
    parts = [base, top, np.linspace(0.0, y_m, 9)]
    lo, hi = float(base.max()), float(top.min())
    if hi > lo:
        s_lo = C * math.exp(-2.5 * lo)
        n_mid = int(min(64, max(1, math.ceil((hi - lo) * (2.5 * s_lo + 5.0) / 4.0))))
        parts.append(np.linspace(lo, hi, n_mid + 1))
    return np.clip(np.concatenate(parts), 0.0, y_m)


def _quadrature(y_m, C_max, eta_max, mesh=()):
    """Composite Gauss-Legendre (12 points) nodes and weights on [0, 1] for the L2 norm.

    Breaks: the layer panels of (12) at C_max, y_m, outer panels with ``eta h <= 2``, and
    the caller's mesh (the full solver's own steps and the phi solver's nodes).
    """
    L = 1.0 - y_m
    n_out = int(max(4, math.ceil(eta_max * L / 2.0)))
    parts = [_layer_breaks(C_max, y_m), y_m + L * np.linspace(0.0, 1.0, n_out + 1),
             np.asarray(mesh, float)]
    edges = np.unique(np.clip(np.concatenate(parts), 0.0, 1.0))
    a, b = edges[:-1, None], edges[1:, None]
    half = 0.5 * (b - a)
    yq = (a + half * (1.0 + _GL_X)).ravel()
    wq = (half * _GL_W).ravel()
    return yq, wq


def _u12(y, C, eta, y_m, ratio):
    """u of (12) (gamma_s' = -1) at the ascending nodes y for points sharing y_m.

    u_profile for C <= C_LAYER; the layer quadrature :func:`u12_layers` above.
    """
    out = np.full((C.size, y.size), np.nan)
    prof = C <= C_LAYER
    for i in np.flatnonzero(~prof):
        out[i] = u12_layers(y, float(C[i]), float(eta[i]), y_m, float(ratio[i]))
        # layers not separated (y_m small): u_profile, while its panels reach
        prof[i] = not np.all(np.isfinite(out[i]))
    if prof.any():
        with np.errstate(all="ignore"):
            out[prof] = u_profile(y, C[prof], eta[prof], y_m, ratio=ratio[prof])
    return out


def u12_layers(y, C, eta, y_m, ratio, gamma_s_prime=-1.0):
    r"""u of (12) for large C, by quadrature on panels fitted to its two boundary layers.

    .. math:: u_i(y) = \gamma_s' \int_0^y \left[b_1\, i_0(s) e^{s - C}
              + a_2\, k_0(s) e^{C^* - s}\right] dy', \qquad s = C e^{-5y'/2}

    with the scaled coefficients ``a2 = c2 e^{-C*}/gamma_s' = C* Wg i1(C*) + (2/5) Dg
    i0(C*)`` and, from the base condition at the given ratio, ``b1 = c1 e^{C}/gamma_s' =
    (ratio - a2 k0(C) e^{-(C - C*)}) / i0(C)`` (i_n, k_n: exponentially scaled Bessel
    functions).  The first term lives within ``50 / (2.5 C)`` of the base, the second
    within ``50 / (2.5 C*)`` below y_m; each is integrated by 16-point Gauss-Legendre on
    panels of ``Delta s = 2``, from the panel start to every y.  The outer line is the
    corrected (12b) as in :func:`u_profile`.

    Parameters
    ----------
    y : ndarray (n_y,) -- heights [1]
    C, eta, y_m, ratio : float -- C (a root of (13) at ratio), eta, y_m, the ratio [1]
    gamma_s_prime : float -- u''(1) [1]

    Returns
    -------
    u : ndarray (n_y,) -- [1]; NaN where the layers are not separated (C too small for
        this method, ``C (1 - e^{-5 y_m/2}) < 100``) or C* > CS_RESOLVED_MAX.
    """
    y = np.asarray(y, float)
    Cs = C * math.exp(-2.5 * y_m)
    if not (C - Cs >= 2.0 * _LAYER_SPAN and Cs <= CS_RESOLVED_MAX):
        return np.full(y.shape, np.nan)
    Wg, Dg = outer_factors_scalar(eta, y_m)
    a2 = Cs * Wg * float(i1e(Cs)) + 0.4 * Dg * float(i0e(Cs))
    b1 = (ratio - a2 * float(k0e(C)) * math.exp(-(C - Cs))) / float(i0e(C))

    def base_w(yy):
        s = C * np.exp(-2.5 * yy)
        return b1 * i0e(s) * np.exp(s - C)

    def top_w(yy):
        s = C * np.exp(-2.5 * yy)
        return a2 * k0e(s) * np.exp(Cs - s)

    steps = np.arange(0.0, _LAYER_SPAN + 1e-12, _LAYER_STEP)
    base_edges = -0.4 * np.log1p(-steps / C)
    top_edges = (y_m - 0.4 * np.log1p(steps / Cs))[::-1]
    yin = np.where(y <= y_m, y, 0.0)          # outer points use u(y_m) below
    u_in = _cumulative(base_w, base_edges, yin) + _cumulative(top_w, top_edges, yin)
    u_m = float(_cumulative(base_w, base_edges, np.array([y_m]))[0]
                + _cumulative(top_w, top_edges, np.array([y_m]))[0])
    g = gamma_s_prime
    outer = u_m - (2.0 / (eta * eta)) * (np.sin(0.5 * eta * (2.0 - y_m - y))
                                          * np.sin(0.5 * eta * (y - y_m)))
    return g * np.where(y <= y_m, u_in, outer)


def _cumulative(fun, edges, y):
    """``int_{edges[0]}^{y} fun`` for y (clipped to the edges' range), 16-point GL per panel.

    ``edges`` ascending; the integral over each full panel is summed, the partial panel
    holding y is integrated from its start with its own 16 points (only for y strictly
    inside the edges: 0 below them, the total above).
    """
    a, b = edges[:-1], edges[1:]
    half = 0.5 * (b - a)
    nodes = (a[:, None] + half[:, None] * (1.0 + _GL16_X))
    panel = (fun(nodes) @ _GL16_W) * half
    before = np.concatenate(([0.0], np.cumsum(panel)))
    y = np.asarray(y, float)
    out = np.where(y >= edges[-1], before[-1], 0.0)
    inside = np.flatnonzero((y > edges[0]) & (y < edges[-1]))
    if inside.size:
        yi = y[inside]
        j = np.clip(np.searchsorted(edges, yi, side="right") - 1, 0, a.size - 1)
        hp = 0.5 * (yi - a[j])
        part_nodes = a[j][:, None] + hp[:, None] * (1.0 + _GL16_X)
        out[inside] = before[j] + (fun(part_nodes) @ _GL16_W) * hp
    return out


@dataclass(frozen=True)
class AnalyticComparison:
    """(12) at a given (eta, y_m, ratio) against a full-model profile: one point.

    Attributes
    ----------
    C : float -- C of (13) at the ratio (largest root; NaN without one) [1]
    n_roots : int -- roots of (13) found
    C_sensitivity : float -- d ln C / d ln|R| [1]
    u_l2_error : float -- relative L2 difference of u/u(1) on [0, 1] [1]
    x : float -- eta L [1]
    status : int -- VALID, VALID_ILL_CONDITIONED, NO_ROOT_AT_RATIO_FULL, ROOT_NOT_CONVERGED,
        NOT_RESOLVED, OUTER_NOT_MONOTONE (numbers kept), FLOW_REVERSAL (ratio NaN), or the
        regime statuses of eta and y_m
    message : str
    n_nodes : int -- quadrature nodes of the L2 norm
    eta, y_m : float -- the (12) parameters compared at [1]
    """

    C: float
    n_roots: int
    C_sensitivity: float
    u_l2_error: float
    x: float
    status: int
    message: str
    n_nodes: int = 0
    eta: float = np.nan
    y_m: float = np.nan


def compare_with_analytic(u_full_normalized_at, mesh, eta, y_m, ratio):
    r"""(12) at (eta, y_m, ratio) against a full-model u/u(1) given as a function of y.

    .. math:: E = \frac{\| u_{12}/u_{12}(1) - u_f/u_f(1) \|_2}{\| u_f/u_f(1) \|_2},
              \quad \text{on } [0, 1]

    For the numerical phi: eta is ``eta_bvp`` (10b at the solved alpha*), y_m the (7a)
    of the same (phi_max, phi_bar), ratio the full model's ``ratio_full_bvp`` and
    ``u_full_normalized_at`` its continuous profile.  The quadrature (12-point Gauss-Legendre)
    uses ``mesh`` (the solvers' own meshes, which resolve the full profile's layers) and
    adds the panels (12) needs (its boundary layers, y_m, ``eta h <= 2`` above y_m).

    Parameters
    ----------
    u_full_normalized_at : callable -- y (1-D ndarray) -> u/u(1) of the full model [1]
    mesh : array_like -- break points in [0, 1] that resolve that profile
    eta, y_m, ratio : float -- [1]

    Returns
    -------
    AnalyticComparison
    """
    eta, y_m, ratio = float(eta), float(y_m), float(ratio)
    where = dict(eta=eta, y_m=y_m)
    if not 0.0 < y_m < 1.0:
        st = Status.Y_M_OUT_OF_RANGE if not y_m > 0.0 else Status.NO_COMPRESSIBLE_SOLUTION
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, np.nan, int(st),
                                  f"{MESSAGES[st]}: y_m = {y_m:.6g}", **where)
    if not (math.isfinite(eta) and eta > 0.0):
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, np.nan,
                                  int(Status.ETA_UNDEFINED), MESSAGES[Status.ETA_UNDEFINED],
                                  **where)
    x = eta * (1.0 - y_m)
    if not math.isfinite(ratio):
        return AnalyticComparison(np.nan, 0, np.nan, np.nan, x, int(Status.FLOW_REVERSAL),
                                  "no ratio: the full model's flow reverses", **where)
    cs = solve_c(eta, y_m, ratio)
    C = float(cs.C)
    st = int(_comparison_status(np.array([int(cs.status)]), np.array([x]))[0])
    fields = dict(C=C, n_roots=int(cs.n_roots), C_sensitivity=float(cs.sensitivity), x=x,
                  **where)
    if not math.isfinite(C):
        msg = MESSAGES[Status(st)] + f": ratio = {ratio:.6g}, eta = {eta:.6g}, y_m = {y_m:.6g}"
        if st == Status.NO_ROOT_AT_RATIO_FULL:
            msg += f" (small-C limit R0 = {float(cs.ratio_limit):.6g})"
        return AnalyticComparison(u_l2_error=np.nan, status=st, message=msg, **fields)

    def full_at(yq, idx):
        return np.asarray(u_full_normalized_at(yq), float)[None, :]

    pts = np.array([0])
    errs, resolved = _l2_groups(pts, np.array([eta]), np.array([y_m]), np.array([C]),
                                np.array([ratio]), full_at, mesh)
    n_nodes = (_quadrature(y_m, LEVEL_BASE ** int(_levels(C)), LEVEL_BASE ** int(_levels(eta)),
                           mesh)[0].size if resolved[0] else 0)
    if not resolved[0]:
        st = int(Status.NOT_RESOLVED)
        msg = (f"{MESSAGES[Status.NOT_RESOLVED]}: (12) at C = {C:.6g} (C* = "
               f"{C * math.exp(-2.5 * y_m):.3g}), eta L = {x:.6g}")
        return AnalyticComparison(u_l2_error=np.nan, status=st, message=msg, **fields)
    msg = MESSAGES[Status(st)]
    if st == Status.OUTER_NOT_MONOTONE:
        msg += f" (eta L = {x:.6g}); C and the L2 difference are kept"
    return AnalyticComparison(u_l2_error=float(errs[0]), status=st, message=msg,
                              n_nodes=n_nodes, **fields)
