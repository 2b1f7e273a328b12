r"""The constant C of the inner velocity from the implicit relation (13), in float64.

The relation, in the form of docs/model.md section 4.3 (the paper's (13) exactly: its
denominator is ``5 eta``):

.. math::
    R(C) = W_g C^* [I_0(C) K_1(C^*) + I_1(C^*) K_0(C)]
         + \tfrac{2}{5} D_g [I_0(C^*) K_0(C) - I_0(C) K_0(C^*)],
    \qquad C^* = C e^{-5 y_m/2},

with ``Wg``, ``Dg`` from :func:`granflow_cli.model.special.outer_factors`.  Every product
pairs an ``I`` at one argument with a ``K`` at the other, so with exponentially scaled
Bessel functions ``R = e^{D} S`` with ``D = C - C* = C (1 - e^{-5 y_m/2})`` and

.. math::
    S(C) = W_g C^* [i_0(C) k_1(C^*) + i_1(C^*) k_0(C) e^{-2D}]
         + \tfrac{2}{5} D_g [i_0(C^*) k_0(C) e^{-2D} - i_0(C) k_0(C^*)]

(``i_n = I_n e^{-z}``, ``k_n = K_n e^{z}``) finite for every C > 0.  The root finder works
on ``S`` and ``D`` only, never on ``R`` itself, so ratios down to -1e300 (C near 800) are
solved without overflow (docs/model.md section 5, hard case "very negative R").

Two forms of the kernels: the array ones (a sweep's chunks) and ``*_scalar`` twins for one
point, where numpy's per-call cost made a single C about 5x slower (the < 0.3 ms target of
one C + u, ``python -m granflow_cli.bench.model``).  The twins do the same operations in the
same order with numpy's own exp, log, sin and cos, so a point gives the same bits alone and
in any batch: tests/model/test_batch_invariance.py
(``test_solve_c_of_one_point_is_the_array_result``) checks it.  The module is over 400
lines because the scan, the bracket folding, the safeguarded Newton and the conditioning
estimate of one relation belong together.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import i0e, i1e, k0e, k1e

from .special import (exp_one, expm1_one, is_scalar, log1p_one, log_one, outer_factors,
                      outer_factors_scalar)
from .status import Status

#: Length of the last axis of :attr:`CSolution.roots`.
MAX_ROOTS = 4

#: Points are flagged ``VALID_ILL_CONDITIONED`` when either C (given the ratio to float64
#: precision) or the ratio reproduced by the float64 C is estimated to have a relative
#: error above this (fewer than ~8 digits); see :func:`_conditioning`.
ILL_CONDITIONED_ERROR = 1e-8

_EPS = np.finfo(float).eps
_EPS_FLOAT = float(_EPS)

_MAX_ITER = 200
#: The Newton step below which C is converged to rounding (relative): the stopping rule
#: without an accuracy target, and the error it leaves.
_ROUNDING_STEP = 4.0 * _EPS_FLOAT
#: Factor on the quadratic-convergence estimate of the error Newton leaves when it stops
#: early (``|step|^3 / |previous step|^2`` is an estimate, not a bound; the rounding of
#: the stop, ``_ROUNDING_STEP``, is the least it leaves).
_NEWTON_SAFETY = 10.0
#: Factor on the rounding estimate ``|kappa| (eps + noise)`` of C's error in its bound
#: (the Bessel functions' own errors are a few eps, which the estimate counts once).
C_BOUND_SAFETY = 4.0


def newton_tolerance(rtol):
    """The Newton error wanted for an accuracy target ``rtol`` (None: stop at rounding,
    the rule without a target): a hundredth of rtol, so that C's error stays below rtol
    after the conditioning's share."""
    return None if rtol is None else 0.01 * float(rtol)


def _conditioning(C, S, P, T, r0, d1):
    """(kappa, forward, backward) at a root; arrays or floats.

    ``kappa = d ln C / d ln|R| = S / (C P)``.  With the relative size of the rounding
    error of the evaluated R, ``noise = eps T / (|S| + |R0| e^{-D})`` (T: magnitudes of the
    four products; the ratio's natural scale |R| + |R0| keeps R = 0 meaningful):
    ``forward = |kappa| (eps + noise)``, the relative error of C;
    ``backward = eps C |P| / (|S| + |R0| e^{-D}) + noise``, the relative error to which the
    float64 C reproduces the ratio (large at the steep crossings).
    """
    with np.errstate(all="ignore"):
        denom = np.abs(S) + np.abs(r0) * np.exp(-C * d1)
        noise = _EPS * T / denom
        kappa = S / (C * P)
        forward = np.abs(kappa) * (_EPS + noise)
        backward = _EPS * C * np.abs(P) / denom + noise
    return kappa, forward, backward


def _conditioning_scalar(C, S, P, T, r0, d1):
    """:func:`_conditioning` for Python floats: ``(kappa, forward, fmax(forward, backward))``, with
    the array path's bits (numpy's exp, see :func:`~granflow_cli.model.special.exp_one`)."""
    eps = _EPS_FLOAT
    try:
        denom = abs(S) + abs(r0) * exp_one(-C * d1)
        noise = eps * T / denom
        kappa = S / (C * P)
        forward = abs(kappa) * (eps + noise)
        backward = eps * C * abs(P) / denom + noise
    except ZeroDivisionError:  # the degenerate cases, with numpy's inf/NaN semantics
        kappa, forward, backward = (float(v) for v in _conditioning(
            *(np.float64(v) for v in (C, S, P, T, r0, d1))))
    return kappa, forward, float(np.fmax(forward, backward))


def _decay(y_m):
    """``a = e^{-5 y_m/2} = C*/C`` and ``1 - a = dD/dC`` (expm1: accurate for small y_m)."""
    return np.exp(-2.5 * y_m), -np.expm1(-2.5 * y_m)


