"""The paper's claims, recomputed: every number in a row comes from a computation here
(the rows on the full model's velocity are in :mod:`.full_claims`).

Each ``claim_*`` function runs the model (closures, :func:`~granflow_cli.bvp.solve_phi`,
:func:`~granflow_cli.model.ratio.solve_c`, the velocity coefficients, the mpmath
reference) and returns :class:`Claim` rows: the paper's statement and value, granflow's
measured value, a verdict (``reproduced``, ``not reproduced`` or ``corrected``) and the
reason.  The criteria of the verdicts are constants of this module, stated in the rows.
Inputs (closure coefficients, inclinations, l*, ratios) are parameters, so a test can
perturb them and see the measured numbers move.
"""

import math

import mpmath as mp
import numpy as np
from scipy.optimize import brentq

from granflow_cli.bvp import solve_phi
from granflow_cli.model.ratio import solve_c
from granflow_cli.model.status import MESSAGES, Status
from granflow_cli.model.printed import printed_12a_mp, printed_12b_mp, u_second_derivative
from granflow_cli.model.velocity import u_normalized, u_profile
from granflow_cli.model.closures import no_solution_threshold as _threshold
from granflow_cli.plot.closures import PAPER_THETA_RANGE, PAPER_Y_M_BAND, fits
from granflow_cli.sweep.config import Closure

from .full_claims import full_velocity_claims
from .rows import CORRECTED, FIG7_THETA, NOT_REPRODUCED, REPRODUCED, Claim


#: The paper's L2 errors of (7) against its numerical phi (section 3), by theta [degree].
PAPER_L2 = {15.0: 0.04, 20.0: 0.02, 25.0: 0.02, 30.0: 0.02}
#: l* values tried for the L2 claim (the paper does not state its l*, nor alpha*).
L2_L_STARS = (1e-3, 1e-2, 1e-1, 1.0)
#: An L2 error "is" the paper's value when it rounds to it: within half a unit of the
#: paper's last digit (0.02 stands for 0.015-0.025).
L2_HALF_UNIT = 0.005

#: Figure 6's balance: the paper's eta, the y_m pair and the ratios checked.
PAPER_ETA_BALANCE = 7.3
BALANCE_Y_M = (0.90, 0.93)
BALANCE_RATIOS = (-0.1, -1.0, -10.0, -100.0)
#: "C independent of y_m": C(y_m = 0.90) and C(y_m = 0.93) closer than this, relative.
BALANCE_REL_DIFF = 0.01

#: Figure 7's case and the ratios of its profiles.
FIG7_Y_M, FIG7_ETA = 0.92, 7.3
FIG7_RATIOS = (-0.1, -1.0, -10.0, -100.0)
#: A profile is "S-shaped" when u/u(1) departs from its least concave majorant by more
#: than this (visible in print), "concave" when by less than CONCAVE_GAP (below a line
#: width at figure size).
S_SHAPED_GAP = 1e-2
CONCAVE_GAP = 1e-3


