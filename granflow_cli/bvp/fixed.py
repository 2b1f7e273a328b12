r"""fixed_alpha mode: alpha* given, the paper's three conditions.

With ``phi'(0) = 0``, ``phi(1) = 0`` and ``int phi dy = phi_bar`` at given (l*, alpha*), the
solution carries a surface pressure ``P = p_c(1)`` (docs/bvp.md section 2):

* ``alpha* < alpha*_c(l*)``: no solution (``P < 0`` would be needed, and then phi never
  reaches 0): status BVP_BELOW_THRESHOLD, with alpha*_c from a regular solve in the message;
* ``alpha* = alpha*_c`` (within 10 tol): the regular solution, ``P = 0``;
* ``alpha* > alpha*_c``: ``P > 0`` and an infinite surface slope.

**The surface condition.**  Near the surface ``p_c ~ P`` and (1b) reduces to
``phi phi'' = -K`` with
``K = p_c e^6 / (alpha* l*^2 (2 phi_max + 3 phi)) - phi^2 e / (l*^2 (2 phi_max + 3 phi))``
(``~ P phi_max^5 / (2 alpha* l*^2)``).  Its first integral ``phi'^2/2 + K ln phi = E``
with ``phi(1) = 0`` gives, exactly for constant K,

.. math:: s_0 = \phi_0 \sqrt{\pi / (2K)}\ \mathrm{erfcx}\!\left(\phi_s(s_0)/\sqrt{2K}\right)

(``phi ~ s sqrt(2K ln(1/s))`` as ``s -> 0``; for ``K -> 0`` it is the linear
``s0 = phi0/phi_s`` of the regular problem).  It is imposed at the truncation s0, with the
mass above s0 ``M(s0) = phi0 s0/2``; s0 is kept far below both the threshold solution's
layer and the singular layer ``phi_max / sqrt(2K)``.

**The solve: a root-find along the family of surface pressures.**  Posed directly, with
``ln P`` as the unknown at the given alpha*, the problem is badly conditioned near the
threshold (alpha*/alpha*_c - 1 = 1e-4 needs P = 1e-8, so d ln P / d ln alpha* ~ 1e4) and
solve_bvp converged from a cold start in 77 of 135 cases (docs/bvp.md).  The transposed
problem is well conditioned: given P, solve for alpha* as the eigen-parameter, exactly as
in regular mode (which is its member P = 0), with the base condition ``M(0) = phi_bar``.
Along that family ``h(P) = ln(alpha*(P)/alpha*_c - 1)`` is increasing and close to linear
in ``ln P`` (slope 0.7-0.9 over P in 1e-8..1e3), so the given alpha* is reached by a
safeguarded secant iteration on ``ln P`` (bracketing once the target is bracketed, steps
capped at a factor 30 in P).  Each family solve starts from the converged family member
nearest in ``ln P`` (the first from the regular solution), on a fresh initial mesh: a
step of the iteration, not a continuation schedule fixed in advance.  It stops when
``|ln alpha*(P) - ln alpha*| <= tol``: the returned profile solves the problem at an
alpha* within tol of the given one, the accuracy of the solve itself.  ``P`` inherits the
conditioning of the problem: its relative accuracy is about
``p_c_surface_condition * tol``, with the condition number ``d ln P / d ln alpha*`` from
the last secant slope.
"""

import time
import warnings

import numpy as np
from scipy.special import erfcx

from granflow_cli.model.status import MESSAGES, Status

from . import collocation, kernels
from .equations import ln_pi_closure, phi_from_xi, rhs, rhs_jacobian
from .regular import (S0_LAYER_FRACTION, S0_MAX, initial_mesh, max_nodes, residual_limit,
                      solve_regular_mode, solver_fields)
from .solution import DensePhi, PhiSolution, empty_solution
from .validate import check_solution, half_value_depth, l2_relative_error

#: alpha* within this multiple of tol of alpha*_c is the threshold (regular) solution.
THRESHOLD_BAND = 10.0
#: First surface pressure tried: cold starts from the regular solution converged up to
#: P ~ 1e-3 in every case measured, beyond it not always.
FIRST_PRESSURE = 1e-4
#: Largest step of one iteration in ln P (a factor 30 in P).
MAX_LOG_STEP = np.log(30.0)
#: Slope d h / d ln P assumed until two family members give a secant.
DEFAULT_SLOPE = 0.75
#: Family solves allowed per fixed_alpha solve (measured: 4-15).
MAX_SOLVES = 30
#: Loosest tolerance the search runs at before a finer tol is asked for.
SEARCH_TOL = 1e-6


