r"""fixed_alpha mode: alpha* given, the paper's three conditions.

With ``phi'(0) = 0``, ``phi(1) = 0`` and ``int phi dy = phi_bar`` at given (l*, alpha*), the
solution carries a surface pressure ``P = p_c(1)`` (MODEL.md "BVP notes"):

* ``alpha* < alpha*_c(l*)``: no solution (``P < 0`` would be needed, and then phi never
  reaches 0): status BVP_BELOW_THRESHOLD, with alpha*_c from a regular solve in the message;
* ``alpha* = alpha*_c`` (within 10 tol): the regular solution, ``P = 0``;
* ``alpha* > alpha*_c``: ``P > 0`` and an infinite surface slope.  Near the surface
  ``p_c ~ P`` and (1b) reduces to ``phi phi'' = -K`` with
  ``K = p_c e^6 / (alpha* l*^2 (2 phi_max + 3 phi)) - phi^2 e / (l*^2 (2 phi_max + 3 phi))``
  (``~ P phi_max^5 / (2 alpha* l*^2)``).  Its first integral ``phi'^2/2 + K ln phi = E``
  with ``phi(1) = 0`` gives, exactly for constant K,

  .. math:: s_0 = \phi_0 \sqrt{\pi / (2K)}\ \mathrm{erfcx}\!\left(\phi_s(s_0)/\sqrt{2K}\right)

  (``phi ~ s sqrt(2K ln(1/s))`` as ``s -> 0``; for ``K -> 0`` it is the linear
  ``s0 = phi0/phi_s``).  This is the surface condition at the truncation s0, with
  ``p_c(s0) = P + phi0 s0/2``; the unknown parameter is ``r = ln P``.

Status of the above-threshold solve (measured, docs/bvp.md): it converges, and passes the
validation, only in part of the cases tried (for example theta 30 deg, l* 0.01, alpha* =
2 alpha*_c: P = 0.1086); elsewhere solve_bvp exhausts its mesh or meets a singular
Jacobian and the result is BVP_NOT_CONVERGED with solve_bvp's message: an honest status,
never an unvalidated number.  A robust above-threshold solve is open work.
"""

import time
import warnings

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import erfcx

from granflow_cli.model.status import MESSAGES, Status

from .equations import ln_pi_closure, log_sigmoid, phi_from_xi, rhs, rhs_jacobian
from .guess import _explicit_deficit, explicit_xi
from .regular import initial_mesh
from .solution import DensePhi, PhiSolution
from .validate import check_solution, half_value_depth, l2_relative_error

#: alpha* within this multiple of tol of alpha*_c is the threshold (regular) solution.
THRESHOLD_BAND = 10.0
#: Node cap above threshold: where it does not converge, it fails in ~1 s, not 10 s.
MAX_NODES = 10000


def _bracket(e, phi_max):
    """f(e) = phi_max/e^5 - 3/(4e^4) - 1/(4 phi_max^4) (the explicit l* = 0 solution)."""
    return phi_max / e**5 - 0.75 / e**4 - 0.25 / phi_max**4


_GL64 = np.polynomial.legendre.leggauss(64)


def _deficit_with_surface(e_s, alpha, phi_max):
    r"""Mass deficit ``int_0^1 e dy`` of the l* = 0 profile with surface pressure Pi(phi_s).

    ``s(e) = alpha* [f(e) - f(e_s)]``, base value e_b from ``alpha* [f(e_b) - f(e_s)] = 1``;
    ``int_0^1 e ds = e_b + int_{e_b}^{e_s} s(e) de``, the last integral by 64-point
    Gauss-Legendre in ln e (the closed form cancels catastrophically for small e_s).
    """
    target = 1.0 / alpha + _bracket(e_s, phi_max)
    e_b = np.exp(brentq(lambda u: np.log(_bracket(np.exp(u), phi_max)) - np.log(target),
                        np.log(1e-15), np.log(e_s), xtol=1e-13))
    a, b = np.log(e_b), np.log(e_s)
    u = 0.5 * (a + b) + 0.5 * (b - a) * _GL64[0]
    e = np.exp(u)
    s = np.clip(alpha * (_bracket(e, phi_max) - _bracket(e_s, phi_max)), 0.0, 1.0)
    return float(e_b + 0.5 * (b - a) * np.sum(_GL64[1] * s * e))