# ---------------------------------------------------------------------------------------
# (1) L2 errors of section 3
# ---------------------------------------------------------------------------------------
def claim_l2_errors(paper=PAPER_L2, l_stars=L2_L_STARS, closure=Closure(), tol=1e-6):
    """One row per inclination: the L2 relative error of (7) against ``solve_phi``.

    The numerical phi is the regular-mode solve (alpha* solved for, p_c(1) = 0), the
    well-posed form of the paper's problem (docs/bvp.md); its ``l2_error`` is the
    integral norm of ``phi_bvp - phi_(7)`` over ``phi_(7)`` on [0, 1].  Reproduced if
    some l* gives a value within :data:`L2_HALF_UNIT` of the paper's.
    """
    rows = []
    for theta, paper_value in paper.items():
        pm, pb, y_m = (float(v) for v in fits(theta, closure))
        errors, statuses, solutions = {}, {}, {}
        for l_star in l_stars:
            sol = solve_phi(pm, pb, l_star, y=np.linspace(0.0, 1.0, 3), tol=tol)
            statuses[l_star] = Status(sol.status)
            errors[l_star] = float(sol.l2_error) if sol.status == Status.VALID else math.nan
            solutions[l_star] = sol
        finite = {k: v for k, v in errors.items() if np.isfinite(v)}
        claim = f"L2 error of (7) vs numerical phi at {theta:g} deg"
        values = {"theta": theta, "phi_max": pm, "phi_bar": pb, "y_m": y_m,
                  **{f"l2_l*={k:g}": v for k, v in errors.items()}}
        if not finite:
            words = sorted({MESSAGES[s] for s in statuses.values()})
            rows.append(Claim(claim, f"{paper_value:g}", "no solution", NOT_REPRODUCED,
                              f"{'; '.join(words)}: with the fits, phi_bar = {pb:.4f} "
                              f"{'>=' if pb >= pm else '<'} phi_max = {pm:.4f}, y_m = "
                              f"{y_m:.4f} (no compressible solution below "
                              f"{no_solution_threshold(closure):.3f} deg)", values))
            continue
        lo, hi = min(finite.values()), max(finite.values())
        best = min(finite.values(), key=lambda v: abs(v - paper_value))
        ok = abs(best - paper_value) <= L2_HALF_UNIT
        shown = ", ".join(f"{v:.3f}" for v in finite.values())
        measured = f"{lo:.3f}-{hi:.3f} (l* = {', '.join(f'{k:g}' for k in finite)}: {shown})"
        l_best = next(k for k, v in finite.items() if v == best)
        reason = (f"closest {best:.3f} is within {L2_HALF_UNIT} of the paper's value" if ok else
                  _l2_shape_reason(best, paper_value, l_best, solutions[l_best], pm, y_m))
        rows.append(Claim(claim, f"{paper_value:g}", measured,
                          REPRODUCED if ok else NOT_REPRODUCED, reason, values))
    return rows


def _l2_shape_reason(best, paper_value, l_star, sol, phi_max, y_m):
    """Why an L2 error is not the paper's, from the solve itself: how far the closest value
    is, and the numerical phi against the ramp of (7c) midway between y_m and the surface
    (where (7c) is phi_max / 2)."""
    y_mid = 0.5 * (y_m + 1.0)
    at_mid = float(sol.dense(np.array([y_mid]))[0]) / phi_max
    return (f"closest {best:.3f} (l* = {l_star:g}) is {abs(best - paper_value):.3f} from the "
            f"paper's {paper_value:g}, more than {L2_HALF_UNIT}: midway between y_m and the "
            f"surface (y = {y_mid:.3f}) the numerical phi is {at_mid:.2f} phi_max where the "
            f"ramp of (7c) is 0.50 phi_max, and it falls to phi_max / 2 only "
            f"{sol.surface_layer:.2g} below the surface (docs/bvp.md)")


# ---------------------------------------------------------------------------------------
# (2) y_m between 0.90 and 0.93 for theta 12-36 deg
# ---------------------------------------------------------------------------------------
def y_m_of_theta(theta, closure=Closure()):
    """y_m (7a) from the fits (8) at ``theta`` [degree]."""
    return fits(theta, closure)[2]


def claim_y_m_band(closure=Closure(), theta_range=PAPER_THETA_RANGE, band=PAPER_Y_M_BAND,
                   theta_fig7=FIG7_THETA):
    """The range of y_m over the paper's theta range, and where y_m lies in the band."""
    threshold = no_solution_threshold(closure)
    theta = np.linspace(*theta_range, 2401)
    y_m = np.asarray(y_m_of_theta(theta, closure), float)
    defined = (y_m > 0) & (y_m < 1)
    lo_theta = float(theta[defined][0]) if np.any(defined) else math.nan
    y_min, y_max = (float(y_m[defined].min()), float(y_m[defined].max())) if np.any(defined) \
        else (math.nan, math.nan)

    def crossing(level):
        f = lambda t: float(y_m_of_theta(t, closure)) - level  # noqa: E731
        lo = threshold + 1e-9 if np.isfinite(threshold) else theta_range[0]
        try:
            return brentq(f, lo, 60.0, xtol=1e-10)  # y_m < 0 at 60 deg
        except ValueError:
            return math.nan

    # y_m decreases with theta, so the band's top is reached first
    enter, leave = crossing(band[1]), crossing(band[0])
    at_fig7 = float(y_m_of_theta(theta_fig7, closure))
    covers = np.isfinite(enter) and enter <= theta_range[0] and leave >= theta_range[1]
    values = {"threshold_deg": threshold, "y_m_min": y_min, "y_m_max": y_max,
              "band_theta_from": enter, "band_theta_to": leave, "y_m_at_23.75": at_fig7,
              "defined_from_deg": lo_theta}
    measured = (f"no y_m (y_m >= 1) for {theta_range[0]:g}-{threshold:.3f} deg; "
                f"{y_max:.3f} down to {y_min:.3f} over {threshold:.3f}-{theta_range[1]:g} deg; "
                f"in {band[0]:.2f}-{band[1]:.2f} only for {enter:.2f}-{leave:.2f} deg; "
                f"y_m({theta_fig7:g} deg) = {at_fig7:.3f}")
    reason = ("holds" if covers else
              f"does not follow from (7a), (8): phi_bar >= phi_max below {threshold:.3f} deg, "
              f"and the band {band[0]:.2f}-{band[1]:.2f} spans only "
              f"{leave - enter:.1f} deg; figure 7 pairs 23.75 deg with y_m = 0.92, the fits "
              f"give {at_fig7:.3f}")
    return [Claim(f"y_m between {band[0]:.2f} and {band[1]:.2f} for theta "
                  f"{theta_range[0]:g}-{theta_range[1]:g} deg",
                  f"{band[0]:.2f}-{band[1]:.2f}", measured,
                  REPRODUCED if covers else NOT_REPRODUCED, reason, values)]


