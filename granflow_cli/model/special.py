"""Small numerical helpers for (13) and (12): outer factors with their small-x series.

Nothing here is a physics formula on its own; :mod:`.ratio` and :mod:`.velocity` use these
to evaluate the relation (13) and the profile (12) without overflow (C > 700) and without
cancellation (y_m -> 1), the hard cases of docs/model.md section 5.
"""

import numpy as np

_np_exp, _np_log, _np_sin, _np_cos = np.exp, np.log, np.sin, np.cos
_np_expm1, _np_log1p = np.expm1, np.log1p

#: Below this |x| = eta L, ``cos x - sin x / x`` is taken from its series (hard case y_m -> 1:
#: at x = 1e-8 the direct form returns pure rounding noise).
DG_SERIES_BELOW = 0.75

# Series of Dg(x) = cos x - sin x / x = sum_{n>=1} (-1)^n 2n x^{2n} / (2n+1)!, in z = x^2;
# at |x| < 0.75 the first omitted term (n = 10) is below 1e-18 relative.
_DG_COEFFS = tuple((-1.0) ** n * 2.0 * n / float(np.prod(np.arange(1, 2 * n + 2, dtype=float)))
                   for n in range(1, 10))


def dg_factor(x):
    r"""The shear-work factor of the matching, ``Dg = cos x - sin x / x``.

    .. math:: D_g(x) = \cos x - \frac{\sin x}{x}
              = -\frac{x^2}{3} + \frac{x^4}{30} - \frac{x^6}{840} + \dots

    Parameters
    ----------
    x : float or ndarray -- eta (1 - y_m) [1], > 0

    Returns
    -------
    Dg : ndarray -- [1]; the series is used for |x| < :data:`DG_SERIES_BELOW`, because the
        direct difference cancels catastrophically as y_m -> 1 (docs/model.md section 5, hard case
        ``y_m -> 1``).

    References
    ----------
    docs/model.md section 4.3 (the ``u_o'(y_m)/L + u_o''(y_m)`` of (11), divided by gamma_s').
    """
    x = np.asarray(x, float)
    z = x * x
    series = _DG_COEFFS[-1]
    for coeff in _DG_COEFFS[-2::-1]:  # Horner in z
        series = series * z + coeff
    series = series * z
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = np.cos(x) - np.sin(x) / x
    return np.where(np.abs(x) < DG_SERIES_BELOW, series, direct)


def outer_factors(eta, y_m):
    r"""``x = eta L``, ``Wg = -sin(x)/eta`` and ``Dg = cos x - sin x / x`` of the matching.

    .. math:: L = 1 - y_m, \quad x = \eta L, \quad W_g = -\frac{\sin x}{\eta}
              = -L\,\mathrm{sinc}(x), \quad D_g = \cos x - \frac{\sin x}{x}

    ``gamma_s' Wg`` is ``u_o'(y_m)`` and ``gamma_s' Dg`` is ``u_o'(y_m)/L + u_o''(y_m)``,
    the right-hand sides of the two matching conditions.

    Parameters
    ----------
    eta : float or ndarray -- outer parameter eta of (10a) [1]
    y_m : float or ndarray -- matching point y*_m [1]

    Returns
    -------
    x, Wg, Dg : ndarray -- [1]

    References
    ----------
    docs/model.md section 4.3; (12b) as corrected in section 4.2.
    """
    eta = np.asarray(eta, float)
    L = 1.0 - np.asarray(y_m, float)  # exact in float64 for y_m near 1 (Sterbenz)
    x = eta * L
    # -L sin(x)/x would need a 0/0 guard; sin(x)/eta has no cancellation at small x.
    with np.errstate(divide="ignore", invalid="ignore"):
        Wg = -np.sin(x) / eta
    return x, Wg, dg_factor(x)


def is_scalar(v):
    """True for a Python or numpy number or a 0-d array: the single-point fast paths
    (``np.ndim`` costs about a microsecond a call, which adds up there)."""
    return isinstance(v, (float, int)) or (isinstance(v, (np.ndarray, np.generic))
                                           and v.ndim == 0)


def exp_one(x):
    """``e^x`` of one float, as numpy's ``exp`` gives it for an array element.

    The single-point paths use this (and :func:`log_one`, :func:`sin_one`, :func:`cos_one`) instead
    of :mod:`math`: libm and numpy's vectorised loops differ in the last bit for a few
    percent of arguments, and a point must get the same bits alone as in a sweep.
    """
    return float(_np_exp(x))


def log_one(x):
    """``ln x`` of one float, as numpy's ``log`` gives it (see :func:`exp_one`)."""
    return float(_np_log(x))


def expm1_one(x):
    """``e^x - 1`` of one float, as numpy's ``expm1`` gives it (see :func:`exp_one`)."""
    return float(_np_expm1(x))


def log1p_one(x):
    """``ln(1 + x)`` of one float, as numpy's ``log1p`` gives it (see :func:`exp_one`)."""
    return float(_np_log1p(x))


def sin_one(x):
    """``sin x`` of one float, as numpy's ``sin`` gives it (see :func:`exp_one`)."""
    return float(_np_sin(x))


def cos_one(x):
    """``cos x`` of one float, as numpy's ``cos`` gives it (see :func:`exp_one`)."""
    return float(_np_cos(x))


def outer_factors_scalar(eta, y_m):
    """``(Wg, Dg)`` of :func:`outer_factors` for Python floats (the single-point paths:
    the same series below :data:`DG_SERIES_BELOW`, and the same bits: numpy's sin and cos,
    see :func:`exp_one`)."""
    L = 1.0 - y_m
    x = eta * L
    Wg = -sin_one(x) / eta
    if abs(x) < DG_SERIES_BELOW:  # y_m -> 1: the direct difference cancels
        z = x * x
        Dg = _DG_COEFFS[-1]
        for coeff in _DG_COEFFS[-2::-1]:
            Dg = Dg * z + coeff
        Dg *= z
    else:
        Dg = cos_one(x) - sin_one(x) / x
    return Wg, Dg