def _scaled_relation(C, Wg, Dg, a):
    """``S = R e^{-D}`` of (13), ``P = R'(C) e^{-D}`` and ``T``, the sum of the magnitudes
    of the four products of S (the scale of its rounding error), on arrays (4 Bessel calls).

    ``R'`` is the C-derivative of (13), from ``I0' = I1``, ``K0' = -K1``,
    ``I1'(z) = I0 - I1/z``, ``K1'(z) = -K0 - K1/z`` and ``dC*/dC = a``.
    """
    Cs = C * a
    E2 = np.exp(-2.0 * (C - Cs))
    i0, i1, k0, k1 = (f(np.stack((C, Cs))) for f in (i0e, i1e, k0e, k1e))
    i0c, i0s, i1c, i1s = i0[0], i0[1], i1[0], i1[1]
    k0c, k0s, k1c, k1s = k0[0], k0[1], k1[0], k1[1]
    wc = Wg * Cs
    dg = 0.4 * Dg
    S = wc * (i0c * k1s + i1s * k0c * E2) + dg * (i0s * k0c * E2 - i0c * k0s)  # (13) / e^D
    P = (wc * (i1c * k1s - a * i0c * k0s + E2 * (a * i0s * k0c - i1s * k1c))
         + dg * (a * i0c * k1s - i1c * k0s + E2 * (a * i1s * k0c - i0s * k1c)))
    T = np.abs(wc) * (i0c * k1s + i1s * k0c * E2) + np.abs(dg) * (i0s * k0c * E2 + i0c * k0s)
    return S, P, T


def _scaled_relation_scalar(C, Wg, Dg, a):
    """:func:`_scaled_relation` for one Python float (the single-point fast path; the same
    operations, so the same bits)."""
    Cs = C * a
    E2 = exp_one(-2.0 * (C - Cs))
    i0c, i0s, i1c, i1s = float(i0e(C)), float(i0e(Cs)), float(i1e(C)), float(i1e(Cs))
    k0c, k0s, k1c, k1s = float(k0e(C)), float(k0e(Cs)), float(k1e(C)), float(k1e(Cs))
    wc = Wg * Cs
    dg = 0.4 * Dg
    S = wc * (i0c * k1s + i1s * k0c * E2) + dg * (i0s * k0c * E2 - i0c * k0s)
    P = (wc * (i1c * k1s - a * i0c * k0s + E2 * (a * i0s * k0c - i1s * k1c))
         + dg * (a * i0c * k1s - i1c * k0s + E2 * (a * i1s * k0c - i0s * k1c)))
    T = abs(wc) * (i0c * k1s + i1s * k0c * E2) + abs(dg) * (i0s * k0c * E2 + i0c * k0s)
    return S, P, T


def _scaled_relation_only(C, Wg, Dg, a):
    """``S = R e^{-D}`` alone (the scan needs no derivative): 6 Bessel values, 4 calls."""
    Cs = C * a
    E2 = np.exp(-2.0 * (C - Cs))
    i0 = i0e(np.stack((C, Cs)))
    k0 = k0e(np.stack((C, Cs)))
    return (Wg * Cs * (i0[0] * k1e(Cs) + i1e(Cs) * k0[0] * E2)
            + 0.4 * Dg * (i0[1] * k0[0] * E2 - i0[0] * k0[1]))


def _inputs(C, eta, y_m):
    C, eta, y_m = np.broadcast_arrays(*(np.asarray(v, float) for v in (C, eta, y_m)))
    bad = ~((eta > 0) & np.isfinite(eta) & (y_m > 0) & (y_m < 1) & (C >= 0) & np.isfinite(C))
    return C, eta, y_m, bad


def log_ratio_of_c(C, eta, y_m):
    r"""``ln|R(C)|`` and ``sign R(C)`` of (13), finite for any C > 0 (no overflow).

    .. math:: \ln|R| = C (1 - e^{-5y_m/2}) + \ln|S(C)|

    Parameters
    ----------
    C : float or ndarray -- constant C of the inner solution [1], > 0
    eta : float or ndarray -- outer parameter eta [1], > 0
    y_m : float or ndarray -- matching point y*_m [1], in (0, 1)

    Returns
    -------
    log_abs : ndarray -- ln|R| [1] (-inf where R = 0; NaN for invalid input)
    sign : ndarray -- sign of R (-1, 0, 1; NaN for invalid input)

    References
    ----------
    Eq. (13) of the paper in the form of docs/model.md 4.3; the log form is the remedy for
    ratios down to -1e300.
    """
    C, eta, y_m, bad = _inputs(C, eta, y_m)
    _, Wg, Dg = outer_factors(eta, y_m)
    a, d1 = _decay(y_m)
    with np.errstate(all="ignore"):
        S, _, _ = _scaled_relation(C, Wg, Dg, a)
        log_abs = np.log(np.abs(S)) + C * d1
    return np.where(bad, np.nan, log_abs), np.where(bad, np.nan, np.sign(S))


def ratio_of_c(C, eta, y_m):
    r"""The ratio ``R = gamma_b / gamma_s'`` as a function of C, relation (13).

    .. math::
        R = W_g C^* [I_0(C) K_1(C^*) + I_1(C^*) K_0(C)]
          + \tfrac{2}{5} D_g [I_0(C^*) K_0(C) - I_0(C) K_0(C^*)]

    Parameters
    ----------
    C : float or ndarray -- constant C of the inner solution [1], >= 0 (C = 0 gives the
        limit :func:`ratio_limit_small_c`)
    eta : float or ndarray -- outer parameter eta of (10a) [1], > 0
    y_m : float or ndarray -- matching point y*_m [1], in (0, 1)

    Returns
    -------
    R : ndarray -- gamma_b / gamma_s' [1]; +-inf where ``|R|`` exceeds the float64 range
        (C above about 790 at y_m = 0.9; use :func:`log_ratio_of_c` there); NaN for invalid
        input (eta <= 0, y_m outside (0, 1), C < 0, NaN).

    References
    ----------
    Eq. (13) of the paper; docs/model.md section 4.3 (``Wg = -sin(x)/eta``,
    ``Dg = cos x - sin x / x``, denominator 5 eta).  Evaluated as ``e^{D} S`` with scaled
    Bessel functions.
    """
    C, eta, y_m, bad = _inputs(C, eta, y_m)
    _, Wg, Dg = outer_factors(eta, y_m)
    a, d1 = _decay(y_m)
    with np.errstate(all="ignore"):
        S = _scaled_relation_only(C, Wg, Dg, a)
        R = S * np.exp(C * d1)
    R = np.where(C == 0, Wg - y_m * Dg, R)  # the C -> 0 limit; K0(0) is infinite
    return np.where(bad, np.nan, R)


