"""Checks and integral diagnostics of a phi solve (status 0 is not proof: docs/bvp.md section 4).

Every returned solution is checked for: ``0 < phi < phi_max`` below the surface, monotone
decrease (``d phi/dy <= 0``), the mass ``int_0^1 phi dy = phi_bar`` by an independent
quadrature of the continuous solution, and the collocation residual.  A failed check
turns the status into ``BVP_INVALID`` with the reason in the message.
"""

import numpy as np

from granflow_cli.model.closures import matching_point

from . import kernels

#: Gauss-Legendre rule per mesh interval (the states are C1 piecewise cubics in t; the
#: integrands are smooth on each interval, so 6 points give ~1e-13 relative).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)

#: Mass check: |int phi - phi_bar| must be within this multiple of tol (plus rounding).
#: Measured errors are below 1e-3 tol (the condition p_c(0) = phi_bar is exact at the
#: nodes); 10 tol leaves room without hiding a wrong branch (those miss by >1e-3).
MASS_TOL_FACTOR = 10.0
#: Monotonicity: the largest increase of phi allowed between sample points, in units of
#: tol (phi is flat to ~1e-12 at the base, where the derivative starts at 0).
MONOTONE_TOL_FACTOR = 1.0


def gauss_points_t(t_nodes, breaks=()):
    """Quadrature points and weights (in t) over the mesh, with extra break points.

    Returns
    -------
    t, w : ndarray -- points and weights of the composite rule on [t_nodes[0], t_nodes[-1]]
    """
    edges = np.unique(np.concatenate((t_nodes, [b for b in breaks
                                                 if t_nodes[0] < b < t_nodes[-1]])))
    a, b = edges[:-1, None], edges[1:, None]
    half = 0.5 * (b - a)
    t = (a + half * (1.0 + _GL_X)).ravel()
    w = (half * _GL_W).ravel()
    return t, w


def _quadrature(dense, length=0.0, slope=0.0):
    return kernels.phi_quadrature(dense.c, dense.knots, dense.phi_max, _GL_X, _GL_W, float(length),
                                  float(slope))


def _tail_mass(dense):
    """The mass above the truncation s0, from the surface expansion."""
    s0 = dense.s0
    return dense.c1 * s0**2 / 2.0 + dense.c3 * s0**4 / 4.0


def mass_integral(dense):
    r"""``int_0^1 phi dy`` of the continuous solution: Gauss-Legendre in t (``dy = -e^t dt``)
    on every mesh interval, plus the part above the truncation s0 from the surface expansion."""
    return float(_quadrature(dense)[0] + _tail_mass(dense))


def one_pass(dense, phi_max, phi_bar):
    """The quadrature pass :func:`check_solution` and :func:`l2_relative_error` share
    (the mass and the checks do not depend on the L2 part): give it to both as
    ``quadrature``, one pass of the kernel instead of two."""
    y_m = matching_point(phi_max, phi_bar)
    if not 0.0 < y_m < 1.0:
        return _quadrature(dense)
    return _quadrature(dense, 1.0 - y_m, _asymptotic_slope(phi_max, phi_bar))


def _asymptotic_slope(phi_max, phi_bar):
    return phi_max**2 / (2.0 * (phi_max - phi_bar))  # (7c): phi = slope (1 - y)


def l2_relative_error(dense, phi_max, phi_bar, quadrature=None):
    r"""Relative L2 distance of the numerical phi to the asymptotic profile (7), on [0, 1].

    .. math:: E_2 = \frac{\left(\int_0^1 (\phi_{num} - \phi_{asym})^2\,dy\right)^{1/2}}
                       {\left(\int_0^1 \phi_{asym}^2\,dy\right)^{1/2}},
              \qquad \int_0^1 \phi_{asym}^2 dy = \phi_{max}^2 (y_m + L/3),\ L = 1 - y_m

    The numerator is integrated from the continuous solution (composite Gauss-Legendre in
    t on the solver's own mesh, split at the kink y_m of (7)), not from a sweep grid: the
    surface layer is thinner than any sweep grid spacing.  NaN when (7) does not exist
    (``y_m`` outside (0, 1)).
    """
    y_m = matching_point(phi_max, phi_bar)
    if not 0.0 < y_m < 1.0:
        return np.nan
    length = 1.0 - y_m
    slope = _asymptotic_slope(phi_max, phi_bar)
    num = (quadrature if quadrature is not None else _quadrature(dense, length, slope))[1]
    num += (dense.c1 - slope) ** 2 * dense.s0**3 / 3.0  # linear tail above the truncation
    den = phi_max**2 * (y_m + length / 3.0)
    return float(np.sqrt(num / den))


def half_value_depth(dense):
    """Surface-layer thickness: 1 - y at which phi = phi_max / 2 (xi = 0), or NaN."""
    t_half = kernels.half_value_t(dense.c, dense.knots)
    return float(np.exp(t_half))


def check_solution(dense, phi_max, phi_bar, tol, rms_residuals, quadrature=None):
    """Validate a converged solve; return (mass_error, list of failure reasons).

    ``rms_residuals``: the residuals to hold to tol (solve_bvp's), or None where the
    solver has held its own error bound to tol (the fast solver).  phi is checked at the
    mesh nodes and 6 Gauss points per interval.  ``quadrature``: :func:`one_pass`'s, if
    already made."""
    reasons = []
    mass, _, lo, hi, fall, finite = quadrature if quadrature is not None else _quadrature(dense)
    if not finite:
        reasons.append("phi is not finite")
    elif not (lo > 0.0 and hi < phi_max):
        reasons.append(f"phi leaves (0, phi_max={phi_max:.6g}): range [{lo:.6g}, {hi:.6g}]")
    # phi increases in t (decreases in y); allow tol-level wiggles of the interpolant.
    if fall > MONOTONE_TOL_FACTOR * tol + 1e-14:
        reasons.append(f"phi not monotone in y: increases by {fall:.3g} towards the surface "
                       f"(allowed {MONOTONE_TOL_FACTOR * tol:.1g})")
    mass += _tail_mass(dense)
    mass_error = mass - phi_bar
    if not abs(mass_error) <= MASS_TOL_FACTOR * tol + 1e-13:
        reasons.append(f"mass int phi dy = {mass:.10g}, expected phi_bar = {phi_bar:.10g} "
                       f"(error {mass_error:.3g}, allowed {MASS_TOL_FACTOR * tol:.1g})")
    if rms_residuals is not None:
        max_res = float(np.max(rms_residuals))
        if not max_res <= tol:
            reasons.append(f"max rms residual {max_res:.3g} > tol {tol:.1g}")
    return mass_error, reasons
