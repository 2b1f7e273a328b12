"""Matched-asymptotic volume-fraction profile (7b, 7c)."""

import numpy as np


def phi_asymptotic(y, phi_max, phi_bar):
    r"""Volume fraction of the matched-asymptotic solution, (7b) and (7c).

    .. math::
        \phi(y) = \phi_{max} \quad (y \le y_m), \qquad
        \phi(y) = \frac{\phi_{max}^2 (1 - y)}{2(\phi_{max} - \bar\phi)} \quad (y > y_m)

    Parameters
    ----------
    y : ndarray, shape (n_y,) -- height y* in [0, 1] (base 0, surface 1) [1]
    phi_max, phi_bar : float or ndarray, shape (...) -- packing fractions [1]; points
        without a compressible solution (``phi_bar >= phi_max``) give NaN.

    Returns
    -------
    phi : ndarray, shape (..., n_y) -- volume fraction [1]

    References
    ----------
    Eqs. (7a)-(7c) of the paper.
    """
    y = np.asarray(y, float)
    phi_max = np.asarray(phi_max, float)[..., np.newaxis]
    phi_bar = np.asarray(phi_bar, float)[..., np.newaxis]
    y_m = (2.0 * phi_bar - phi_max) / phi_max  # (7a)
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = phi_max**2 * (1.0 - y) / (2.0 * (phi_max - phi_bar))  # (7c)
    phi = np.where(y <= y_m, phi_max, outer)  # (7b) below the matching point
    valid = (phi_bar < phi_max) & (y_m > 0.0)
    return np.where(valid, phi, np.nan)
