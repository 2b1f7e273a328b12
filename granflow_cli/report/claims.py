"""The paper's claims, recomputed: every number in a row comes from a computation here.

Each ``claim_*`` function runs the model (closures, :func:`~granflow_cli.bvp.solve_phi`,
:func:`~granflow_cli.model.ratio.solve_c`, the velocity coefficients, the mpmath
reference) and returns :class:`Claim` rows: the paper's statement and value, granflow's
measured value, a verdict (``reproduced``, ``not reproduced`` or ``corrected``) and the
reason.  The criteria of the verdicts are constants of this module, stated in the rows.
Inputs (closure coefficients, inclinations, l*, ratios) are parameters, so a test can
perturb them and see the measured numbers move.
"""

import math
from dataclasses import dataclass, field, replace

import mpmath as mp
import numpy as np
from scipy.optimize import brentq

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import eta_bvp, solve_full_velocity
from granflow_cli.model.ratio import solve_c
from granflow_cli.model.status import MESSAGES, Status
from granflow_cli.model.printed import printed_12a_mp, printed_12b_mp, u_second_derivative
from granflow_cli.model.velocity import u_normalized, u_profile
from granflow_cli.model.closures import no_solution_threshold as _threshold
from granflow_cli.plot.closures import PAPER_THETA_RANGE, PAPER_Y_M_BAND, fits
from granflow_cli.sweep.config import Closure

REPRODUCED, NOT_REPRODUCED, CORRECTED = "reproduced", "not reproduced", "corrected"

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
FIG7_Y_M, FIG7_ETA, FIG7_THETA = 0.92, 7.3, 23.75
FIG7_RATIOS = (-0.1, -1.0, -10.0, -100.0)
#: A profile is "S-shaped" when u/u(1) departs from its least concave majorant by more
#: than this (visible in print), "concave" when by less than CONCAVE_GAP (below a line
#: width at figure size).
S_SHAPED_GAP = 1e-2
CONCAVE_GAP = 1e-3


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    paper: str
    granflow: str
    verdict: str
    reason: str
    #: the measured numbers behind ``granflow`` (for tests and the CSV), by name
    values: dict = field(default_factory=dict)
    #: the part of the report the row belongs to ("" for the paper's own claims,
    #: FULL_VELOCITY for the full model's velocity)
    section: str = ""


#: :attr:`Claim.section` of the full model's rows.
FULL_VELOCITY = "full velocity"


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
        errors, statuses = {}, {}
        for l_star in l_stars:
            sol = solve_phi(pm, pb, l_star, y=np.linspace(0.0, 1.0, 3), tol=tol)
            statuses[l_star] = Status(sol.status)
            errors[l_star] = float(sol.l2_error) if sol.status == Status.VALID else math.nan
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
        reason = (f"closest {best:.3f} is within {L2_HALF_UNIT} of the paper's value" if ok else
                  "the numerical profile is a plateau just below phi_max with a thin surface "
                  "layer, not the linear ramp of (7c); the paper's own method (fixed alpha*, "
                  "shooting on phi(0)) does not converge (docs/bvp.md), so its number cannot "
                  "be recomputed")
        rows.append(Claim(claim, f"{paper_value:g}", measured,
                          REPRODUCED if ok else NOT_REPRODUCED, reason, values))
    return rows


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


