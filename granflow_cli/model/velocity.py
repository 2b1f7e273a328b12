r"""Velocity profile u(y) of (12), as corrected in MODEL.md, in float64.

Inner region ``0 <= y <= y_m`` (MODEL.md, from (9)):

.. math:: u_i'(y) = w(y) = c_1 I_0(s) + c_2 K_0(s), \qquad s = C e^{-5y/2},
          \qquad u_i(y) = \int_0^y w\,dy'

Outer region ``y_m < y <= 1`` (the corrected (12b)):

.. math:: u_o(y) = u_i(y_m) + \frac{\gamma_s'}{\eta^2}[\cos(\eta L) - \cos(\eta(1 - y))]

The inner integral is a composite Clenshaw-Curtis rule (17 Chebyshev-Lobatto nodes per
panel) on the Bessel form, with panels sized to the local scale ``1/(2.5 s + 5)`` of the
integrand, and barycentric interpolation of the cumulative integral to the requested y.
``scipy.special.it2i0k0`` is not used: it is wrong above arguments of about 12-15 (MODEL.md).

Scaling: c1 is carried as a sign and ``ln|c1 e^{C*}/gamma_s'|``, c2 as
``a2 = c2 e^{-C*}/gamma_s'``, so that ``c1 I0(s) = gamma_s' sign i0e(s) e^{s - C* + ln|.|}``
neither overflows nor underflows, even at C > 700 (ratios near -1e300).
"""

import math

import numpy as np
from numpy.polynomial import chebyshev as _cheb
from scipy.special import i0e, i1e, k0e, k1e

from .special import outer_factors

#: Chebyshev-Lobatto nodes per panel (degree 16 interpolant of the integrand).
N_NODES = 17
#: Panel width h times the largest rate of change 2.5 C + 5 of the integrand.
PANEL_LAMBDA_H = 4.0
#: Finest panel level (2**MAX_LEVEL panels); above it (C above about 2e5) u is NaN.
MAX_LEVEL = 17
#: Output points evaluated per chunk (bounds the (points x n_y x nodes) temporaries).
_CHUNK = 400_000

_NODES = -np.cos(np.pi * np.arange(N_NODES) / (N_NODES - 1))  # ascending, -1 ... 1
_BARY = (-1.0) ** np.arange(N_NODES) * np.where(
    (np.arange(N_NODES) == 0) | (np.arange(N_NODES) == N_NODES - 1), 0.5, 1.0)


def _integration_matrix():
    """``Q[i, k] = int_{-1}^{t_i} l_k``: cumulative integral of the node interpolant."""
    V = _cheb.chebvander(_NODES, N_NODES - 1)
    coeffs = np.linalg.solve(V, np.eye(N_NODES))  # Chebyshev coefficients of each l_k
    return _cheb.chebval(_NODES, _cheb.chebint(coeffs, lbnd=-1.0)).T


_Q = _integration_matrix()


def _coefficients_scaled(C, eta, y_m, ratio):
    """c1, c2 in scaled form on broadcast arrays.

    Returns ``(sign1, log1, a2, Cs, D, base)`` with ``c1 = gamma_s' sign1 e^{log1 - C*}``,
    ``c2 = gamma_s' a2 e^{C*}`` and ``base = gamma_b / gamma_s'``.  c1 is carried as a sign
    and a log-magnitude because at C > 700 it is below the float64 range in every linear
    scaling that also keeps c2 representable (ratio -1e300, and the roots near eta L = pi).

    The matching conditions at y_m (MODEL.md) solved with the Wronskian
    ``I0 K1 + I1 K0 = 1/z``:  ``c1 = gamma_s' [C* Wg K1(C*) - (2/5) Dg K0(C*)]``,
    ``c2 = gamma_s' [C* Wg I1(C*) + (2/5) Dg I0(C*)]``.  With ``ratio`` given, c1 is taken
    from the base condition ``c1 I0(C) + c2 K0(C) = ratio gamma_s'`` wherever that
    subtraction cancels less than the formula's (hard cases: eta 9, y_m 0.9, ratio -0.1;
    the steep crossings, e.g. eta 12, y_m 0.85 and eta L = 3 at y_m 0.9, where the float64
    C does not carry c1 and the formula returns rounding noise for it).
    """
    _, Wg, Dg = outer_factors(eta, y_m)
    a = np.exp(-2.5 * y_m)
    Cs = C * a
    D = C - Cs
    i0s, i1s, k0s, k1s = i0e(Cs), i1e(Cs), k0e(Cs), k1e(Cs)
    i0c, k0c = i0e(C), k0e(C)
    ED = np.exp(-D)
    t1, t4 = Cs * Wg * k1s, 0.4 * Dg * k0s
    a1 = t1 - t4  # c1 e^{C*} / gamma_s'
    a2 = Cs * Wg * i1s + 0.4 * Dg * i0s  # c2 e^{-C*} / gamma_s'
    k_part = a2 * k0c * ED  # c2 K0(C) / gamma_s'
    sign1, log1 = np.sign(a1), np.log(np.abs(a1))
    if ratio is None:
        base = sign1 * np.exp(log1 + D) * i0c + k_part  # R(C): the base condition
    else:
        base = ratio
        b1 = (ratio - k_part) / i0c  # c1 e^{C} / gamma_s' from the base condition
        cond_formula = (np.abs(t1) + np.abs(t4)) / np.abs(a1)
        cond_base = (np.abs(ratio) + np.abs(k_part)) / np.abs(ratio - k_part)
        use = cond_base < cond_formula
        sign1 = np.where(use, np.sign(b1), sign1)
        log1 = np.where(use, np.log(np.abs(b1)) - D, log1)
    return sign1, log1, a2, Cs, D, base