def surface_truncation(p_surface, alpha_star, phi_max, l_star, layer):
    """s0 of a family solve: far below the regular layer and the singular layer width.

    The singular layer ``phi phi'' = -K`` lifts phi to O(phi_max) within about
    ``phi_max / sqrt(2K)`` of the surface; the local solution behind the surface condition
    assumes constant K, so s0 is a small fraction of that width.
    """
    k = p_surface * phi_max**5 / (2.0 * alpha_star * l_star**2)
    width = min(layer, phi_max / np.sqrt(2.0 * k))
    return min(S0_MAX, S0_LAYER_FRACTION * width)


def _k_local(p, phi, e, alpha, phi_max, l_star):
    """K of phi phi'' = -K at the truncation, from (1b) with the local values."""
    den = l_star**2 * (2.0 * phi_max + 3.0 * phi)
    return (p * e**6 / alpha - phi**2 * e) / den


def solve_given_pressure(phi_max, phi_bar, l_star, p_surface, guess, q_guess, layer, tol,
                         solver="fast"):
    """One member of the family: ``p_c(1) = P`` given, ``q = ln alpha*`` solved for.

    Parameters
    ----------
    p_surface : float -- P = p_c(1) > 0 [1]
    guess : callable -- states [xi, z, w] as a function of t (a converged member's ``sol``)
    q_guess : float -- first guess of ln alpha*
    layer : float -- surface-layer thickness of the threshold solution (bounds s0)

    Returns
    -------
    res : scipy BVP result (``.p[0] = ln alpha*``), s0 : float, recorded : list of str
    """
    ln_p = np.log(p_surface)
    s0 = surface_truncation(p_surface, np.exp(q_guess), phi_max, l_star, layer)
    if solver == "fast":
        t = collocation.initial_nodes(s0, layer, l_star, collocation.node_count(tol))
        with np.errstate(all="ignore"):
            res = collocation.solve(t, guess, q_guess, bc_kind=kernels.BC_PRESSURE, s0=s0,
                                    phi_max=phi_max, phi_bar=phi_bar, l_star=l_star,
                                    tol=tol, ln_p=ln_p)
        return res, s0, []
    t = initial_mesh(s0, l_star)
    ln_phi_bar = np.log(phi_bar)

    def fun(t, Y, p):
        return rhs(t, Y, p[0], phi_max, l_star, ln_p)

    def fun_jac(t, Y, p):
        return rhs_jacobian(t, Y, p[0], phi_max, l_star, ln_p)

    def bc(ya, yb, p):
        q = p[0]
        # ya: surface end (t0 = ln s0); yb: base (t = 0).
        phi0, e0, ln_phi0, ln_e0 = phi_from_xi(ya[0], phi_max)
        mass0 = phi0 * s0 / 2.0
        k = max(_k_local(p_surface + mass0, phi0, e0, np.exp(q), phi_max, l_star), 1e-300)
        slope = phi0 / s0 * ya[1] * e0 / phi_max         # d phi/ds at s0
        _, _, ln_phib, ln_eb = phi_from_xi(yb[0], phi_max)
        return np.array([
            np.log(s0) - ln_phi0 - 0.5 * np.log(np.pi / (2.0 * k))
            - np.log(erfcx(slope / np.sqrt(2.0 * k))),               # phi(1) = 0, p_c(1) = P
            ya[2] - (np.log(mass0) - ln_pi_closure(ln_phi0, ln_e0, q)),  # mass above s0
            yb[1],                                                   # phi'(0) = 0
            yb[2] - (ln_phi_bar - ln_pi_closure(ln_phib, ln_eb, q)),     # mass = phi_bar
        ])

    from scipy.integrate import solve_bvp   # the scipy solver's only (start-up time)

    with warnings.catch_warnings(record=True) as recorded:
        warnings.simplefilter("always")
        with np.errstate(all="ignore"):
            res = solve_bvp(fun, bc, t, guess(t), p=[q_guess], fun_jac=fun_jac, tol=tol,
                            max_nodes=max_nodes(tol))
    return res, s0, [str(w.message) for w in recorded]


class _Member:
    """A converged family member: ln P, h = ln(alpha*/alpha*_c - 1), the solve."""

    def __init__(self, ln_p, q, q_c, res, s0, recorded, tol):
        self.ln_p = ln_p
        self.tol = tol
        self.q = q
        excess = np.expm1(q - q_c)
        self.h = np.log(excess) if excess > 0.0 else -np.inf
        self.res = res
        self.s0 = s0
        self.recorded = recorded