# ---------------------------------------------------------------------------------------
# (6) the full model's velocity (4b): eta, the ratio, where it flows monotonically, (12)
# ---------------------------------------------------------------------------------------
#: mu_s of the full model.  The paper gives no value (its text names mu_s only as a
#: symbol); this is the value of Jop, Forterre & Pouliquen (Nature 441, 727, 2006) for
#: glass beads, mu_s = tan(20.9 deg) = 0.38.  Below tan(theta) = mu_s the layer does not flow.
MU_S = 0.38
MU_S_SOURCE = "Jop, Forterre & Pouliquen 2006, glass beads: tan 20.9 deg"
#: The paper's eta (figure 6: 3, 7.3, 9) and its matching points (0.90, 0.93).
PAPER_ETAS = (3.0, 7.3, 9.0)
PAPER_Y_MS = (0.90, 0.93)
PAPER_ETA_RANGE = (3.0, 9.0)
#: The paper's ratios gamma_b/gamma_s', a free input from -0.1 to -100 (figures 6, 7).
PAPER_RATIO_RANGE = (-100.0, -0.1)
PAPER_RATIOS = (-0.1, -1.0, -10.0, -100.0)
#: (12) "is" the full model's profile when their relative L2 difference is below this:
#: the size of the L2 errors the paper calls agreement for phi (0.02-0.04).
U_L2_CLOSE = 0.05
#: The most favourable l* for a monotone flow: the solution depends on alpha* l*^2 only
#: for large l*, so the band's edge stops moving; it is found at both and the change said.
L_FAVOURABLE = (100.0, 1000.0)
#: l* scanned at each band inclination before the root-finding (the bracket of l*_min,
#: and the check that the flow changes from reversing to monotone once along l*).
L_SCAN = tuple(10.0 ** k for k in range(-3, 4))
#: Where in the band l*_min is found: fractions from the lower to the upper edge.
BAND_FRACTIONS = (0.05, 0.35, 0.65, 0.95)
#: Inclinations scanned upwards for the first reversing flow at the favourable l*
#: (the upper end of the edge's bracket) [degree].
EDGE_SCAN = tuple(np.arange(21.0, 36.01, 0.5))
#: Tolerances: the phi solve (as the sweeps), the roots in theta [degree] and ln l*.
PHI_TOL = 1e-6
THETA_XTOL = 1e-4
LN_L_XTOL = 1e-4
_Y3 = np.linspace(0.0, 1.0, 3)

#: The report's sweeps of the full model, run through ``granflow sweep``'s machinery:
#: ``full_paper`` on the paper's own (eta, y_m) (the asymptotic phi (7)), ``full_map``
#: over (theta, l*) on the numerical phi: fine in theta across the monotone band
#: (20.6-22.4 deg by 0.2), coarse beyond (23-36 deg by 1), l* 0.01-100 by half decades,
#: a 41-point surface-clustered grid (coarse: the L2 differences use the solvers' own
#: meshes, never this grid).
FULL_SWEEPS = {
    "full_paper": f"""
title = "The full model's velocity on phi (7) at the paper's (eta, y_m)"
[sweep]
y_m = [{', '.join(f'{v:g}' for v in PAPER_Y_MS)}]
eta = [{', '.join(f'{v:g}' for v in PAPER_ETAS)}]
[grid]
n_y = 201
[velocity]
model = "full"
""",
    "full_map": f"""
title = "The full model's velocity over (theta, l*) on the numerical phi"
[sweep]
theta = [{', '.join(f'{v:.1f}' for v in np.r_[np.arange(20.6, 22.41, 0.2), np.arange(23.0, 36.1, 1.0)])}]
l = {{start = 0.01, stop = 100.0, num = 9, spacing = "log"}}
[grid]
n_y = 41
spacing = "surface"
[material]
mu_s = {MU_S:g}
[velocity]
model = "full"
[phi_bvp]
mode = "regular"
tol = {PHI_TOL:g}
""",
}


def full_flow(theta, l_star, mu_s=MU_S, closure=Closure(), tol=PHI_TOL):
    """The numerical phi and the full model's velocity at (theta, l*): ``(phi, full)``."""
    pm, pb, _ = (float(v) for v in fits(theta, closure))
    solution = solve_phi(pm, pb, l_star, y=_Y3, tol=tol)
    return solution, solve_full_velocity(solution, theta, mu_s, y=_Y3)


def monotonicity(theta, l_star, mu_s=MU_S, closure=Closure()):
    """A continuous indicator of a monotone flow at (theta, l*): ``-ratio`` (> 0) where the
    full model's u' > 0 in (0, 1), ``-first_zero`` (< 0) where it reverses, NaN otherwise.

    Both go to 0 where a zero of u' enters the layer through the base (w(1) = 0 is held
    at the surface and the zeros of w are simple, so they can only enter there), so a
    root of this indicator is an edge of the monotone region.
    """
    _, full = full_flow(theta, l_star, mu_s, closure)
    if full.status == Status.VALID:
        return -float(full.ratio)
    if full.status == Status.FLOW_REVERSAL:
        return -float(full.first_zero)
    return math.nan


def band_upper_edge(l_star, mu_s=MU_S, closure=Closure(), scan=None, xtol=THETA_XTOL):
    """The largest theta [degree] with a monotone flow at ``l_star``: brentq on
    :func:`monotonicity` along theta, bracketed by the first reversing theta of ``scan``
    (default :data:`EDGE_SCAN`)."""
    scan = EDGE_SCAN if scan is None else scan
    lower = math.degrees(math.atan(mu_s))
    f = lambda t: monotonicity(t, l_star, mu_s, closure)  # noqa: E731
    a = lower + 0.01
    if not f(a) > 0:
        return math.nan
    for b in scan:
        if b <= a:
            continue
        value = f(b)
        if value < 0:
            return brentq(f, a, b, xtol=xtol)
        if value > 0:
            a = b
    return math.nan