def _inputs(C, eta, y_m, gamma_s_prime, ratio):
    arrays = [np.asarray(v, float) for v in (C, eta, y_m, gamma_s_prime)]
    if ratio is not None:
        arrays.append(np.asarray(ratio, float))
    arrays = np.broadcast_arrays(*arrays)
    C, eta, y_m, g = arrays[:4]
    ratio = arrays[4] if ratio is not None else None
    bad = ~((C > 0) & np.isfinite(C) & (eta > 0) & np.isfinite(eta) & (y_m > 0) & (y_m < 1)
            & np.isfinite(g))
    return C, eta, y_m, g, ratio, bad


def velocity_coefficients(C, eta, y_m, gamma_s_prime=-1.0, ratio=None):
    r"""Coefficients c1, c2 of the inner shear rate and the base shear rate gamma_b.

    .. math::
        c_1 = \gamma_s' [C^* W_g K_1(C^*) - \tfrac{2}{5} D_g K_0(C^*)], \quad
        c_2 = \gamma_s' [C^* W_g I_1(C^*) + \tfrac{2}{5} D_g I_0(C^*)], \quad
        \gamma_b = c_1 I_0(C) + c_2 K_0(C) = R(C)\,\gamma_s'

    Parameters
    ----------
    C : float or ndarray -- constant C, a root of (13) [1]
    eta : float or ndarray -- outer parameter eta [1]
    y_m : float or ndarray -- matching point y*_m [1]
    gamma_s_prime : float or ndarray -- u''(1) [1]; default -1 (granflow's scale)
    ratio : float or ndarray, optional -- the ratio C was solved for.  Then
        ``gamma_b = ratio * gamma_s_prime`` and c1 comes from the base condition where
        that is better conditioned than the formula (MODEL.md: the formula cancels at
        eta 9, y_m 0.9, ratio -0.1; at steep crossings the float64 C does not carry c1 to
        full precision).  Without it, ``gamma_b = R(C) gamma_s'``.

    Returns
    -------
    c1, c2, gamma_b : ndarray -- [1]; NaN for invalid input.  c1 underflows and c2
        overflows only for C* = C e^{-5 y_m/2} above about 700 (C ~ 7e3 at y_m = 0.9; only
        reached near eta L = pi); :func:`u_profile` works in scaled form and is unaffected.

    References
    ----------
    MODEL.md "Matching" (the paper gives no c1, c2; its (12a) drops them).
    """
    C, eta, y_m, g, ratio, bad = _inputs(C, eta, y_m, gamma_s_prime, ratio)
    with np.errstate(all="ignore"):
        sign1, log1, a2, Cs, D, base = _coefficients_scaled(C, eta, y_m, ratio)
        c1 = g * sign1 * np.exp(log1 - Cs)
        c2 = g * a2 * np.exp(Cs)
        gamma_b = g * base
    nan = np.nan
    return np.where(bad, nan, c1), np.where(bad, nan, c2), np.where(bad, nan, gamma_b)