def ratio_limit_small_c(eta, y_m):
    r"""Small-C limit of (13): ``R0 = Wg - y_m Dg``.

    .. math:: R_0 = \lim_{C \to 0} R(C) = W_g - y_m D_g

    (from ``C* I0(C) K1(C*) -> 1`` and ``K0(C) - K0(C*) -> -5 y_m/2``).  Ratios beyond it
    (e.g. in (R0, 0) at eta = 3, y_m = 0.9, where R0 = -0.0717) have no real C where R(C)
    is monotone; they need the oscillatory A < 0 inner solution (docs/model.md section 5).

    Parameters
    ----------
    eta : float or ndarray -- outer parameter eta [1], > 0
    y_m : float or ndarray -- matching point y*_m [1], in (0, 1)

    Returns
    -------
    R0 : ndarray -- [1]; NaN for invalid input

    References
    ----------
    Eq. (13) of the paper; docs/model.md section 5, "R beyond the small-C limit".
    """
    eta, y_m = np.broadcast_arrays(np.asarray(eta, float), np.asarray(y_m, float))
    _, Wg, Dg = outer_factors(eta, y_m)
    bad = ~((eta > 0) & np.isfinite(eta) & (y_m > 0) & (y_m < 1))
    return np.where(bad, np.nan, Wg - y_m * Dg)


@dataclass(frozen=True)
class CSolution:
    """Result of :func:`solve_c`; every field has the broadcast shape S of the inputs.

    Attributes
    ----------
    C : ndarray (S) -- the reported root (rule in :func:`solve_c`) [1]; NaN without one
    roots : ndarray (S + (MAX_ROOTS,)) -- all roots found in C > 0, ascending, NaN-padded
        (if more than MAX_ROOTS were found, the largest MAX_ROOTS)
    n_roots : ndarray (S) of int -- number of roots found
    status : ndarray (S) of int8 -- :class:`~granflow_cli.model.status.Status` code
    sensitivity : ndarray (S) -- ``d ln C / d ln|R|`` at the reported root [1]
    ratio_limit : ndarray (S) -- the small-C limit R0 = Wg - y_m Dg [1]
    error_bound : ndarray (S) -- a-posteriori bound of ``|C / C_exact - 1|`` [1]
        (:func:`c_bound`: the conditioning times the rounding of (13), plus what the
        Newton stopping rule leaves); NaN without a root
    """

    C: np.ndarray
    roots: np.ndarray
    n_roots: np.ndarray
    status: np.ndarray
    sensitivity: np.ndarray
    ratio_limit: np.ndarray
    error_bound: np.ndarray = None


# Scan grid in C (per point): fixed small-C points where R(C) ~ R0, a dense log grid over
# the range where R(C) has its structure, and a tail out to the asymptotic root estimates.
_SMALL_C = np.array([1e-30, 1e-15, 1e-8, 1e-5, 1e-3])
_MAIN = np.geomspace(1e-2, 1.0, 41)  # times C_main: 10 points per decade
_N_TAIL = 14
_CLUSTER = np.array([0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.25])
_C_CAP = 1e250
_TAIL_T = np.linspace(0.0, 1.0, _N_TAIL)[1:]


def _scan_bounds(R, Wg, Dg, a, d1):
    """``(c_main, c_s, c_hi)`` of the scan grid of each point (1-D arrays).

    ``c_main``: top of the dense part (depends on y_m); ``c_s``: the large-C zero of S
    (eta, y_m); ``c_hi``: end of the tail, the largest of c_main, 1.3 c_s and the asymptotic
    root of the ratio.  The grid is a function of these three (:func:`_grid_rows`).
    """
    # R(C) changes on the scale of D = C (1 - a): stretch the dense part for small y_m.
    c_main = 100.0 * np.maximum(1.0, 0.9 / d1)
    with np.errstate(all="ignore"):
        # Root for large |R|: ln|R| ~ D + ln(|Wg| sqrt(a C)/2) (docs/model.md 5: C ~ ln|R|/(1-a)).
        c_r = 1.5 * (np.log1p(np.abs(R)) + 2.0 * np.abs(np.log(np.abs(Wg))) + 10.0) / d1
        # Zero of S at large C (the steep crossing, and the roots that run to large C as
        # eta L -> pi): Wg C* (1 + 3/(8C*)) ~ (2/5) Dg, from the large-argument Bessel series.
        q = 0.4 * Dg / Wg
        c_s = np.where(q > 0, (q - 0.375) / a, 0.0)
    c_r = np.minimum(np.nan_to_num(c_r, nan=_C_CAP, posinf=_C_CAP), _C_CAP)
    c_s = np.minimum(np.nan_to_num(c_s, nan=0.0, posinf=_C_CAP), _C_CAP)
    c_hi = np.maximum(np.maximum(c_r, 1.3 * c_s), c_main)
    return c_main, c_s, c_hi


def _grid_rows(c_main, c_s, c_hi):
    """Per-point grid (N, G) of C values, ascending, from :func:`_scan_bounds`."""
    n = c_main.size
    tail = c_main[:, None] * (c_hi / c_main)[:, None] ** _TAIL_T
    cluster = np.where(c_s[:, None] > 1.0, c_s[:, None] * _CLUSTER, c_main[:, None])
    grid = np.concatenate((np.broadcast_to(_SMALL_C, (n, _SMALL_C.size)),
                           c_main[:, None] * _MAIN, tail, cluster), axis=1)
    return np.sort(grid, axis=1)