def l_star_min(theta, mu_s=MU_S, closure=Closure(), scan=None, xtol=LN_L_XTOL):
    """The smallest l* with a monotone flow at ``theta``, and the scan behind it.

    The flow is scanned at ``scan`` (default :data:`L_SCAN`; statuses kept for checks);
    l*_min is brentq of
    :func:`monotonicity` on ln l* between the largest reversing and the smallest monotone
    scanned l* (NaN when no scanned l* is monotone, the smallest scanned l* when all are).

    Returns
    -------
    (l_min, {l*: status}, sign changes along the scan)
    """
    scan = L_SCAN if scan is None else tuple(scan)
    values = [monotonicity(theta, l, mu_s, closure) for l in scan]
    statuses = {l: (int(Status.VALID) if v > 0 else int(Status.FLOW_REVERSAL) if v < 0
                    else int(Status.NOT_COMPUTED)) for l, v in zip(scan, values)}
    signs = np.sign(values)
    changes = int(np.count_nonzero(signs[1:] * signs[:-1] < 0))
    monotone = [k for k, v in enumerate(values) if v > 0]
    if not monotone:
        return math.nan, statuses, changes
    first = monotone[0]
    if first == 0:
        return float(scan[0]), statuses, changes
    f = lambda q: monotonicity(theta, math.exp(q), mu_s, closure)  # noqa: E731
    q = brentq(f, math.log(scan[first - 1]), math.log(scan[first]), xtol=xtol)
    return math.exp(q), statuses, changes


def eta_reaches(target, l_star, mu_s=MU_S, closure=Closure(), hi=22.0):
    """The theta [degree] above tan(theta) = mu_s at which eta_bvp (10b) rises to ``target``
    at ``l_star`` (brentq on ln eta; eta -> 0 as tan theta -> mu_s)."""
    lower = math.degrees(math.atan(mu_s))

    def ln_eta(t):
        pm, pb, _ = (float(v) for v in fits(t, closure))
        solution = solve_phi(pm, pb, l_star, y=_Y3, tol=PHI_TOL)   # eta needs phi only
        eta, st = eta_bvp(t, mu_s, solution, pb)
        return math.log(eta) - math.log(target) if st == Status.VALID else math.nan

    lo = lower + 1e-12
    try:
        return brentq(ln_eta, lo, hi, xtol=1e-14, rtol=1e-12)
    except ValueError:
        return math.nan


def _finite(values):
    values = np.asarray(values, float).ravel()
    return values[np.isfinite(values)]


def _range_text(values, spec=".3g"):
    values = _finite(values)
    if values.size == 0:
        return "none"
    lo, hi = values.min(), values.max()
    return f"{lo:{spec}}" if lo == hi else f"{lo:{spec}} to {hi:{spec}}"


def _map_regime(full_map):
    from granflow_cli.plot.regime import MONOTONE, flow_regime

    category, _, status = flow_regime(full_map.sortby(["theta", "l"]))
    return category == MONOTONE, status