def _panel_level(C):
    """Panels of width ``h = 2**-k`` on [0, 1], with ``h (2.5 C + 5) <= PANEL_LAMBDA_H``.

    ``2.5 s + 5`` bounds the rate of change of the integrand (``I0(s)``, ``K0(s)`` vary
    like ``e^{+-s}`` and ``ds/dy = -2.5 s``; ``e^{-5y}`` where s is small); it is largest
    at the base, s = C.
    """
    if C.size == 1 and math.isfinite(C.flat[0]):  # one profile: skip the numpy overhead
        k = math.ceil(math.log2(max((2.5 * float(C.flat[0]) + 5.0) / PANEL_LAMBDA_H, 2.0)))
        return np.full(C.shape, k, np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.ceil(np.log2((2.5 * C + 5.0) / PANEL_LAMBDA_H))
    return np.clip(np.nan_to_num(k, nan=1.0), 1, None).astype(np.int64)


_CACHE = {}


def _layout(y, k):
    """Nodes and the barycentric matrix from panel node values to the output grid y.

    Depends only on (y, k), so it is computed once per output grid and panel level and
    reused for every point of a sweep (the profile's cost is then two passes over
    n_y x N_NODES numbers, not a barycentric formula per call).
    """
    key = (y.tobytes(), int(k))
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    n_pan = 2 ** int(k)
    h = 1.0 / n_pan
    y_nodes = (np.arange(n_pan)[:, None] + 0.5) * h + 0.5 * h * _NODES  # (P, n)
    panel = np.minimum((y / h).astype(np.int64), n_pan - 1)
    t = (y - (panel + 0.5) * h) / (0.5 * h)
    B = _barycentric(t)
    if len(_CACHE) > 64:
        _CACHE.clear()
    _CACHE[key] = (np.exp(-2.5 * y_nodes), panel, B, h)
    return _CACHE[key]


def _barycentric(t):
    """Rows of weights: the value at t of the degree-16 interpolant through the nodes."""
    d = t[:, None] - _NODES
    exact = d == 0.0
    q = _BARY / np.where(exact, 1.0, d)
    B = q / q.sum(axis=1, keepdims=True)
    hit = exact.any(axis=1)
    B[hit] = exact[hit]
    return B


def _inner_profile(y, C, y_m, g, sign1, log1, a2, Cs, k_all):
    """u_i on the grid y for N points (shape (N, n_y)), and u_i(y_m) (shape (N,)).

    Values at y > y_m are the inner form continued analytically; the caller replaces them.
    """
    n = C.size
    out = np.empty((n, y.size))
    u_ym = np.empty(n)
    la1, sa1 = log1, sign1
    for k in np.unique(k_all):
        e_nodes, panel, B, h = _layout(y, k)
        group = np.flatnonzero(k_all == k)
        n_pan = e_nodes.shape[0]
        rows = max(1, _CHUNK // (n_pan * N_NODES + y.size * N_NODES))
        for lo in range(0, group.size, rows):
            pts = group[lo:lo + rows]
            s = C[pts, None, None] * e_nodes  # (m, P, n)
            csp = Cs[pts, None, None]
            with np.errstate(over="ignore", invalid="ignore"):
                # c1 I0(s) + c2 K0(s) with the exponentials combined: no overflow at C > 700.
                w = g[pts, None, None] * (sa1[pts, None, None] * i0e(s)
                                          * np.exp(s - csp + la1[pts, None, None])
                                          + a2[pts, None, None] * k0e(s) * np.exp(csp - s))
            u_nodes = (0.5 * h) * (w @ _Q.T)  # from each panel's left end to its nodes
            start = np.cumsum(u_nodes[:, :, -1], axis=1)
            u_nodes[:, 1:, :] += start[:, :-1, None]  # u_i at each panel's left end added
            out[pts] = np.einsum("jk,mjk->mj", B, u_nodes[:, panel, :])
            # u_i(y_m): the same interpolation at each point's own y_m.
            pm = np.minimum((y_m[pts] / h).astype(np.int64), n_pan - 1)
            bm = _barycentric((y_m[pts] - (pm + 0.5) * h) / (0.5 * h))
            u_ym[pts] = np.einsum("mk,mk->m", bm, u_nodes[np.arange(pts.size), pm, :])
    return out, u_ym, k_all


def u_profile(y, C, eta, y_m, gamma_s_prime=-1.0, ratio=None):
    r"""Velocity u(y) of the matched solution, (12) as corrected in MODEL.md.

    .. math::
        u(y) = \begin{cases}
          \int_0^y [c_1 I_0(s) + c_2 K_0(s)]\,dy', \quad s = C e^{-5y'/2} & y \le y_m \\
          u_i(y_m) - \frac{2\gamma_s'}{\eta^2}
             \sin\frac{\eta(2 - y_m - y)}{2} \sin\frac{\eta(y - y_m)}{2} & y > y_m
        \end{cases}

    The outer line is ``(gamma_s'/eta^2)[cos(eta L) - cos(eta(1 - y))]`` written as a
    product of sines, which does not cancel for y just above y_m.

    Parameters
    ----------
    y : array_like, shape (n_y,) -- depth y* in [0, 1], ascending (base 0, surface 1) [1]
    C : float or ndarray, shape S -- constant C, a root of (13) [1]
    eta : float or ndarray, shape S -- outer parameter eta [1]
    y_m : float or ndarray, shape S -- matching point y*_m [1]
    gamma_s_prime : float or ndarray, shape S -- u''(1) [1]; default -1
    ratio : float or ndarray, optional -- the ratio C was solved for; passed on to
        :func:`velocity_coefficients` (c1 from the base condition where better).

    Returns
    -------
    u : ndarray, shape S + (n_y,) -- u* [1]; NaN rows for invalid input or C above about
        2e5 (more than 2**MAX_LEVEL panels; reached only within ~1e-4 of eta L = pi).

    References
    ----------
    (12a), (12b) of the paper as corrected in MODEL.md "Velocity"; inner equation (9),
    outer (10a), matching (11).
    """
    y = np.asarray(y, float)
    if y.ndim != 1:
        raise ValueError(f"y must be one-dimensional, got shape {y.shape}")
    # The inner/outer split below locates y_m by bisection of y: an unsorted grid would
    # give silently wrong values, so it is refused.
    if y.size > 1 and not np.all(np.diff(y) >= 0):
        raise ValueError("y must be ascending (base 0 to surface 1)")
    C, eta, y_m, g, ratio, bad = _inputs(C, eta, y_m, gamma_s_prime, ratio)
    shape = C.shape
    C, eta, y_m, g = (v.ravel() for v in (C, eta, y_m, g))
    ratio = ratio.ravel() if ratio is not None else None
    bad = bad.ravel()
    level = _panel_level(np.where(bad, 1.0, C) if bad.any() else C)
    bad = bad | (level > MAX_LEVEL)
    if bad.any():  # computed with harmless stand-ins, set to NaN at the end
        C, eta, g = np.where(bad, 1.0, C), np.where(bad, 1.0, eta), np.where(bad, -1.0, g)
        y_m = np.where(bad, 0.5, y_m)
        ratio = np.where(bad, -1.0, ratio) if ratio is not None else None
        level = np.where(bad, 1, level)
    with np.errstate(all="ignore"):
        sign1, log1, a2, Cs, _, _ = _coefficients_scaled(C, eta, y_m, ratio)
    u, u_ym, _ = _inner_profile(y, C, y_m, g, sign1, log1, a2, Cs, level)
    # Outer region (columns past the smallest y_m).  Corrected (12b), with
    # cos(eta L) - cos(eta(1-y)) = -2 sin(eta(2-y_m-y)/2) sin(eta(y-y_m)/2).
    j0 = int(np.searchsorted(y, y_m.min(), side="right"))
    if j0 < y.size:
        yo = y[j0:]
        e, ym = eta[:, None], y_m[:, None]
        u_out = u_ym[:, None] - (2.0 * g[:, None] / e**2) * (np.sin(0.5 * e * (2.0 - ym - yo))
                                                             * np.sin(0.5 * e * (yo - ym)))
        u[:, j0:] = np.where(yo > ym, u_out, u[:, j0:])
    if bad.any():
        u[bad] = np.nan
    return u.reshape(shape + (y.size,))


def u_normalized(u):
    """Profile normalised by its surface value, ``u / u(1)`` (last point of the grid).

    Parameters
    ----------
    u : ndarray, shape (..., n_y) -- from :func:`u_profile` on a grid ending at y = 1

    Returns
    -------
    ndarray, shape (..., n_y) -- [1]; independent of the scale gamma_s'
    """
    u = np.asarray(u, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return u / u[..., -1:]
