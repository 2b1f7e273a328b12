r"""First guesses: the explicit l* = 0 solution, blended with a surface layer.

With ``l* = 0``, (1b) is ``p_c = Pi(phi)`` and (4a) integrates in closed form
(docs/bvp.md section 2):

.. math::
    1 - y = \alpha^* \left[\frac{\phi_{max}}{e^5} - \frac{3}{4e^4}
            - \frac{1}{4\phi_{max}^4}\right], \qquad e = \phi_{max} - \phi .

It is a plateau just below phi_max that falls to 0 only within ``~alpha*/phi_max^5`` of the
surface.  With ``l* > 0`` the fall is spread over the layer
``delta = (112 alpha* l*^2 / phi_max^4)^(1/3)``; the guess multiplies the l* = 0 profile by
``1 - exp(-s/delta)`` and picks alpha* so that the blended profile carries the mass.
"""

import numpy as np

from . import kernels
from .equations import ln_pi_closure, log_sigmoid

#: Prefactor of the surface-layer thickness estimate delta = (112 alpha* l*^2/phi_max^4)^(1/3)
#: (docs/bvp.md section 3; from balancing l*^2 Pi' phi'' against p_c near the surface).
LAYER_COEFF = kernels.LAYER_COEFF



class GuessError(ValueError):
    """No explicit first guess carries the requested mass (reported as a status, not raised)."""

def layer_thickness_estimate(alpha_star, l_star, phi_max):
    """Surface-layer thickness estimate ``(112 alpha* l*^2 / phi_max^4)^(1/3)`` [1]."""
    return (LAYER_COEFF * alpha_star * l_star**2 / phi_max**4) ** (1.0 / 3.0)


def _ln_bracket(xi, phi_max):
    """ln of the bracket f = phi_max/e^5 - 3/(4e^4) - 1/(4 phi_max^4) as a function of xi.

    Written as ``f = phi_max x (8 - 10x + 10x^2 - 5x^3 + x^4) / (4 e^5)`` with
    ``x = phi/phi_max``: the three printed terms cancel as phi -> 0 (f ~ 2 phi/phi_max^5).
    """
    ln_x = log_sigmoid(xi)
    x = np.exp(ln_x)
    ln_e = np.log(phi_max) + log_sigmoid(-xi)
    poly = 8.0 + x * (-10.0 + x * (10.0 + x * (-5.0 + x)))
    return np.log(phi_max / 4.0) + ln_x + np.log(poly) - 5.0 * ln_e


def explicit_xi(s, alpha_star, phi_max, n_bisect=48):
    """xi of the explicit l* = 0 solution at distances s = 1 - y from the surface.

    ``s = alpha* f(phi)`` is monotone in xi; bisection on xi in [-60, 60] (vectorised)
    is robust where Newton would step past phi_max; 48 halvings of [-60, 60] leave 4e-13
    in xi.
    """
    target = np.log(np.asarray(s, float)) - np.log(alpha_star)
    lo = np.full(target.shape, -60.0)
    hi = np.full(target.shape, 60.0)
    for _ in range(n_bisect):
        mid = 0.5 * (lo + hi)
        above = _ln_bracket(mid, phi_max) > target
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    return 0.5 * (lo + hi)


def _explicit_deficit(e_b, phi_max):
    r"""alpha* and the mass deficit ``int_0^1 e dy`` of the l* = 0 solution with base value e_b.

    ``alpha* = 1/f(e_b)`` (the base is s = 1); integrating by parts,
    ``int_0^1 e ds = e_b + alpha* [F(phi_max) - F(e_b)]`` with
    ``F(e) = -phi_max/(4e^4) + 1/(4e^3) - e/(4 phi_max^4)``, an antiderivative of f.
    """
    m = phi_max
    f_b = m / e_b**5 - 0.75 / e_b**4 - 0.25 / m**4
    alpha = 1.0 / f_b

    def big_f(e):
        return -m / (4.0 * e**4) + 1.0 / (4.0 * e**3) - e / (4.0 * m**4)

    return alpha, e_b + alpha * (big_f(m) - big_f(e_b))


def guess_alpha(phi_max, phi_bar, l_star):
    """alpha* for which the blended guess carries the mass phi_bar (approximately).

    Mass deficit = deficit of the l* = 0 plateau (:func:`_explicit_deficit`) + ``phi_max *
    delta`` lost in the layer; both grow with alpha*, so one bracketed root in ln e_b:
    :func:`granflow_cli.bvp.kernels.guess_alpha`, compiled (Brent's method as scipy's
    brentq; in Python with scipy's brentq it took ~50 us a solve and scipy.optimize's
    import).  Where the layer alone holds more than the deficit (very large l*), alpha*
    comes from the layer term alone.

    Raises
    ------
    GuessError -- very dilute layers (phi_bar well below phi_max / 2, theta above ~59 deg
    with the fits): no base deficit e_b below phi_max holds the mass.
    """
    alpha, status = kernels.guess_alpha(float(phi_max), float(phi_bar), float(l_star))
    if status != kernels.OK:
        raise GuessError(f"no first guess holds the mass phi_bar = {phi_bar:.6g} "
                         f"below phi_max = {phi_max:.6g} (layer too dilute)")
    return float(alpha)


def blended_guess(t, alpha_star, phi_max, l_star, layer_scale=1.0):
    """Guess of the states [xi, z, w = ln(p_c/Pi)] on the mesh t = ln(1 - y) (regular mode).

    The fast solver uses the compiled twin, :func:`granflow_cli.bvp.kernels.blended_guess`.

    Returns
    -------
    Y : ndarray, shape (3, len(t))
    """
    s = np.exp(t)
    delta = layer_scale * layer_thickness_estimate(alpha_star, l_star, phi_max)
    xi0 = explicit_xi(s, alpha_star, phi_max)
    # blend: phi = phi_l0 (1 - exp(-s/delta)); in logit form with ln(1 - exp(-s/delta)).
    ln_phi0 = np.log(phi_max) + log_sigmoid(xi0)
    ln_blend = np.log(-np.expm1(-s / delta))
    ln_phi = ln_phi0 + ln_blend
    phi = np.exp(ln_phi)
    xi = ln_phi - np.log(phi_max - phi)
    z = np.gradient(xi, t)
    # p_c = mass above: int_0^s phi ds' = int phi e^t dt, from the surface (phi ~ linear
    # below the truncation: the first cell carries phi(s0) s0 / 2).
    integrand = phi * s
    p = np.concatenate(([0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(t))))
    p += phi[0] * s[0] / 2.0
    w = np.log(p) - ln_pi_closure(ln_phi, np.log(phi_max - phi), np.log(alpha_star))
    return np.vstack((xi, z, w))