def _scan(eta, y_m, R, Wg, Dg, a, d1):
    """The scan grid (N, G), S on it and ``e^{-D}`` on it, for N points (1-D arrays).

    The grid and S depend on (eta, y_m, c_hi) only, not on the ratio itself (wherever the
    ratio's asymptotic root is below the dense part, as it is along a sweep's ratio axis):
    they are computed once per distinct (eta, y_m, c_hi) of the batch, and once per
    distinct C of a grid row (the tail and the cluster repeat c_main where they are not
    needed).  Every value is the one the point alone would get, bit for bit; only the
    work is shared.
    """
    _, c_s, c_hi = _scan_bounds(R, Wg, Dg, a, d1)
    if R.size > 1:
        keys = np.stack((eta, y_m, c_hi), axis=1)
        _, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        inv = inv.reshape(-1)
    else:
        first = inv = np.zeros(R.size, np.int64)
    c_main = 100.0 * np.maximum(1.0, 0.9 / d1[first])
    grid = _grid_rows(c_main, c_s[first], c_hi[first])
    new = np.ones(grid.shape, bool)
    new[:, 1:] = grid[:, 1:] != grid[:, :-1]  # first of each run of equal C in a row
    rows, cols = np.nonzero(new)
    Sg = np.empty(grid.shape)
    with np.errstate(all="ignore"):
        f = first[rows]
        Sg[rows, cols] = _scaled_relation_only(grid[rows, cols], Wg[f], Dg[f], a[f])
        ED = np.exp(-grid * d1[first, None])
    src = np.maximum.accumulate(np.where(new, np.arange(grid.shape[1]), 0), axis=1)
    Sg = np.take_along_axis(Sg, src, axis=1)
    return grid[inv], Sg[inv], ED[inv]


def _residual(C, S, R, d1):
    """Scaled residual ``F = S - R e^{-D} = e^{-D} (R(C) - R)``: finite for any R, C."""
    return S - R * np.exp(-C * d1)


def _fold_brackets(lo, hi, f_lo, f_mid, R, Wg, Dg, a, d1, rounds=6, m=8):
    """Look for two roots hidden in (lo, hi) around a discrete extremum of F.

    A near-tangent pair of roots (a ratio close to a maximum of R(C), e.g. a positive
    ratio near the top of R(C) at eta = 9, y_m = 0.9) can fall between two scan points;
    F then dips towards zero without changing sign at the grid.  The dip is narrowed by
    sampling ``m`` interior points per round.  Returns arrays (owner, lo, hi, S_lo, S_hi,
    F_lo) of the brackets found.
    """
    owner = np.arange(lo.size)
    sigma = np.where(f_mid > 0, 1.0, -1.0)
    found = []
    t = np.linspace(0.0, 1.0, m + 2)
    for _ in range(rounds):
        if owner.size == 0:
            break
        cs = lo[:, None] * (hi / lo)[:, None] ** t  # log spacing, ends included
        S = _scaled_relation_only(cs, Wg[owner, None], Dg[owner, None], a[owner, None])
        F = _residual(cs, S, R[owner, None], d1[owner, None])
        pos = F > 0
        change = pos[:, :-1] != pos[:, 1:]
        has = change.any(axis=1)
        if has.any():
            rows, cols = np.nonzero(change & has[:, None])
            found.append((owner[rows], cs[rows, cols], cs[rows, cols + 1],
                          S[rows, cols], S[rows, cols + 1], F[rows, cols]))
        keep = ~has
        owner, cs, F, sg = owner[keep], cs[keep], F[keep], sigma[keep]
        lo, hi, sigma = lo[keep], hi[keep], sg
        if owner.size == 0:
            break
        j = np.argmin(sg[:, None] * F[:, 1:-1], axis=1) + 1
        r = np.arange(owner.size)
        lo, hi = cs[r, j - 1], cs[r, j + 1]
    if not found:
        e = np.empty(0)
        return np.empty(0, int), e, e, e, e, e
    return tuple(np.concatenate(parts) for parts in zip(*found))


def _divide(p, q):
    """``p / q`` with numpy's semantics (inf or NaN, no exception) for Python floats."""
    with np.errstate(all="ignore"):
        return float(np.divide(p, q))


def _newton_start(lo, hi, v_lo, v_hi, use_log):
    """First iterate in (lo, hi): the secant through the bracket's ends, whose residuals
    the scan already has (in ln C for the residual F on a wide bracket, where F varies
    like ln C), else the midpoint.  Arrays or floats; a function of the point alone."""
    wide = hi > 2.0 * lo
    in_log = wide & ~use_log
    with np.errstate(all="ignore"):
        t_lo = np.where(in_log, np.log(lo), lo)
        t_hi = np.where(in_log, np.log(hi), hi)
        t = t_lo - v_lo * ((t_hi - t_lo) / (v_hi - v_lo))
        x = np.where(in_log, np.exp(t), t)
        mid = np.where(wide, np.sqrt(lo * hi), 0.5 * (lo + hi))
    return np.where((x > lo) & (x < hi), x, mid)


def _newton_start_scalar(lo, hi, v_lo, v_hi, use_log):
    """:func:`_newton_start` for Python floats (the same operations, the same bits)."""
    wide = hi > 2.0 * lo
    in_log = wide and not use_log
    t_lo, t_hi = (log_one(lo), log_one(hi)) if in_log else (lo, hi)
    dv = v_hi - v_lo
    x = math.nan
    if dv != 0.0 and math.isfinite(dv) and math.isfinite(v_lo):
        t = t_lo - v_lo * ((t_hi - t_lo) / dv)
        x = exp_one(t) if in_log else t
    if lo < x < hi:
        return x
    return math.sqrt(lo * hi) if wide else 0.5 * (lo + hi)