# ---------------------------------------------------------------------------------------
# (3) the eta ~ 7.3 balance of figure 6
# ---------------------------------------------------------------------------------------
def c_of(eta, y_m, ratio):
    """The reported root C of (13) (NaN without one)."""
    return float(solve_c(eta, y_m, ratio).C)


def balance_eta(ratio, y_m_pair=BALANCE_Y_M, bracket=(3.0, 9.0)):
    """The eta at which C(y_m_pair[0]) = C(y_m_pair[1]) for ``ratio`` (brentq on solve_c)."""
    f = lambda eta: c_of(eta, y_m_pair[0], ratio) - c_of(eta, y_m_pair[1], ratio)  # noqa: E731
    try:
        return brentq(f, *bracket, xtol=1e-10)
    except ValueError:  # no sign change in the bracket (or a NaN end)
        return math.nan


def claim_eta_balance(ratios=BALANCE_RATIOS, eta_paper=PAPER_ETA_BALANCE, y_m_pair=BALANCE_Y_M):
    """One row per ratio: the crossing eta, and how far apart the two C are at eta 7.3."""
    rows = []
    for ratio in ratios:
        eta_x = balance_eta(ratio, y_m_pair)
        c_a, c_b = c_of(eta_paper, y_m_pair[0], ratio), c_of(eta_paper, y_m_pair[1], ratio)
        rel = abs(c_a - c_b) / abs(c_a)
        ok = rel < BALANCE_REL_DIFF
        values = {"ratio": ratio, "eta_crossing": eta_x, "C_y_m_a": c_a, "C_y_m_b": c_b,
                  "rel_diff_at_paper_eta": rel}
        reason = (f"at eta = {eta_paper:g}, C({y_m_pair[0]:.2f}) = {c_a:.4f} and "
                  f"C({y_m_pair[1]:.2f}) = {c_b:.4f} differ by {100 * rel:.2f} % "
                  f"({'<' if ok else '>='} {100 * BALANCE_REL_DIFF:g} %); the crossing eta "
                  "moves with the ratio, so the balance is not one eta")
        rows.append(Claim(f"C independent of y_m at eta ~ {eta_paper:g} (ratio {ratio:g})",
                          f"eta ~ {eta_paper:g}", f"crossing at eta = {eta_x:.2f}",
                          REPRODUCED if ok else NOT_REPRODUCED, reason, values))
    return rows


def no_solution_threshold(closure=Closure()):
    """The inclination [degree] below which the fits (8) give no compressible solution."""
    return _threshold(closure.phi_max_slope, closure.phi_max_intercept,
                      closure.phi_bar_slope, closure.phi_bar_intercept)