def _guess_surface_pressure(alpha, alpha_c, phi_max, phi_bar):
    """e_s, P of the l* = 0 profile with a surface pressure carrying the mass at alpha*.

    The surface layer's share of the deficit is taken from the threshold solution
    (``alpha*_c``, ``P = 0``), so that the guess gives ``P -> 0`` as ``alpha* -> alpha*_c``.
    """
    e_b_c = brentq(lambda e: _bracket(e, phi_max) - 1.0 / alpha_c, 1e-15, phi_max)
    layer_share = (phi_max - phi_bar) - _explicit_deficit(e_b_c, phi_max)[1]
    target = (phi_max - phi_bar) - max(layer_share, 0.0)
    lo, hi = 1e-3 * (phi_max - phi_bar), phi_max * (1.0 - 1e-12)
    if _deficit_with_surface(hi, alpha, phi_max) <= target:
        e_s = hi
    else:
        e_s = brentq(lambda e: _deficit_with_surface(e, alpha, phi_max) - target, lo, hi,
                     xtol=1e-14)
    p_surf = alpha * (phi_max - e_s) ** 2 / e_s**5
    return e_s, p_surf


def _guess(t, alpha, phi_max, l_star, e_s, p_surf, delta):
    """States [xi, z, w] and the layer width used: l* = 0 profile with P, times a layer."""
    s = np.exp(t)
    shift = alpha * _bracket(e_s, phi_max)
    xi0 = explicit_xi(s + shift, alpha, phi_max)
    ln_phi = np.log(phi_max) + log_sigmoid(xi0) + np.log(-np.expm1(-s / delta))
    phi = np.exp(ln_phi)
    xi = ln_phi - np.log(phi_max - phi)
    z = np.gradient(xi, t)
    integrand = phi * s
    weight = np.concatenate(([0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1])
                                              * np.diff(t))))
    p = p_surf + phi[0] * s[0] / 2.0 + weight
    w = np.log(p) - ln_pi_closure(ln_phi, np.log(phi_max - phi), np.log(alpha))
    return np.vstack((xi, z, w))


def _k_local(p, phi, e, alpha, phi_max, l_star):
    """K of phi phi'' = -K at the truncation, from (1b) with the local values."""
    den = l_star**2 * (2.0 * phi_max + 3.0 * phi)
    return (p * e**6 / alpha - phi**2 * e) / den


def solve_fixed_alpha(phi_max, phi_bar, l_star, y, alpha_star, tol, start):
    """fixed_alpha mode (inputs validated).  See the module docstring."""
    from .api import _empty, _solve_regular_mode
    reg = _solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start)
    base = dict(mode="fixed_alpha", method="logit", tol=tol, alpha_star=alpha_star)
    if reg.status != Status.VALID:
        return _empty(y, reg.status, "fixed_alpha: the threshold alpha*_c(l*) could not be "
                      f"computed (regular solve: {reg.message})", start, **base)
    alpha_c = reg.alpha_star
    base["alpha_star_threshold"] = alpha_c
    if alpha_star < alpha_c * (1.0 - THRESHOLD_BAND * tol):
        return _empty(y, Status.BVP_BELOW_THRESHOLD,
                      f"{MESSAGES[Status.BVP_BELOW_THRESHOLD]}: alpha* = {alpha_star:.6g} < "
                      f"alpha*_c(l*={l_star:g}) = {alpha_c:.6g}", start, **base)
    if alpha_star <= alpha_c * (1.0 + THRESHOLD_BAND * tol):
        fields = {k: getattr(reg, k) for k in reg.__dataclass_fields__}
        fields.update(base, wall_time=time.perf_counter() - start,
                      message=f"valid: alpha* is the threshold alpha*_c = {alpha_c:.6g} "
                              "within 10 tol: the regular solution, p_c(1) = 0")
        return PhiSolution(**fields)
    return _solve_above_threshold(phi_max, phi_bar, l_star, y, alpha_star, alpha_c,
                                  reg.surface_layer, tol, start, base)


