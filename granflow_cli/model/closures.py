"""Closures of the model: packing fractions (8a, 8b), matching point (7a), eta (10b).

Each function is one formula, vectorised over numpy arrays.  Angles are in degrees,
because that is what users type; conversion happens here and nowhere else.
"""

import math

import numpy as np

from .status import CODE, Status

#: Coefficients (slope, intercept) of the paper's linear fits in tan(theta).
PHI_MAX_FIT = (-0.3929, 0.9356)  # (8a)
PHI_BAR_FIT = (-0.5329, 0.9813)  # (8b)


def phi_max(theta, slope=PHI_MAX_FIT[0], intercept=PHI_MAX_FIT[1]):
    r"""Densest packing fraction against inclination, the fit (8a).

    .. math:: \phi_{max}(\theta) = a \tan\theta + b

    Parameters
    ----------
    theta : float or ndarray -- inclination theta [degree]
    slope, intercept : float -- a, b of (8a); defaults are the paper's (-0.3929, 0.9356)

    Returns
    -------
    phi_max : float or ndarray -- phi_max [1]

    References
    ----------
    Eq. (8a) of the paper (fit to simulation data of its ref. [17]).
    """
    return slope * np.tan(np.deg2rad(theta)) + intercept


def phi_bar(theta, slope=PHI_BAR_FIT[0], intercept=PHI_BAR_FIT[1]):
    r"""Mean volume fraction of the layer against inclination, the fit (8b).

    .. math:: \bar\phi(\theta) = a \tan\theta + b

    Parameters
    ----------
    theta : float or ndarray -- inclination theta [degree]
    slope, intercept : float -- a, b of (8b); defaults are the paper's (-0.5329, 0.9813)

    Returns
    -------
    phi_bar : float or ndarray -- mean volume fraction phi-bar [1]

    References
    ----------
    Eq. (8b) of the paper.
    """
    return slope * np.tan(np.deg2rad(theta)) + intercept


def matching_point(phi_max, phi_bar):
    r"""Matching point of the inner and outer volume-fraction solutions, (7a).

    .. math:: y^*_m = \frac{2\bar\phi - \phi_{max}}{\phi_{max}}

    Parameters
    ----------
    phi_max : float or ndarray -- densest packing fraction [1]
    phi_bar : float or ndarray -- mean volume fraction [1]

    Returns
    -------
    y_m : float or ndarray -- matching point y*_m [1]; meaningful only in (0, 1),
        see :func:`phi_regime`.

    References
    ----------
    Eq. (7a) of the paper: mass conservation of the profile (7b, 7c).
    """
    return (2.0 * phi_bar - phi_max) / phi_max


def phi_regime(phi_max, phi_bar):
    """Classify each point: is there a compressible solution (7) with 0 < y_m < 1?

    Parameters
    ----------
    phi_max, phi_bar : float or ndarray -- packing fractions [1]

    Returns
    -------
    status : ndarray of int8 -- :class:`Status` codes: ``VALID``,
        ``NO_COMPRESSIBLE_SOLUTION`` where ``phi_bar >= phi_max`` (y_m >= 1; with the
        paper's fits this is theta below about 18.078 deg), ``Y_M_OUT_OF_RANGE`` where
        ``2 phi_bar <= phi_max`` (y_m <= 0).
    """
    phi_max, phi_bar = np.broadcast_arrays(np.asarray(phi_max, float), np.asarray(phi_bar, float))
    status = np.full(phi_max.shape, CODE.VALID, dtype=np.int8)
    status[2.0 * phi_bar <= phi_max] = CODE.Y_M_OUT_OF_RANGE
    status[phi_bar >= phi_max] = CODE.NO_COMPRESSIBLE_SOLUTION
    # NaN inputs fail both comparisons; they must not pass as valid.
    status[~(np.isfinite(phi_max) & np.isfinite(phi_bar))] = CODE.NO_COMPRESSIBLE_SOLUTION
    return status


def eta_radicand(theta, mu_s, l_star, alpha_star, phi_max, phi_bar):
    r"""The quantity under the square root of (10b); eta exists where it is positive.

    .. math:: \eta^2 = \frac{(\tan\theta - \mu_s)\,\phi_{max}^3\,(\phi_{max} - \bar\phi)}
                          {\mu_s\,\ell^{*2}\,\alpha^*}

    Parameters
    ----------
    theta : float or ndarray -- inclination [degree]
    mu_s : float or ndarray -- static friction coefficient mu_s [1]
    l_star : float or ndarray -- nonlocal length l* = l/H [1]
    alpha_star : float or ndarray -- pressure scale alpha* = alpha/(rho_s g H cos theta) [1]
    phi_max, phi_bar : float or ndarray -- packing fractions [1]

    References
    ----------
    Eq. (10b) of the paper (the paper writes mu for mu_s).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return ((np.tan(np.deg2rad(theta)) - mu_s) * phi_max**3 * (phi_max - phi_bar)
                / (mu_s * l_star**2 * alpha_star))


def eta_from_material(theta, mu_s, l_star, alpha_star, phi_max, phi_bar):
    """Parameter eta of the outer velocity equation (10a), from (10b), with a regime flag.

    Parameters are those of :func:`eta_radicand`.

    Returns
    -------
    eta : ndarray -- eta [1]; NaN where undefined
    status : ndarray of int8 -- ``VALID``, or ``ETA_UNDEFINED`` where
        ``tan theta <= mu_s``, ``phi_max <= phi_bar`` or the radicand is otherwise
        not a positive finite number.

    References
    ----------
    Eq. (10b) of the paper.
    """
    radicand = np.asarray(eta_radicand(theta, mu_s, l_star, alpha_star, phi_max, phi_bar), float)
    ok = np.isfinite(radicand) & (radicand > 0) & (np.tan(np.deg2rad(theta)) > mu_s)
    eta = np.where(ok, np.sqrt(np.where(ok, radicand, 1.0)), np.nan)
    status = np.where(ok, CODE.VALID, CODE.ETA_UNDEFINED).astype(np.int8)
    return eta, status


def no_solution_threshold(phi_max_slope=PHI_MAX_FIT[0], phi_max_intercept=PHI_MAX_FIT[1],
                          phi_bar_slope=PHI_BAR_FIT[0], phi_bar_intercept=PHI_BAR_FIT[1]):
    r"""Inclination [degree] at which the fits give ``phi_bar = phi_max`` (y_m = 1).

    Both fits are linear in ``tan theta``, so they cross at

    .. math:: \tan\theta_c = \frac{b_{\bar\phi} - b_{max}}{a_{max} - a_{\bar\phi}}

    Below it ``phi_bar > phi_max``: no compressible solution (18.078 deg with the paper's
    fits).  NaN if the fits never cross at a positive inclination.

    References
    ----------
    Fits (8a), (8b) and (7a) of the paper.
    """
    slope = phi_max_slope - phi_bar_slope
    if slope == 0:
        return math.nan
    t = (phi_bar_intercept - phi_max_intercept) / slope
    return math.degrees(math.atan(t)) if t > 0 else math.nan