def claim_eta_bvp(full_map, mu_s=MU_S, eta_range=PAPER_ETA_RANGE, l_star=None,
                  closure=Closure()):
    """eta of (10b) with the alpha* the regular phi solves for, against the paper's 3-9.

    ``full_map``: a (theta, l) dataset with ``eta_bvp`` (the report's ``full_map`` sweep).
    Reproduced if any eta_bvp of the map lies in ``eta_range``.  Also the inclination at
    which eta reaches the paper's largest value, by root-finding (eta -> 0 only as
    tan theta -> mu_s).
    """
    l_star = L_FAVOURABLE[0] if l_star is None else l_star
    ds = full_map.sortby(["theta", "l"])
    eta = np.asarray(ds["eta_bvp"].transpose("theta", "l").values, float)
    l_grid = np.broadcast_to(np.asarray(ds["l"].values, float), eta.shape)
    # alpha* l*^2: what eta depends on (for large l* the phi solution depends on it only)
    alpha = (np.asarray(ds["alpha_star"].transpose("theta", "l").values, float) * l_grid**2
             if "alpha_star" in ds else np.full(eta.shape, np.nan))
    monotone, _ = _map_regime(ds)
    inside = _finite(eta)[(_finite(eta) >= eta_range[0]) & (_finite(eta) <= eta_range[1])]
    ok = inside.size > 0
    lower = math.degrees(math.atan(mu_s))
    theta_at = eta_reaches(eta_range[1], l_star, mu_s, closure)
    theta, l_values = ds["theta"].values, ds["l"].values
    values = {"eta_min": float(np.nanmin(eta)), "eta_max": float(np.nanmax(eta)),
              "eta_monotone_min": float(np.min(eta[monotone])) if monotone.any() else math.nan,
              "eta_monotone_max": float(np.max(eta[monotone])) if monotone.any() else math.nan,
              "alpha_l2_min": float(np.nanmin(alpha)), "alpha_l2_max": float(np.nanmax(alpha)),
              "n_in_paper_range": int(inside.size), "theta_eta_reaches_max": theta_at,
              "above_onset_deg": theta_at - lower, "mu_s": mu_s}
    measured = (f"eta_bvp {_range_text(eta)} over theta {theta.min():g}-{theta.max():g} deg, "
                f"l* {l_values.min():g}-{l_values.max():g}; {_range_text(eta[monotone])} "
                f"where the flow is monotone; eta = {eta_range[1]:g} only "
                f"{theta_at - lower:.1e} deg above tan(theta) = mu_s (l* = {l_star:g})")
    reason = (f"mu_s = {mu_s:g} ({MU_S_SOURCE}; the paper gives none). (10b) has eta^2 ~ "
              f"(tan theta - mu_s)/(mu_s l*^2 alpha*), and the regular phi solves for "
              f"alpha* l*^2 = {values['alpha_l2_min']:.1e} to {values['alpha_l2_max']:.1e}: eta is "
              f"{'in' if ok else 'far above'} the paper's {eta_range[0]:g}-{eta_range[1]:g}"
              + ("" if ok else f" except within {theta_at - lower:.0e} deg of the onset of "
                               f"flow (where eta = {eta_range[1]:g}: brentq on ln eta)"))
    return [Claim(f"eta of (10b) with the solved alpha* (mu_s = {mu_s:g})",
                  f"eta = {eta_range[0]:g}-{eta_range[1]:g}", measured,
                  REPRODUCED if ok else NOT_REPRODUCED, reason, values)]


def claim_ratio_full(full_paper, full_map, ratio_range=PAPER_RATIO_RANGE,
                     ratios=PAPER_RATIOS, mu_s=MU_S):
    """The ratio gamma_b/gamma_s' that the full model implies, on phi (7) at the paper's
    (eta, y_m) and on the numerical phi where its flow is monotone, against the paper's
    free -0.1..-100.  Reproduced if the implied ratios span the paper's range."""
    on_7 = _finite(full_paper["ratio_full"].values)
    monotone, _ = _map_regime(full_map)
    ds = full_map.sortby(["theta", "l"])
    on_bvp = _finite(np.asarray(ds["ratio_full_bvp"].transpose("theta", "l").values)[monotone])
    both = np.concatenate([on_7, on_bvp])
    lo, hi = (float(both.min()), float(both.max())) if both.size else (math.nan, math.nan)
    ok = both.size > 0 and lo <= ratio_range[0] and hi >= ratio_range[1]
    reached = [r for r in ratios if lo <= r <= hi]
    values = {"ratio_7_min": float(on_7.min()) if on_7.size else math.nan,
              "ratio_7_max": float(on_7.max()) if on_7.size else math.nan,
              "ratio_bvp_min": float(on_bvp.min()) if on_bvp.size else math.nan,
              "ratio_bvp_max": float(on_bvp.max()) if on_bvp.size else math.nan,
              "n_7": int(on_7.size), "n_bvp": int(on_bvp.size),
              "max_abs_ratio": float(np.max(np.abs(both))) if both.size else math.nan}
    measured = (f"on phi (7) at eta {', '.join(f'{e:g}' for e in PAPER_ETAS)} and y_m "
                f"{', '.join(f'{v:.2f}' for v in PAPER_Y_MS)}: {_range_text(on_7, '.4f')}; on the "
                f"numerical phi, {on_bvp.size} monotone (theta, l*) of the map: "
                f"{_range_text(on_bvp, '.4f')}")
    reason = ("(4b) with a traction-free surface fixes u'(0)/u''(1) for each (theta, l*, "
              "mu_s): the ratio is an output, not a free input. "
              + (f"abs(ratio) <= {values['max_abs_ratio']:.3f} < 1 everywhere computed: of the "
                 f"paper's ratios {', '.join(f'{r:g}' for r in ratios)}, "
                 + (", ".join(f"{r:g}" for r in reached) if reached else "none")
                 + (" lies" if len(reached) == 1 else " lie") + " in the implied range"
                 if both.size else "no monotone flow computed"))
    return [Claim("the ratio gamma_b/gamma_s' of the full model (4b)",
                  f"free, {ratio_range[1]:g} to {ratio_range[0]:g}", measured,
                  REPRODUCED if ok else NOT_REPRODUCED, reason, values)]