def _next_log_pressure(members, target, default_slope=DEFAULT_SLOPE):
    """Safeguarded secant step on h(ln P) = target; returns (ln P, nearest member)."""
    finite = sorted((m for m in members if np.isfinite(m.h)), key=lambda m: abs(m.h - target))
    if not finite:
        # every member so far is at alpha*_c within rounding: P is still far too small
        ref = max(members, key=lambda m: m.ln_p)
        return ref.ln_p + MAX_LOG_STEP, ref
    ref = finite[0]
    slope = _secant_slope(finite[:2]) or default_slope
    ln_p = ref.ln_p + np.clip((target - ref.h) / slope, -MAX_LOG_STEP, MAX_LOG_STEP)
    below = [m.ln_p for m in finite if m.h < target]
    above = [m.ln_p for m in finite if m.h > target]
    if below and above and not max(below) < ln_p < min(above):
        ln_p = 0.5 * (max(below) + min(above))     # keep inside the bracket
    return ln_p, ref


def _secant_slope(pair):
    """dh / d ln P between two members, or None (fewer than two, or not increasing)."""
    if len(pair) < 2 or pair[0].ln_p == pair[1].ln_p:
        return None
    secant = (pair[1].h - pair[0].h) / (pair[1].ln_p - pair[0].ln_p)
    # h is increasing; a flat or negative secant is rounding noise
    return secant if secant > 0.05 else None


class _FamilySearch:
    """The secant iteration on ln P for one fixed_alpha solve, with its bookkeeping."""

    def __init__(self, phi_max, phi_bar, l_star, reg, q_target, solver):
        self.args = (phi_max, phi_bar, l_star)
        self.solver = solver
        self.reg = reg
        self.q_target = q_target
        self.q_c = np.log(reg.alpha_star)
        self.target = np.log(np.expm1(q_target - self.q_c))
        self.failures, self.n_solves, self.niter = [], 0, 0
        self.members = []           # every converged member, of every run

    def run(self, tol, ln_p, ref=None, slope=DEFAULT_SLOPE):
        """Family solves at ``tol`` from ``ln P``; (member within tol or None, members)."""
        members = []
        while self.n_solves < MAX_SOLVES:
            guess, q_guess = ((self.reg.dense.sol, self.q_c) if ref is None
                              else (ref.res.sol, ref.q))
            res, s0, recorded = solve_given_pressure(*self.args, np.exp(ln_p), guess, q_guess,
                                                     self.reg.surface_layer, tol, self.solver)
            self.n_solves += 1
            self.niter += int(res.niter)
            if res.status != 0:
                self.failures.append(f"P = {np.exp(ln_p):.4g}: {self.solver} status "
                                     f"{res.status} ({res.message})")
                # step back towards the nearest converged member (or to smaller P at first)
                if ref is not None and abs(ln_p - ref.ln_p) <= 1e-12 * max(1.0, abs(ln_p)):
                    break       # failed at the member's own P: no smaller step exists
                ln_p = ln_p - np.log(10.0) if ref is None else 0.5 * (ln_p + ref.ln_p)
                continue
            member = _Member(ln_p, float(res.p[0]), self.q_c, res, s0, recorded, tol)
            members.append(member)
            self.members.append(member)
            if abs(member.q - self.q_target) <= tol:
                return member, members
            new_ln_p, ref = _next_log_pressure(members, self.target, slope)
            if abs(new_ln_p - ln_p) <= 1e-14 * max(1.0, abs(ln_p)):
                break           # no further progress possible in float64
            ln_p = new_ln_p
        return None, members


def _condition_number(found, members):
    """d ln P / d ln alpha* at ``found``, by a secant to another member.

    The partner is the nearest member at least 1e-3 away in ln P (closer pairs, from the
    last secant steps, differ in alpha* by rounding only), else the nearest one.
    """
    others = [m for m in members if m is not found and m.q != found.q]
    if not others:
        return np.nan
    far = [m for m in others if abs(m.ln_p - found.ln_p) >= 1e-3] or others
    other = min(far, key=lambda m: abs(m.ln_p - found.ln_p))
    return float((found.ln_p - other.ln_p) / (found.q - other.q))