def _newton_bracketed_scalar(lo, hi, lo_pos, use_log, R, Wg, Dg, a, d1, s_lo, s_hi,
                             tau=None):
    """Safeguarded Newton (rtsafe) for one bracket; returns (C, converged, S, P, T, err).

    The same iteration as :func:`_newton_bracketed`, operation for operation (numpy's exp
    and log): a point solved alone gets the bits it gets in a batch.  ``tau``: the
    Newton error wanted (:func:`newton_tolerance`); ``err`` is the relative error of C
    that the stopping rule leaves (:func:`_newton_stop`).
    """
    log_r = log_one(abs(R)) if use_log else 0.0
    if use_log:
        v_lo = log_one(abs(s_lo)) + lo * d1 - log_r
        v_hi = log_one(abs(s_hi)) + hi * d1 - log_r
    else:
        v_lo = s_lo - R * exp_one(-lo * d1)
        v_hi = s_hi - R * exp_one(-hi * d1)
    x = _newton_start_scalar(lo, hi, v_lo, v_hi, use_log)
    prev = math.nan  # the last Newton step relative to x (NaN after a bisection)
    for _ in range(_MAX_ITER):
        S, P, T = _scaled_relation_scalar(x, Wg, Dg, a)
        if use_log:  # g = ln|S| + D - ln|R|, g' = P / S
            v = log_one(abs(S)) + x * d1 - log_r
            dv = P / S if S != 0.0 else _divide(P, S)
        else:  # F = S - R e^{-D}, F' = P - (1 - a) F
            v = S - R * exp_one(-x * d1)
            dv = P - d1 * v
        if v == 0.0:
            return x, True, S, P, T, _ROUNDING_STEP
        if (v > 0.0) == lo_pos:
            lo = x
        else:
            hi = x
        xn = x - v / dv if dv != 0.0 else math.nan
        if abs(xn - x) <= _ROUNDING_STEP * x:  # the step is below the rounding of x
            return (xn if lo <= xn <= hi else x), True, S, P, T, _ROUNDING_STEP
        newton_ok = lo < xn < hi
        if tau is not None:
            rel = abs(xn - x) / x
            est = rel * rel * rel / (prev * prev) if newton_ok else math.nan
        if not newton_ok:
            xn = math.sqrt(lo * hi) if hi > 2.0 * lo else 0.5 * (lo + hi)
        if hi - lo <= _ROUNDING_STEP * hi:
            return xn, True, S, P, T, _ROUNDING_STEP
        if tau is not None:
            if est <= tau:  # quadratic convergence puts xn this close (NaN: no)
                return xn, True, S, P, T, max(_NEWTON_SAFETY * est, _ROUNDING_STEP)
            if hi - lo <= tau * lo:  # the root is in [lo, hi]
                return xn, True, S, P, T, (hi - lo) / lo
            prev = rel if newton_ok else math.nan
        x = xn
    return math.nan, False, math.nan, math.nan, math.nan, math.nan


def _newton_bracketed(lo, hi, lo_pos, use_log, R, Wg, Dg, a, d1, s_lo, s_hi, tau=None):
    """Vectorised safeguarded Newton over many brackets at once (the sweep path).

    Each bracket's iterates depend on its own data only (element-wise operations): a root
    has the same bits whatever the batch.  Starts at the secant of the bracket
    (:func:`_newton_start`); stops when the Newton step falls below the rounding of C
    (4 eps C), when the bracket is that narrow, or at an exact zero; with ``tau``
    (:func:`newton_tolerance`) also when quadratic convergence puts the next iterate
    within ``tau`` of the root (``|step|^3 / |previous step|^2``, both relative to C) or
    the bracket is ``tau`` wide.  S, P and T are those of the last evaluation, for the
    conditioning; ``err`` the relative error of C that the stopping rule leaves.
    """
    nb = lo.size
    root = np.full(nb, np.nan)
    conv = np.zeros(nb, bool)
    S_out, P_out, T_out, err_out = (np.full(nb, np.nan) for _ in range(4))
    with np.errstate(all="ignore"):
        log_r = np.where(use_log, np.log(np.abs(R)), 0.0)
        v_lo = np.where(use_log, np.log(np.abs(s_lo)) + lo * d1 - log_r,
                        s_lo - R * np.exp(-lo * d1))
        v_hi = np.where(use_log, np.log(np.abs(s_hi)) + hi * d1 - log_r,
                        s_hi - R * np.exp(-hi * d1))
        x = _newton_start(lo, hi, v_lo, v_hi, use_log)
    act = np.arange(nb)
    prev = np.full(nb, np.nan)
    with np.errstate(all="ignore"):
        for _ in range(_MAX_ITER):
            if act.size == 0:
                break
            S, P, T = _scaled_relation(x, Wg[act], Dg[act], a[act])
            ul = use_log[act]
            F = S - R[act] * np.exp(-x * d1[act])
            v = np.where(ul, np.log(np.abs(S)) + x * d1[act] - log_r[act], F)
            dv = np.where(ul, P / S, P - d1[act] * F)
            same = (v > 0) == lo_pos[act]
            lo_a = np.where(same, x, lo[act])
            hi_a = np.where(same, hi[act], x)
            lo[act], hi[act] = lo_a, hi_a
            xn = x - v / dv
            small = np.abs(xn - x) <= _ROUNDING_STEP * x
            newton_ok = (xn > lo_a) & (xn < hi_a)
            mid = np.where(hi_a > 2.0 * lo_a, np.sqrt(lo_a * hi_a), 0.5 * (lo_a + hi_a))
            done = (v == 0) | small | (hi_a - lo_a <= _ROUNDING_STEP * hi_a)
            inside = (xn >= lo_a) & (xn <= hi_a)
            final = np.where(v == 0, x, np.where(small, np.where(inside, xn, x),
                                                 np.where(newton_ok, xn, mid)))
            err = np.full(act.size, _ROUNDING_STEP)
            if tau is not None:
                rel = np.abs(xn - x) / x
                p_a = prev[act]
                est = np.where(newton_ok, rel * rel * rel / (p_a * p_a), np.nan)
                quick = ~done & (est <= tau)
                narrow = ~done & ~quick & (hi_a - lo_a <= tau * lo_a)
                err = np.where(quick, np.fmax(_NEWTON_SAFETY * est, _ROUNDING_STEP),
                               np.where(narrow, (hi_a - lo_a) / lo_a, err))
                done = done | quick | narrow
                prev[act] = np.where(newton_ok, rel, np.nan)
            xn = np.where(newton_ok, xn, mid)
            d = act[done]
            root[d] = final[done]
            conv[d] = True
            S_out[d], P_out[d], T_out[d], err_out[d] = S[done], P[done], T[done], err[done]
            act, x = act[~done], xn[~done]
    return root, conv, S_out, P_out, T_out, err_out


