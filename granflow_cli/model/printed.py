"""The paper's velocity formulas as printed, for the checks that show why they are corrected.

docs/model.md gives the corrected forms (computed by :mod:`granflow_cli.model.velocity`
and :mod:`granflow_cli.model.reference`); these are the printed ones, at mpmath
precision, and the analytic u'' of the corrected solution.  Used by the report
(granflow_cli/report/claims.py), never by a sweep.
"""

import mpmath as mp
import numpy as np
from scipy.special import i1, k1

from .velocity import velocity_coefficients


def u_second_derivative(y, C, eta, y_m, ratio, gamma_s_prime=-1.0):
    r"""u''(y) of the matched solution (12), analytically from its coefficients.

    .. math:: u'' = -\tfrac52 s\,[c_1 I_1(s) - c_2 K_1(s)],\ s = C e^{-5y/2}\ (y \le y_m);
              \qquad u'' = \gamma_s' \cos(\eta (1 - y))\ (y > y_m)

    u'' jumps at y_m: the shear-work condition (11) does not make it continuous.

    Parameters
    ----------
    y : ndarray -- heights [1]; C, eta, y_m, ratio : float -- one point of (13) [1]
    gamma_s_prime : float -- u''(1) [1]

    References
    ----------
    Inner solution of (9) (``w = c1 I0(s) + c2 K0(s)``) and (12b) as corrected in
    docs/model.md.
    """
    y = np.asarray(y, float)
    c1, c2, _ = (float(v) for v in velocity_coefficients(C, eta, y_m, gamma_s_prime,
                                                          ratio=ratio))
    s = C * np.exp(-2.5 * y)
    inner = -2.5 * s * (c1 * i1(s) - c2 * k1(s))
    outer = gamma_s_prime * np.cos(eta * (1.0 - y))
    return np.where(y <= y_m, inner, outer)


def printed_12a_mp(C):
    r"""The inner velocity as printed, (12a): a function of y at the current mpmath precision.

    .. math:: u_i = G^{2,0}_{1,3}\left(-\tfrac{s^2}{4}\right) + G^{3,0}_{1,3}\left(\tfrac s2,
              \tfrac12\right), \quad s = C e^{-5y/2}

    without the coefficients c1, c2 and the additive constant (so ``u_i(0) != 0``).
    """
    Cm = mp.mpf(C)

    def g2(z):
        return mp.re(mp.meijerg([[], [1]], [[0, 0], [0]], -z**2 / 4))

    def g3(z):
        return mp.meijerg([[], [1]], [[0, 0, 0], []], z / 2, r=mp.mpf(1) / 2)

    def u(y):
        s = Cm * mp.exp(-5 * mp.mpf(y) / 2)
        return g2(s) + g3(s)

    return u


def printed_12b_mp(eta, y_m, gamma_s_prime, u_m=0):
    r"""The outer velocity as printed, (12b): a function of y (mpmath).

    .. math:: u_o = u_i(y_m) + \frac{\gamma_s'}{\eta}\left\{\cos[\sqrt\eta (1 - y)]
              - \cos[\sqrt\eta (1 - y_m)]\right\}

    It solves ``u''' + eta u' = 0``, not (10a), and gives ``u''(1) = -gamma_s'``.
    """
    eta, g, L, u_m = mp.mpf(eta), mp.mpf(gamma_s_prime), 1 - mp.mpf(y_m), mp.mpf(u_m)

    def u(y):
        return u_m + g / eta * (mp.cos(mp.sqrt(eta) * (1 - mp.mpf(y))) - mp.cos(mp.sqrt(eta) * L))

    return u