# ---------------------------------------------------------------------------------------
# (4) figure 7: S-shaped at ratio -0.1, concave as the ratio becomes more negative
# ---------------------------------------------------------------------------------------
def concave_envelope_gap(y, f):
    """Largest distance of ``f(y)`` below its least concave majorant (upper hull).

    Zero for a concave profile; the size of the convex bulge for an S-shaped one.
    """
    hull = []
    for point in zip(np.asarray(y, float), np.asarray(f, float)):
        while len(hull) >= 2:
            (x1, y1), (x2, y2) = hull[-2], hull[-1]
            if (x2 - x1) * (point[1] - y1) - (y2 - y1) * (point[0] - x1) >= 0:
                hull.pop()  # the middle point lies on or below the chord: not on the hull
            else:
                break
        hull.append(point)
    hx, hy = np.array(hull).T
    return float(np.max(np.interp(y, hx, hy) - f))


def profile_shape(ratio, eta=FIG7_ETA, y_m=FIG7_Y_M, u_norm=None, y=None):
    """Inflection points, convex share and envelope gap of one figure-7 profile.

    ``u_norm`` on ``y`` (e.g. the sweep file's ``u_normalized``) is used for the envelope
    gap if given; otherwise the profile is computed with ``u_profile`` on 2001 points.
    """
    C = c_of(eta, y_m, ratio)
    y_fine = np.linspace(0.0, 1.0, 4001)
    upp = u_second_derivative(y_fine, C, eta, y_m, ratio)
    inner = y_fine <= y_m
    sign = np.sign(upp[inner])
    flips = np.flatnonzero(sign[:-1] * sign[1:] < 0)
    g = lambda t: float(u_second_derivative(t, C, eta, y_m, ratio))  # noqa: E731
    inflections = [brentq(g, y_fine[i], y_fine[i + 1], xtol=1e-12) for i in flips]
    convex_share = float(np.trapezoid(np.maximum(upp, 0.0), y_fine)
                         / np.trapezoid(np.abs(upp), y_fine))
    if u_norm is None:
        y = np.linspace(0.0, 1.0, 2001)
        u_norm = u_normalized(u_profile(y, C, eta, y_m, ratio=ratio))
    gap = concave_envelope_gap(y, u_norm)
    return {"ratio": ratio, "C": C, "inflections": inflections, "convex_share": convex_share,
            "envelope_gap": gap}


def claim_fig7_trend(ratios=FIG7_RATIOS, eta=FIG7_ETA, y_m=FIG7_Y_M, profiles=None):
    """The S-shaped-to-concave trend, from u'' (analytic) and the profiles' envelope gap.

    Reproduced if the least negative ratio has an inflection in the inner region and an
    envelope gap above :data:`S_SHAPED_GAP`, the gap decreases strictly as the ratio
    becomes more negative, and the most negative ratio's gap is below
    :data:`CONCAVE_GAP`.  ``profiles`` maps ratio -> (y, u_normalized) from a file.
    """
    shapes = []
    for ratio in sorted(ratios, reverse=True):  # -0.1 first
        y, u = (profiles or {}).get(ratio, (None, None))
        shapes.append(profile_shape(ratio, eta, y_m, u_norm=u, y=y))
    gaps = [s["envelope_gap"] for s in shapes]
    first, last = shapes[0], shapes[-1]
    s_shaped = bool(first["inflections"]) and first["envelope_gap"] > S_SHAPED_GAP
    monotone = all(a > b for a, b in zip(gaps, gaps[1:]))
    concave = last["envelope_gap"] < CONCAVE_GAP
    ok = s_shaped and monotone and concave
    parts = []
    for s in shapes:
        infl = ", ".join(f"{v:.3f}" for v in s["inflections"]) or "none"
        parts.append(f"{s['ratio']:g}: gap {s['envelope_gap']:.1e}, inflection y = {infl}")
    reason = (f"test: departure of u/u(1) from its concave envelope (S-shaped above "
              f"{S_SHAPED_GAP:g}, concave below {CONCAVE_GAP:g}) and sign changes of the "
              f"analytic u'' in 0 < y < y_m; {'all three hold' if ok else 'fails: '}"
              + ("" if ok else ", ".join(n for n, f in (("no S-shape at the first ratio",
                                                         s_shaped),
                                                        ("gap not decreasing", monotone),
                                                        ("last not concave", concave))
                                           if not f))
              + f". Strictly, u'' > 0 just below y_m at every ratio (u'' jumps there), but "
              f"the bulge it makes is {last['envelope_gap']:.0e} of u(1) at "
              f"{last['ratio']:g}")
    values = {f"gap_{s['ratio']:g}": s["envelope_gap"] for s in shapes}
    values.update({f"inflection_{s['ratio']:g}": (s["inflections"][0] if s["inflections"]
                                                  else math.nan) for s in shapes})
    values.update({f"convex_share_{s['ratio']:g}": s["convex_share"] for s in shapes})
    return [Claim(f"figure 7: S-shaped at ratio {shapes[0]['ratio']:g}, concave as the ratio "
                  "becomes more negative", "S-shaped -> concave", "; ".join(parts),
                  REPRODUCED if ok else NOT_REPRODUCED, reason, values)]