def claim_monotone_band(mu_s=MU_S, closure=Closure(), fractions=None, l_favourable=None,
                        theta_fig7=FIG7_THETA, theta_range=PAPER_THETA_RANGE):
    """The band of theta in which the full model flows monotonically for some l*.

    Lower edge: tan(theta) = mu_s (no flow below).  Upper edge: brentq of
    :func:`monotonicity` along theta at the most favourable l* (both values of
    ``l_favourable``; the larger is reported, the change between them said).  l*_min at
    ``fractions`` of the band: :func:`l_star_min`.  Reproduced if the band holds the
    paper's figure-7 inclination (23.75 deg), where the paper draws monotone profiles.
    Defaults: :data:`BAND_FRACTIONS`, :data:`L_FAVOURABLE`.
    """
    fractions = BAND_FRACTIONS if fractions is None else fractions
    l_favourable = L_FAVOURABLE if l_favourable is None else l_favourable
    lower = math.degrees(math.atan(mu_s))
    edges = {l: band_upper_edge(l, mu_s, closure) for l in l_favourable}
    upper = edges[l_favourable[-1]]
    moved = abs(edges[l_favourable[-1]] - edges[l_favourable[0]])
    l_min, scans, changes = {}, {}, {}
    if np.isfinite(upper):
        for frac in fractions:
            theta = lower + frac * (upper - lower)
            l_min[theta], scans[theta], changes[theta] = l_star_min(theta, mu_s, closure)
    ok = bool(np.isfinite(upper) and lower < theta_fig7 < upper)
    share = max(0.0, min(upper, theta_range[1]) - max(lower, theta_range[0])) / \
        (theta_range[1] - theta_range[0]) if np.isfinite(upper) else 0.0
    values = {"lower_deg": lower, "upper_deg": upper, "upper_moved_deg": moved,
              "upper_by_l": edges, "l_star_min": l_min, "scans": scans,
              "sign_changes": changes, "share_of_paper_range": share, "mu_s": mu_s}
    listed = ", ".join(f"{v:.3g} at {t:.2f}" for t, v in l_min.items())
    measured = (f"{lower:.3f} < theta < {upper:.3f} deg (upper edge by brentq at l* = "
                f"{l_favourable[-1]:g}; {moved:.0e} deg from l* = {l_favourable[0]:g}); "
                f"l*_min(theta deg) = {listed}")
    one_change = all(n == 1 for n in changes.values())
    reason = (f"mu_s = {mu_s:g}. Below tan(theta) = mu_s the layer does not flow; above "
              f"{upper:.3f} deg u' has a zero inside the layer for every l* (a flow "
              f"reversal), so the paper's {theta_fig7:g} deg and {share:.0%} of its "
              f"{theta_range[0]:g}-{theta_range[1]:g} deg are "
              f"{'in' if ok else 'outside'} the band. l*_min by brentq on ln l* between the "
              f"scanned l* {min(L_SCAN):g}-{max(L_SCAN):g} (one change from reversing to "
              f"monotone along each scan: {'yes' if one_change else 'no'}); it rises "
              "without bound toward the upper edge")
    return [Claim("monotone (S-shaped to concave) profiles over the paper's inclinations",
                  f"figure 7 at {theta_fig7:g} deg; theta {theta_range[0]:g}-"
                  f"{theta_range[1]:g} deg", measured,
                  REPRODUCED if ok else NOT_REPRODUCED, reason, values)]


