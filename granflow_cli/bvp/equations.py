r"""The volume-fraction problem (4a) + (1b) + (2) in the solver's variables.

Physics (dimensionless, docs/bvp.md section 1; phi_min = 0):

.. math::
    \frac{dp_c}{dy} = -\phi, \qquad
    p_c = \Pi(\phi) - \ell^{*2}\,\Pi'(\phi)\,\phi'', \qquad
    \Pi(\phi) = \alpha^* \frac{\phi^2}{(\phi_{max} - \phi)^5}

Solver variables (all chosen so that the thin surface layer and the bounds
``0 < phi < phi_max`` are handled by construction; docs/bvp.md section 3):

* coordinate ``t = ln(1 - y) = ln s``: the base ``y = 0`` is ``t = 0``; the free surface
  ``y = 1`` is ``t = -inf`` and is truncated at ``t0 = ln s0`` (``s0 <= 1e-9``);
* ``xi = ln(phi / (phi_max - phi))`` (logit), so ``phi = phi_max * sigmoid(xi)``;
* ``z = d xi / dt`` (``phi' = 0`` at the base is ``z(0) = 0``);
* ``w = ln(M / Pi(phi))`` with ``M = p_c - p_c(1) = int_y^1 phi dy`` the mass above
  (``M > 0`` everywhere below the surface; in regular mode ``p_c(1) = 0`` and ``M = p_c``).
  In logs the near-surface mass ``M ~ s^2`` keeps its relative accuracy, which the
  collocation residual (scaled by ``1 + |f|``) would otherwise lose: there ``M`` is 1e-13
  while it decides the layer.  Taking the ratio to Pi removes the cancellation
  ``1 - p_c/Pi`` in the bulk (where ``p_c ~ Pi``), which multiplied by ``1/l*^2`` set a
  rounding floor of ~1e-9 on the residual at ``l* = 1e-3`` with ``ln p_c`` as the variable.
  The surface pressure ``P = p_c(1)`` (fixed_alpha mode) is kept out of the state: with
  ``ln p_c`` as the state, the mass is the small relative variation of ``p_c = P + M``
  (3e-4 of it at ``P = 2500``), so a residual at tol hid a 1 % error in alpha*.

With ``e = phi_max - phi`` and ``phi_ss = d^2 phi / ds^2 = d^2 phi / dy^2``, (1b) gives

.. math::
    \phi_{ss} = \frac{\phi\,e\,(1 - p_c/\Pi)}{\ell^{*2}\,(2\phi_{max} + 3\phi)}

and, with ``d/ds = e^{-t} d/dt`` and ``phi_t = (phi e / phi_max) z``,

.. math::
    z_t = z - \frac{e - \phi}{\phi_{max}} z^2
          + e^{2t}\,\frac{\phi_{max}\,(1 - e^{w} - P/\Pi)}{\ell^{*2}(2\phi_{max} + 3\phi)},
    \qquad
    w_t = \frac{e^{t}\,\phi}{M} - \frac{(2e + 5\phi)\,z}{\phi_{max}},
    \quad M = \Pi(\phi)\,e^{w},\ p_c = P + M.

Exponentials are capped so that no intermediate overflows on a wild Newton iterate.
"""

import numpy as np

#: Largest exponent passed to exp (float64 overflows at ~709.8); a guard for wild
#: Newton iterates far from the solution, never active at a converged solution.
_EXP_CAP = 700.0


def log_sigmoid(x):
    """ln(1 / (1 + exp(-x))), accurate for both signs of x."""
    return -np.logaddexp(0.0, -x)


def phi_from_xi(xi, phi_max):
    """phi = phi_max * sigmoid(xi) and e = phi_max - phi, both without cancellation.

    Returns
    -------
    phi, e, ln_phi, ln_e : ndarray
    """
    ln_phi = np.log(phi_max) + log_sigmoid(xi)
    ln_e = np.log(phi_max) + log_sigmoid(-xi)
    return np.exp(ln_phi), np.exp(ln_e), ln_phi, ln_e


def ln_pi_closure(ln_phi, ln_e, q):
    r"""ln Pi(phi) of (2) with phi_min = 0: ``q + 2 ln phi - 5 ln(phi_max - phi)``, q = ln alpha*."""
    return q + 2.0 * ln_phi - 5.0 * ln_e


def rhs(t, Y, q, phi_max, l_star, ln_p_surface=-np.inf):
    """Right-hand side of the first-order system in (t, [xi, z, w]); vectorised over t.

    Parameters
    ----------
    t : ndarray, shape (m,) -- t = ln(1 - y) [1]
    Y : ndarray, shape (3, m) -- xi, z = dxi/dt, w = ln(M / Pi(phi)), M = p_c - p_c(1)
    q : float -- ln alpha*
    phi_max, l_star : float -- phi_max [1], l* [1]
    ln_p_surface : float -- ln p_c(1); -inf (the default) is the regular problem

    Returns
    -------
    dY/dt : ndarray, shape (3, m)
    """
    xi, z, w = Y
    phi, e, ln_phi, ln_e = phi_from_xi(xi, phi_max)
    # e^{2t} (1 - p_c/Pi) = e^{2t} - e^{2t + w} - e^{2t} P/Pi: p_c/Pi is ~1e16 at the
    # surface end.
    forcing = np.exp(2.0 * t) - np.exp(np.minimum(2.0 * t + w, _EXP_CAP))
    if np.isfinite(ln_p_surface):
        forcing -= _surface_pressure_term(t, ln_p_surface, q, ln_phi, ln_e)
    dz = (z - (e - phi) / phi_max * z**2
          + forcing * phi_max / (l_star**2 * (2.0 * phi_max + 3.0 * phi)))
    # (4a): d ln M / dt = s phi / M, minus d ln Pi / dt = (2 e + 5 phi) z / phi_max.
    dw = (np.exp(np.minimum(t - ln_phi + 5.0 * ln_e - q - w, _EXP_CAP))
          - (2.0 * e + 5.0 * phi) / phi_max * z)
    return np.vstack((z, dz, dw))