def _solve_valid(eta, y_m, R, tau=None):
    """All roots and the reported one for N valid points (1-D arrays); ``tau``: the Newton
    error wanted (None: to rounding).  Returns, per bracket, its owner, root, converged,
    kappa, the larger of the forward and backward errors, and C's error bound."""
    n = R.size
    _, Wg, Dg = outer_factors(eta, y_m)
    a, d1 = _decay(y_m)
    grid, Sg, ED = _scan(eta, y_m, R, Wg, Dg, a, d1)
    with np.errstate(all="ignore"):
        Fg = Sg - R[:, None] * ED  # _residual on the grid
    pos = Fg > 0
    rows, cols = np.nonzero(pos[:, :-1] != pos[:, 1:])
    owner = [rows]
    lo, hi = [grid[rows, cols]], [grid[rows, cols + 1]]
    s_lo, s_hi, f_lo = [Sg[rows, cols]], [Sg[rows, cols + 1]], [Fg[rows, cols]]
    # Discrete extrema of F towards zero without a sign change: possible hidden root pairs.
    same = (pos[:, :-2] == pos[:, 1:-1]) & (pos[:, 1:-1] == pos[:, 2:])
    sig = np.where(pos[:, 1:-1], 1.0, -1.0)
    dip = same & (sig * Fg[:, 1:-1] < sig * Fg[:, :-2]) & (sig * Fg[:, 1:-1] < sig * Fg[:, 2:])
    if dip.any():
        dr, dc = np.nonzero(dip)
        with np.errstate(all="ignore"):
            fo, flo, fhi, fslo, fshi, fflo = _fold_brackets(
                grid[dr, dc], grid[dr, dc + 2], Fg[dr, dc], Fg[dr, dc + 1], R[dr],
                Wg[dr], Dg[dr], a[dr], d1[dr])
        owner.append(dr[fo])
        lo.append(flo), hi.append(fhi), s_lo.append(fslo), s_hi.append(fshi), f_lo.append(fflo)
    owner, lo, hi, s_lo, s_hi, f_lo = (np.concatenate(v) for v in
                                       (owner, lo, hi, s_lo, s_hi, f_lo))
    Rb = R[owner]
    # Log form where R(C) keeps the sign of R across the bracket (large |R|: Newton on
    # ln|R(C)| - ln|R| is nearly linear in C); the scaled residual elsewhere (steep
    # crossings through R = 0, where ln|R(C)| has a singularity).
    sr = np.sign(Rb)
    use_log = (np.sign(s_lo) == sr) & (np.sign(s_hi) == sr) & (sr != 0)
    lo_pos = np.where(use_log, (f_lo > 0) == (Rb > 0), f_lo > 0)
    args = (Rb, Wg[owner], Dg[owner], a[owner], d1[owner])
    root, conv, S, P, T, err = _newton_bracketed(lo.copy(), hi.copy(), lo_pos, use_log,
                                                 *args, s_lo, s_hi, tau)
    kappa, forward, backward = _conditioning(root, S, P, T, (Wg - y_m * Dg)[owner], d1[owner])
    return owner, root, conv, kappa, np.fmax(forward, backward), c_bound(forward, err)


def c_bound(forward, newton_error):
    """The bound of C's relative error: the rounding estimate ``|kappa| (eps + noise)``
    (:func:`_conditioning`) times :data:`C_BOUND_SAFETY`, plus the error the Newton
    stopping rule leaves.  Arrays or floats."""
    return C_BOUND_SAFETY * forward + newton_error


def _scan_one(R, Wg, Dg, a, d1):
    """:func:`_scan` of one point given as Python floats: the grid of
    :func:`_scan_bounds` and :func:`_grid_rows` built with floats (numpy's log and log1p),
    S, e^{-D} and the residual F on it; the same bits as the point gets in a batch."""
    c_main = 100.0 * max(1.0, 0.9 / d1)
    with np.errstate(all="ignore"):
        l_wg = log_one(abs(Wg))
        c_r = 1.5 * (log1p_one(abs(R)) + 2.0 * abs(l_wg) + 10.0) / d1
        c_r = _C_CAP if math.isnan(c_r) else min(c_r, _C_CAP)
        q = 0.4 * Dg / Wg if Wg != 0.0 else _divide(0.4 * Dg, Wg)
        c_s = (q - 0.375) / a if q > 0 else 0.0
        c_s = 0.0 if math.isnan(c_s) else min(c_s, _C_CAP)
        c_hi = max(max(c_r, 1.3 * c_s), c_main)
        cluster = c_s * _CLUSTER if c_s > 1.0 else np.full(_CLUSTER.size, c_main)
        C = np.concatenate((_SMALL_C, c_main * _MAIN, c_main * (c_hi / c_main) ** _TAIL_T,
                            cluster))
        C.sort()
        # _scaled_relation_only, without its stacking (the same operations)
        Cs = C * a
        E2 = np.exp(-2.0 * (C - Cs))
        i0c, k0c = i0e(C), k0e(C)
        S = (Wg * Cs * (i0c * k1e(Cs) + i1e(Cs) * k0c * E2)
             + 0.4 * Dg * (i0e(Cs) * k0c * E2 - i0c * k0e(Cs)))
        ED = np.exp(-C * d1)
        return C, S, ED, S - R * ED