# ---------------------------------------------------------------------------------------
# (5) corrections (4b), (12a), (12b)
# ---------------------------------------------------------------------------------------
def _inner_shear_mp(C, eta, y_m, gamma_s_prime, dps):
    """w(y) = u_i'(y) = c1 I0(s) + c2 K0(s) as an mpmath function of y."""
    from granflow_cli.model.reference import velocity_coefficients_mp

    c1, c2, gamma_b = velocity_coefficients_mp(C, eta, y_m, gamma_s_prime, dps)
    Cm = mp.mpf(C)

    def w(y):
        s = Cm * mp.exp(-mp.mpf(5) * y / 2)
        return c1 * mp.besseli(0, s) + c2 * mp.besselk(0, s)

    return w, c1, c2, gamma_b


def claim_corrections(eta=FIG7_ETA, y_m=FIG7_Y_M, ratio=-1.0, gamma_s_prime=-1.0, dps=30):
    """Rows for (4b), (12a), (12b): the printed formula, the fixed one, the residual removed."""
    from granflow_cli.model.reference import u_outer_mp, u_profile_meijerg, u_profile_mp

    C = c_of(eta, y_m, ratio)
    rows = []
    with mp.workdps(dps):
        w, c1, c2, gamma_b = _inner_shear_mp(C, eta, y_m, gamma_s_prime, dps)
        eta_m, ym = mp.mpf(eta), mp.mpf(y_m)
        L = 1 - ym
        y_in = [mp.mpf(v) for v in (0.1, 0.4, 0.7)]

        # (4b): the inner equation (9) is u'^2 [(u'''/u')' + 5 u'''/u'] = 0; the same
        # reduction with the printed nonlocal term (u''' without 1/u') gives u'''' + 5 u'''.
        res9, res_printed = [], []
        for yy in y_in:
            # u' = w, u'' = w', u''' = w'', u'''' = w'''
            u1, u2, u3, u4 = (mp.diff(w, yy, n) for n in range(4))
            res9.append(abs(u1 * u4 - u2 * u3 + 5 * u1 * u3) / (5 * abs(u1 * u3)))
            res_printed.append(abs(u4 + 5 * u3) / (5 * abs(u3)))
        r9, rp = float(max(res9)), float(max(res_printed))
        rows.append(Claim(
            "(4b) momentum balance", "d/dy[mu_s p_c - l*^2 mu_s Pi u'''] = -phi tan(theta)",
            f"d/dy[mu_s (p_c - l*^2 Pi u'''/u')] = -phi tan(theta); relative residual of (9) "
            f"on the inner solution {r9:.1e}, of the printed form's inner equation "
            f"u'''' + 5u''' = 0: {rp:.2f}",
            CORRECTED,
            "(1a) carries 1/gamma_dot = 1/u'; only with it does the reduction give the paper's "
            "(9) = u'^2[(u'''/u')' + 5u'''/u']; its solution w = c1 I0(s) + c2 K0(s) does not "
            "solve the printed form's u'''' + 5u''' = 0",
            {"residual_9": r9, "residual_printed_4b": rp}))

        # (12a): printed u_i = G2(-s^2/4) + G3(s/2, 1/2) without c1, c2 and the constant.
        printed_12a = printed_12a_mp(C)
        u0_printed = float(printed_12a(mp.mpf(0)))
        du0_printed = float(mp.diff(printed_12a, mp.mpf(0)))
    y_check = np.array([0.0, 0.2, 0.5, 0.8, y_m])
    u_meijer = u_profile_meijerg(y_check, C, eta, y_m, gamma_s_prime, dps=15)
    u_ref = u_profile_mp(y_check, C, eta, y_m, gamma_s_prime, dps=dps)
    fixed_err = float(np.max(np.abs(u_meijer - u_ref)) / np.max(np.abs(u_ref)))
    rows.append(Claim(
        "(12a) inner velocity", "u_i = G^{2,0}_{1,3}(-C^2 e^{-5y}/4) + G^{3,0}_{1,3}(C e^{-5y/2}/2, 1/2)",
        f"u_i = (2/5){{c1 [F_I(C) - F_I(s)] + c2 [E_K(s) - E_K(C)]}}; printed: u_i(0) = "
        f"{u0_printed:.4g} (must be 0), u_i'(0) = {du0_printed:.4g} (must be gamma_b = "
        f"{float(gamma_b):.4g}); fixed Meijer-G form vs 30-digit closed form: {fixed_err:.1e}",
        CORRECTED,
        f"the printed form drops c1, c2 and the additive constant; at eta {eta:g}, y_m "
        f"{y_m:g}, ratio {ratio:g} (C = {C:.4f}) it violates both base conditions",
        {"u0_printed": u0_printed, "du0_printed": du0_printed, "gamma_b": float(gamma_b),
         "fixed_vs_reference": fixed_err}))

    # (12b): printed sqrt(eta) and 1/eta.  Residual of (10a) u''' + eta^2 u' and u''(1).
    with mp.workdps(dps):
        u_m = mp.mpf(0)  # the constant u_i(y_m) does not enter derivatives

        printed_12b = printed_12b_mp(eta, y_m, gamma_s_prime, u_m)

        def fixed_12b(yy):
            return u_outer_mp(yy, C, eta, y_m, gamma_s_prime, dps, u_m=u_m)

        y_out = [ym + L * mp.mpf(k) / 4 for k in (1, 2, 3, 4)]

        def residual(f):
            return max(abs(mp.diff(f, yy, 3) + eta_m**2 * mp.diff(f, yy, 1)) for yy in y_out)

        res_printed, res_fixed = float(residual(printed_12b)), float(residual(fixed_12b))
        upp1_printed = float(mp.diff(printed_12b, mp.mpf(1), 2))
        upp1_fixed = float(mp.diff(fixed_12b, mp.mpf(1), 2))
        w_ym = w(ym)  # u_i'(y_m)
        jump_printed = float(mp.diff(printed_12b, ym) - w_ym)
        jump_fixed = float(mp.diff(fixed_12b, ym) - w_ym)
    rows.append(Claim(
        "(12b) outer velocity",
        "u_o = u_i(y_m) + (gamma_s'/eta){cos[sqrt(eta)(1-y)] - cos[sqrt(eta)(1-y_m)]}",
        f"u_o = u_i(y_m) + (gamma_s'/eta^2)[cos(eta L) - cos(eta(1-y))]; max |u''' + eta^2 u'| "
        f"on (y_m, 1]: printed {res_printed:.3f}, fixed {res_fixed:.1e}; u''(1) printed "
        f"{upp1_printed:+.4f}, fixed {upp1_fixed:+.4f} (gamma_s' = {gamma_s_prime:g}); jump of "
        f"u' at y_m printed {jump_printed:+.2e}, fixed {jump_fixed:+.1e}",
        CORRECTED,
        "the printed form solves u''' + eta u' = 0, not (10a): wrong sign of u''(1) and a "
        f"jump of u' at y_m (eta {eta:g}, y_m {y_m:g})",
        {"residual_printed": res_printed, "residual_fixed": res_fixed,
         "upp1_printed": upp1_printed, "upp1_fixed": upp1_fixed,
         "jump_printed": jump_printed, "jump_fixed": jump_fixed}))
    return rows


def all_claims(closure=Closure(), fig7_profiles=None, full_paper=None, full_map=None,
               full_velocity=True):
    """Every row of the report's claims table, in the order of docs/model.md section 6,
    then the full model's velocity (``full_velocity=False`` leaves those rows out)."""
    rows = (claim_l2_errors(closure=closure) + claim_y_m_band(closure=closure)
            + claim_eta_balance() + claim_fig7_trend(profiles=fig7_profiles)
            + claim_corrections())
    if full_velocity:
        rows += full_velocity_claims(full_paper, full_map, closure=closure)
    return rows