def solve_fixed_alpha(phi_max, phi_bar, l_star, y, alpha_star, tol, start, solver="fast"):
    """fixed_alpha mode (inputs validated).  See the module docstring."""
    reg = solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start, solver)
    base = dict(mode="fixed_alpha", method="logit", tol=tol, alpha_star=alpha_star,
                solver=solver)
    if reg.status != Status.VALID:
        return empty_solution(y, reg.status, "fixed_alpha: the threshold alpha*_c(l*) could not be "
                              f"computed (regular solve: {reg.message})", start, **base)
    alpha_c = reg.alpha_star
    base["alpha_star_threshold"] = alpha_c
    if alpha_star < alpha_c * (1.0 - THRESHOLD_BAND * tol):
        return empty_solution(y, Status.BVP_BELOW_THRESHOLD,
                              f"{MESSAGES[Status.BVP_BELOW_THRESHOLD]}: alpha* = "
                              f"{alpha_star:.6g} < alpha*_c(l*={l_star:g}) = {alpha_c:.6g}",
                              start, **base)
    if alpha_star <= alpha_c * (1.0 + THRESHOLD_BAND * tol):
        fields = {k: getattr(reg, k) for k in reg.__dataclass_fields__}
        fields.update(base, wall_time=time.perf_counter() - start,
                      message=f"valid: alpha* is the threshold alpha*_c = {alpha_c:.6g} "
                              "within 10 tol: the regular solution, p_c(1) = 0")
        return PhiSolution(**fields)
    return _solve_above_threshold(phi_max, phi_bar, l_star, y, alpha_star, reg, tol, start,
                                  base, solver)


def _solve_above_threshold(phi_max, phi_bar, l_star, y, alpha, reg, tol, start, base,
                           solver):
    q_target = np.log(alpha)
    search = _FamilySearch(phi_max, phi_bar, l_star, reg, q_target, solver)
    # Search at SEARCH_TOL at most: below it the family solves cost 5-10x more, and the
    # last coarse member and its secant slope start the fine iteration close to the root.
    coarse_tol = max(tol, SEARCH_TOL)
    found, members = search.run(coarse_tol, np.log(FIRST_PRESSURE))
    if found is not None and tol < coarse_tol:
        slope = _secant_slope(sorted(members, key=lambda m: abs(m.ln_p - found.ln_p))[:2])
        found, members = search.run(tol, found.ln_p, found, slope or DEFAULT_SLOPE)
    summary = (f"{search.n_solves} family solves ({len(search.failures)} failed"
               + (f": {'; '.join(search.failures[-3:])}" if search.failures else "") + ")")
    if found is None:
        best = min(search.members, key=lambda m: abs(m.q - q_target), default=None)
        detail = ("no family member converged" if best is None else
                  f"closest converged member: P = {np.exp(best.ln_p):.6g} at tol "
                  f"{best.tol:g} gives |ln alpha* mismatch| = {abs(best.q - q_target):.3g}")
        return empty_solution(y, Status.BVP_NOT_CONVERGED,
                              f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: fixed_alpha above threshold "
                              f"(alpha*_c = {reg.alpha_star:.6g}): {detail}; {summary}", start,
                              niter=search.niter, **base)
    res, s0, big_p = found.res, found.s0, float(np.exp(found.ln_p))
    phi0 = float(phi_from_xi(res.y[0, 0], phi_max)[0])
    dense = DensePhi(collocation.cubics(res), res.x, phi_max, np.exp(found.q), l_star, s0,
                     phi0 / s0, 0.0, p_surface=big_p)
    phi_last = dense(y)
    condition = _condition_number(found, search.members)
    common = dict(base, n_nodes=int(res.x.size), max_residual=float(np.max(res.rms_residuals)),
                  warnings=tuple(found.recorded), niter=search.niter, s_truncation=s0,
                  phi_last_iterate=phi_last, p_c_surface_condition=condition)
    common.update(solver_fields(res, solver))
    mass_error, reasons = check_solution(dense, phi_max, phi_bar, tol,
                                         residual_limit(res, solver))
    if reasons:
        return empty_solution(y, Status.BVP_INVALID, f"{MESSAGES[Status.BVP_INVALID]}: "
                              + "; ".join(reasons), start, mass_error=mass_error, **common)
    return PhiSolution(phi=phi_last, p_c_surface=big_p, surface_layer=half_value_depth(dense),
                       surface_slope=np.inf, l2_error=l2_relative_error(dense, phi_max, phi_bar),
                       status=int(Status.VALID),
                       message=f"valid: p_c(1) = {big_p:.6g} > 0 (alpha* above alpha*_c = "
                               f"{reg.alpha_star:.6g}; matched to |ln alpha* mismatch| = "
                               f"{abs(found.q - q_target):.2g} after {summary}; "
                               f"d ln P / d ln alpha* = {condition:.3g})",
                       wall_time=time.perf_counter() - start, mass_error=mass_error,
                       dense=dense, **common)