def _solve_one(eta, y_m, R, tau=None):
    """:func:`_solve_valid` for one point, with Python floats where numpy overhead
    dominates, and the same operations (so the same bits as in a batch).

    Returns lists (roots ascending, converged, kappa, backward, bound) and R0.
    """
    Wg, Dg = outer_factors_scalar(eta, y_m)
    a = exp_one(-2.5 * y_m)
    d1 = -expm1_one(-2.5 * y_m)
    r0 = Wg - y_m * Dg
    grid, Sg, ED, Fg = _scan_one(R, Wg, Dg, a, d1)
    pos = Fg > 0
    ks = np.flatnonzero(pos[:-1] != pos[1:]).tolist()
    gl, sl, fl = grid.tolist(), Sg.tolist(), Fg.tolist()
    brackets = [(gl[k], gl[k + 1], sl[k], sl[k + 1], fl[k]) for k in ks]
    # Discrete extrema of F towards zero without a sign change (as in _solve_valid: with
    # the three signs equal, sig F is |F|): local minima of |F| first, then the signs.
    A = np.abs(Fg)
    cand = np.flatnonzero((A[1:-1] < A[:-2]) & (A[1:-1] < A[2:])).tolist()
    pl = pos.tolist()
    dc = [j for j in cand if pl[j] == pl[j + 1] == pl[j + 2]]
    if dc:
        dc = np.array(dc)
        one = np.ones(dc.size)
        with np.errstate(all="ignore"):
            _, flo, fhi, fslo, fshi, fflo = _fold_brackets(
                grid[dc], grid[dc + 2], Fg[dc], Fg[dc + 1], R * one, Wg * one, Dg * one,
                a * one, d1 * one)
        brackets += list(zip(*(v.tolist() for v in (flo, fhi, fslo, fshi, fflo))))
    out = []
    sr = (R > 0) - (R < 0)
    for lo, hi, slo, shi, flo in brackets:
        use_log = sr != 0 and ((slo > 0) - (slo < 0)) == sr and ((shi > 0) - (shi < 0)) == sr
        lo_pos = ((flo > 0) == (R > 0)) if use_log else bool(flo > 0)
        C, conv, S, P, T, err = _newton_bracketed_scalar(float(lo), float(hi), lo_pos,
                                                         use_log, R, Wg, Dg, a, d1, slo, shi,
                                                         tau)
        kappa, forward, backward = _conditioning_scalar(C, S, P, T, r0, d1)
        out.append((C, conv, kappa, backward, c_bound(forward, err)))
    # Ascending, unconverged (NaN) last, ties in bracket order: np.lexsort's order.
    out.sort(key=lambda r: (math.isnan(r[0]), 0.0 if math.isnan(r[0]) else r[0]))
    return out, r0