def claim_u_l2(full_paper, full_map, close=None):
    """How far (12) at the full model's ratio is from the full model on the same phi.

    Two rows: ``u_l2_error`` on the paper's own (eta, y_m) (phi (7)), and
    ``u_l2_error_bvp`` where the map's flow is monotone (numerical phi).  Reproduced
    (i.e. (12) is the model's profile) if every difference is below ``close``.
    """
    close = U_L2_CLOSE if close is None else close
    rows = []
    paper = full_paper.transpose("y_m", "eta", ...)
    l2 = np.asarray(paper["u_l2_error"].values, float)
    status = np.asarray(paper["velocity_status"].values, int)
    cells = [f"{l2[i, j]:.3f} (y_m {ym:.2f}, eta {e:g})"
             for i, ym in enumerate(paper["y_m"].values) for j, e in enumerate(paper["eta"].values)]
    ok = bool(np.all(np.isfinite(l2)) and np.all(l2 < close))
    words = sorted({Status(int(c)).name.lower() for c in status.ravel()})
    rows.append(Claim(
        "(12) is the model's velocity, on phi (7) at the paper's (eta, y_m)",
        "(12) solves (4b) with (7)", "relative L2 of u/u(1): " + ", ".join(cells),
        REPRODUCED if ok else NOT_REPRODUCED,
        f"(12) at the full model's own ratio against the full model on the same phi (7) "
        f"(closed form in J_(+-1/7)), integral norm on [0, 1] (statuses: {', '.join(words)}); "
        f"'reproduced' below {close:g}. (12) imposes k = eta above y_m and the shear-work "
        f"jump (11) at y_m; the full equation has k^2 = eta^2 ((y - y_m)/L)^5 and a "
        f"continuous u'",
        {"u_l2": {(float(ym), float(e)): float(l2[i, j])
                  for i, ym in enumerate(paper["y_m"].values)
                  for j, e in enumerate(paper["eta"].values)},
         "max": float(np.nanmax(l2)), "min": float(np.nanmin(l2))}))
    monotone, status_map = _map_regime(full_map)
    ds = full_map.sortby(["theta", "l"])
    l2_bvp = np.asarray(ds["u_l2_error_bvp"].transpose("theta", "l").values, float)
    have = monotone & np.isfinite(l2_bvp)
    finite = l2_bvp[have]
    flagged = monotone & ~np.isfinite(l2_bvp)
    counts = {}
    for code in status_map[flagged]:
        word = Status(int(code)).name.lower()
        counts[word] = counts.get(word, 0) + 1
    ok = bool(finite.size and np.all(finite < close))
    theta = ds["theta"].values
    th_have = theta[np.any(have, axis=1)]
    rows.append(Claim(
        "(12) is the model's velocity, on the numerical phi where the flow is monotone",
        "(12) solves (4b)",
        (f"relative L2 of u/u(1) {_range_text(finite)} at {finite.size} monotone (theta, l*) "
         f"(theta {th_have.min():.1f}-{th_have.max():.1f} deg)" if finite.size else
         "no monotone (theta, l*) with a comparison")
        + (f"; no comparison at {int(flagged.sum())} ("
           + ", ".join(f"{w}: {n}" for w, n in counts.items()) + ")" if counts else ""),
        REPRODUCED if ok else NOT_REPRODUCED,
        f"(12) at eta_bvp and the full model's ratio, y_m of (7a), against the full model "
        f"on the same numerical phi, on the solvers' own meshes; 'reproduced' below "
        f"{close:g}. With eta_bvp in the thousands eta L >> pi: (12)'s outer u' changes "
        f"sign (outer_not_monotone) or (13) has no root at the ratio",
        {"min": float(finite.min()) if finite.size else math.nan,
         "max": float(finite.max()) if finite.size else math.nan,
         "n": int(finite.size), "no_comparison": counts}))
    return rows


def full_velocity_claims(full_paper=None, full_map=None, mu_s=None, closure=Closure()):
    """The rows of section (6).  ``full_paper``, ``full_map``: the datasets of
    :data:`FULL_SWEEPS` (run here, in memory, when not given); ``mu_s`` default
    :data:`MU_S` (it must be the maps')."""
    mu_s = MU_S if mu_s is None else mu_s
    if full_paper is None or full_map is None:
        from granflow_cli.api import run

        full_paper = full_paper if full_paper is not None else run(FULL_SWEEPS["full_paper"])
        full_map = full_map if full_map is not None else run(FULL_SWEEPS["full_map"])
    rows = (claim_eta_bvp(full_map, mu_s, closure=closure)
            + claim_ratio_full(full_paper, full_map, mu_s=mu_s)
            + claim_monotone_band(mu_s, closure)
            + claim_u_l2(full_paper, full_map))
    return [replace(row, section=FULL_VELOCITY) for row in rows]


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