def _solve_above_threshold(phi_max, phi_bar, l_star, y, alpha, alpha_c, layer_c, tol,
                           start, base):
    from .api import _empty
    q = np.log(alpha)
    try:
        e_s, p_guess = _guess_surface_pressure(alpha, alpha_c, phi_max, phi_bar)
    except ValueError:
        # the guess's root brackets fail for large P (l* = 0 profile nearly uniform):
        # uniform e = phi_max - phi_bar, P = Pi(phi_bar)
        e_s = phi_max - phi_bar
        p_guess = alpha * phi_bar**2 / e_s**5
    k_guess = p_guess * phi_max**5 / (2.0 * alpha * l_star**2)
    # singular layer: phi falls from ~phi_max over ~phi_max / sqrt(2K); never wider than
    # the threshold solution's layer
    delta = 1.0 / (1.0 / layer_c + np.sqrt(2.0 * k_guess) / phi_max)
    s0 = min(1e-9, 1e-4 * delta)
    t = initial_mesh(s0, l_star)
    y0 = _guess(t, alpha, phi_max, l_star, e_s, p_guess, delta)
    ln_phi_bar_plus = phi_bar

    def fun(t, Y, p):
        return rhs(t, Y, q, phi_max, l_star)

    def fun_jac(t, Y, p):
        jac, _ = rhs_jacobian(t, Y, q, phi_max, l_star)
        return jac, np.zeros((3, 1, t.size))

    def bc(ya, yb, p):
        big_p = np.exp(p[0])
        phi0, e0, ln_phi0, ln_e0 = phi_from_xi(ya[0], phi_max)
        p0 = big_p + phi0 * s0 / 2.0
        k = max(_k_local(p0, phi0, e0, alpha, phi_max, l_star), 1e-300)
        slope = phi0 / s0 * ya[1] * e0 / phi_max         # d phi/ds at s0
        x = slope / np.sqrt(2.0 * k)
        _, _, ln_phib, ln_eb = phi_from_xi(yb[0], phi_max)
        return np.array([
            np.log(s0) - ln_phi0 - 0.5 * np.log(np.pi / (2.0 * k)) - np.log(erfcx(x)),
            ya[2] - (np.log(p0) - ln_pi_closure(ln_phi0, ln_e0, q)),
            yb[1],
            yb[2] - (np.log(ln_phi_bar_plus + big_p) - ln_pi_closure(ln_phib, ln_eb, q)),
        ])

    with warnings.catch_warnings(record=True) as recorded:
        warnings.simplefilter("always")
        with np.errstate(all="ignore"):
            res = solve_bvp(fun, bc, t, y0, p=[np.log(p_guess)], fun_jac=fun_jac, tol=tol,
                            max_nodes=MAX_NODES)
            big_p = float(np.exp(res.p[0]))
    phi0 = float(phi_from_xi(res.y[0, 0], phi_max)[0])
    dense = DensePhi(res.sol, res.x, phi_max, alpha, l_star, s0, phi0 / s0, 0.0,
                     p_surface=big_p)
    with np.errstate(all="ignore"):
        phi_last = dense(y)
    max_res = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.nan
    common = dict(base, n_nodes=int(res.x.size), max_residual=max_res,
                  warnings=tuple(str(w.message) for w in recorded), niter=int(res.niter),
                  s_truncation=s0, phi_last_iterate=phi_last)
    if res.status != 0:
        return _empty(y, Status.BVP_NOT_CONVERGED,
                      f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: fixed_alpha above threshold "
                      f"(alpha*_c = {alpha_c:.6g}): solve_bvp status {res.status}: "
                      f"{res.message}", start, **common)
    with np.errstate(all="ignore"):
        mass_error, reasons = check_solution(dense, phi_max, phi_bar, tol, res.rms_residuals)
    if reasons:
        return _empty(y, Status.BVP_INVALID, f"{MESSAGES[Status.BVP_INVALID]}: "
                      + "; ".join(reasons), start, mass_error=mass_error, **common)
    return PhiSolution(phi=phi_last, p_c_surface=big_p, surface_layer=half_value_depth(dense),
                       surface_slope=np.inf, l2_error=l2_relative_error(dense, phi_max, phi_bar),
                       status=int(Status.VALID),
                       message=f"valid: p_c(1) = {big_p:.6g} > 0 (alpha* above alpha*_c = "
                               f"{alpha_c:.6g}); {res.message}",
                       wall_time=time.perf_counter() - start, mass_error=mass_error,
                       dense=dense, **common)