def solve_c(eta, y_m, ratio, rtol=None):
    r"""Every root C > 0 of the relation (13) ``R(C) = ratio``, vectorised.

    Method: for each point, the scaled residual ``F(C) = e^{-D}(R(C) - ratio)`` is scanned
    on a log grid of about 70 values of C (dense from 1e-2 to 100 and out to the larger of
    the asymptotic root ``C ~ (ln|R| + ...)/(1 - e^{-5 y_m/2})`` and the large-C zero of
    ``S``, ``C* ~ (2/5) Dg/Wg``, which is where the roots go as ``eta L -> pi``).  Each sign
    change is refined by safeguarded Newton (bisection fallback) on ``ln|R(C)| - ln|ratio|``
    where R(C) keeps the sign of the ratio across the bracket, on ``F`` otherwise.  A
    discrete extremum of F towards zero is searched for a hidden pair of roots.

    Root reported in ``C``: the **largest** root.  For ``eta L < pi``, ``Wg < 0`` and
    ``R -> -inf`` as ``C -> inf``; the largest root is the one on the branch that reaches
    the Bagnold limit ``R -> -inf`` of the paper, and it moves continuously with the ratio
    along that branch (the other root, for a ratio between R0 and the maximum of R(C),
    lies on the branch that starts at R0 as C -> 0).  The same rule is applied for
    ``eta L >= pi``; all roots are in ``roots``.

    Parameters
    ----------
    eta : float or ndarray -- outer parameter eta of (10a) [1], > 0
    y_m : float or ndarray -- matching point y*_m [1], in (0, 1)
    ratio : float or ndarray -- R = gamma_b / gamma_s' [1], finite
    rtol : float, optional -- the accuracy wanted: Newton stops once its own error is
        :func:`newton_tolerance` (quadratic-convergence estimate) or the bracket is that
        narrow; None (default): Newton to rounding, the values of every earlier version

    Returns
    -------
    CSolution -- arrays of the broadcast shape S of the inputs.  ``status``:

        * ``VALID``;
        * ``VALID_ILL_CONDITIONED``: the estimated relative error of C, or of the ratio
          that the float64 C reproduces, exceeds ``ILL_CONDITIONED_ERROR = 1e-8`` (fewer
          than ~8 digits).  With ``noise = eps T / (|R| + |R0|)`` the rounding error of the
          evaluated R (T: magnitudes of its four products), C's error is
          ``|sensitivity| (eps + noise)`` (large near R0 and near folds of R(C)) and the
          ratio's is ``eps C |R'(C)| / (|R| + |R0|) + noise`` (large at the steep crossings
          of docs/model.md section 5, e.g. eta 12, y_m 0.85 at C = 27.77, where
          ``|sensitivity|`` is only
          ~1e-9: C is well determined but does not carry c1, so pass ``ratio`` on to
          :func:`~granflow_cli.model.velocity.u_profile` there);
        * ``NO_ROOT``: no C > 0 solves (13) (ratio beyond R0 on a monotone R(C); the
          oscillatory A < 0 branch is not solved), or the ratio is not finite; C is NaN and
          ``ratio_limit`` holds R0;
        * ``ROOT_NOT_CONVERGED``: the refinement of the reported root failed (C is NaN);
        * ``Y_M_OUT_OF_RANGE`` (y_m <= 0 or NaN), ``NO_COMPRESSIBLE_SOLUTION`` (y_m >= 1),
          ``ETA_UNDEFINED`` (eta <= 0 or not finite): C and ratio_limit NaN.

    References
    ----------
    Eq. (13) of the paper in the form of docs/model.md 4.3; its section 5 (hard cases).
    """
    if is_scalar(eta) and is_scalar(y_m) and is_scalar(ratio):
        single = _solve_c_scalar(float(eta), float(y_m), float(ratio), newton_tolerance(rtol))
        if single is not None:
            return single
    eta, y_m, ratio = np.broadcast_arrays(*(np.asarray(v, float) for v in (eta, y_m, ratio)))
    shape = eta.shape
    eta, y_m, ratio = eta.ravel(), y_m.ravel(), ratio.ravel()
    n = eta.size
    status = np.full(n, Status.VALID, np.int8)
    ok_y = (y_m > 0) & (y_m < 1)
    status[~(y_m > 0)] = Status.Y_M_OUT_OF_RANGE
    status[y_m >= 1] = Status.NO_COMPRESSIBLE_SOLUTION
    ok_eta = np.isfinite(eta) & (eta > 0)
    status[ok_y & ~ok_eta] = Status.ETA_UNDEFINED
    ok_geom = ok_y & ok_eta
    status[ok_geom & ~np.isfinite(ratio)] = Status.NO_ROOT
    valid = ok_geom & np.isfinite(ratio)
    ratio_limit = ratio_limit_small_c(np.where(ok_geom, eta, 1.0), np.where(ok_geom, y_m, 0.5))
    ratio_limit = np.where(ok_geom, ratio_limit, np.nan)

    C = np.full(n, np.nan)
    roots = np.full((n, MAX_ROOTS), np.nan)
    n_roots = np.zeros(n, np.int64)
    sensitivity = np.full(n, np.nan)
    bound = np.full(n, np.nan)
    idx = np.flatnonzero(valid)
    if idx.size:
        owner, root, conv, kappa, backward, err = _solve_valid(
            eta[idx], y_m[idx], ratio[idx], newton_tolerance(rtol))
        # Sort brackets by (point, root) so that the last of each point is its largest root.
        order = np.lexsort((root, owner))
        owner, root, conv, kappa, backward, err = (v[order] for v in
                                                   (owner, root, conv, kappa, backward, err))
        counts = np.bincount(owner, minlength=idx.size)
        n_roots[idx] = counts
        start = np.cumsum(counts) - counts
        rank_from_end = counts[owner] - 1 - (np.arange(owner.size) - start[owner])
        keep = rank_from_end < MAX_ROOTS
        slot = MAX_ROOTS - 1 - rank_from_end[keep]
        # Ascending and left-aligned: shift so that a point's smallest kept root is slot 0.
        slot = slot - (MAX_ROOTS - np.minimum(counts, MAX_ROOTS))[owner[keep]]
        block = np.full((idx.size, MAX_ROOTS), np.nan)
        block[owner[keep], slot] = np.where(conv[keep], root[keep], np.nan)
        roots[idx] = block
        has = counts > 0
        last = (start + counts - 1)[has]
        pts = idx[has]
        ok = conv[last]
        C[pts] = np.where(ok, root[last], np.nan)
        sensitivity[pts] = np.where(ok, kappa[last], np.nan)
        bound[pts] = np.where(ok, err[last], np.nan)
        ill = ~(backward[last] <= ILL_CONDITIONED_ERROR)
        status[pts] = np.where(ok, np.where(ill, Status.VALID_ILL_CONDITIONED, Status.VALID),
                               Status.ROOT_NOT_CONVERGED)
        status[idx[~has]] = Status.NO_ROOT
    return CSolution(C=C.reshape(shape), roots=roots.reshape(shape + (MAX_ROOTS,)),
                     n_roots=n_roots.reshape(shape), status=status.reshape(shape),
                     sensitivity=sensitivity.reshape(shape),
                     ratio_limit=ratio_limit.reshape(shape), error_bound=bound.reshape(shape))


def _solve_c_scalar(eta, y_m, ratio, tau=None):
    """One valid point (0-d inputs): the low-overhead path of :func:`solve_c`.

    Returns None for invalid input, which the array path then classifies.
    """
    if not (0.0 < y_m < 1.0 and 0.0 < eta < math.inf and math.isfinite(ratio)):
        return None
    out, r0 = _solve_one(eta, y_m, ratio, tau)
    roots = np.full(MAX_ROOTS, np.nan)
    kept = out[-MAX_ROOTS:]
    roots[:len(kept)] = [c if ok else np.nan for c, ok, _, _, _ in kept]
    if not out:
        C, kappa, status, bound = np.nan, np.nan, Status.NO_ROOT, np.nan
    else:
        C, ok, kappa, backward, bound = out[-1]
        if not ok:
            C, kappa, status, bound = np.nan, np.nan, Status.ROOT_NOT_CONVERGED, np.nan
        elif not backward <= ILL_CONDITIONED_ERROR:
            status = Status.VALID_ILL_CONDITIONED
        else:
            status = Status.VALID
    return CSolution(C=np.array(C), roots=roots, n_roots=np.array(len(out)),
                     status=np.array(status, np.int8), sensitivity=np.array(kappa),
                     ratio_limit=np.array(r0), error_bound=np.array(bound))