def _surface_pressure_term(t, ln_p_surface, q, ln_phi, ln_e):
    """``e^{2t} P / Pi(phi)``: the surface pressure's share of ``e^{2t} p_c / Pi``."""
    return np.exp(np.minimum(2.0 * t + ln_p_surface - ln_pi_closure(ln_phi, ln_e, q),
                             _EXP_CAP))


def rhs_jacobian(t, Y, q, phi_max, l_star, ln_p_surface=-np.inf):
    """Analytic Jacobians of :func:`rhs`: d f / d Y (3, 3, m) and d f / d q (3, 1, m)."""
    xi, z, w = Y
    phi, e, ln_phi, ln_e = phi_from_xi(xi, phi_max)
    m = phi_max
    pe = phi * e / m  # d phi / d xi = -d e / d xi
    e2t = np.exp(2.0 * t)
    e2tw = np.exp(np.minimum(2.0 * t + w, _EXP_CAP))
    forcing = e2t - e2tw
    den = l_star**2 * (2.0 * m + 3.0 * phi)
    surface = 0.0
    if np.isfinite(ln_p_surface):
        surface = _surface_pressure_term(t, ln_p_surface, q, ln_phi, ln_e)
        forcing = forcing - surface
    big_e = np.exp(np.minimum(t - ln_phi + 5.0 * ln_e - q - w, _EXP_CAP))
    jac = np.zeros((3, 3, t.size))
    jac[0, 1] = 1.0
    # d(P/Pi)/dxi = -(P/Pi) (2e + 5 phi)/phi_max and d(P/Pi)/dq = -(P/Pi)
    jac[1, 0] = (2.0 * pe / m * z**2 - 3.0 * forcing * m * pe / (den * (2.0 * m + 3.0 * phi))
                 + surface * (2.0 * e + 5.0 * phi) / den)
    jac[1, 1] = 1.0 - 2.0 * (e - phi) / m * z
    jac[1, 2] = -e2tw * m / den
    jac[2, 0] = -big_e * (e + 5.0 * phi) / m - 3.0 * pe * z / m
    jac[2, 1] = -(2.0 * e + 5.0 * phi) / m
    jac[2, 2] = -big_e
    jac_q = np.zeros((3, 1, t.size))
    jac_q[1, 0] = surface * m / den
    jac_q[2, 0] = -big_e
    return jac, jac_q


def surface_expansion(phi0, s0, q, phi_max, l_star):
    r"""Regular (``p_c(1) = 0``) expansion at the surface, evaluated at the truncation s0.

    Near ``s = 1 - y = 0`` the regular solution is ``phi = c1 s + c3 s^3 + O(s^4)``,
    ``p_c = c1 s^2/2 + c3 s^4/4``, with (from (1b) at leading order in phi)

    .. math:: c_3 = \frac{1}{6}\left(\frac{c_1}{2\ell^{*2}}
                     - \frac{\phi_{max}^5}{4\alpha^*\ell^{*2}}\right).

    The relative size of the cubic term at s0 is about ``9 (s0/delta)^2`` with the layer
    thickness delta, so s0 is chosen far below delta; the neglected terms are
    O((s0/delta)^3) relative.

    Parameters
    ----------
    phi0 : float or ndarray -- phi at s0 (the solver's current value)
    s0 : float -- truncation distance from the surface [1]
    q : float -- ln alpha*

    Returns
    -------
    z0 : d xi / dt at s0 implied by the expansion
    p0 : p_c at s0 implied by the expansion (the mass above s0)
    c1 : surface slope -dphi/dy at y = 1
    c3 : cubic coefficient of the expansion
    """
    inv_a = np.exp(-q)
    # phi0 = c1 s0 + c3 s0^3 with c3 linear in c1: solve for c1 explicitly.
    c1 = (phi0 / s0 + phi_max**5 * inv_a * s0**2 / (24.0 * l_star**2)) / (
        1.0 + s0**2 / (12.0 * l_star**2))
    c3 = (c1 / (2.0 * l_star**2) - phi_max**5 * inv_a / (4.0 * l_star**2)) / 6.0
    s_dphi_over_phi = (c1 * s0 + 3.0 * c3 * s0**3) / phi0
    z0 = s_dphi_over_phi * phi_max / (phi_max - phi0)   # dxi/dt = (s phi_s / phi) phi_max / e
    p0 = c1 * s0**2 / 2.0 + c3 * s0**4 / 4.0
    return z0, p0, c1, c3
