"""The report's rows on the full model's velocity (4b): eta, the ratio, where the flow is
monotone, and how far (12) is from it; each number computed here (docs/model.md section 7).
"""

import math
from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import eta_bvp, solve_full_velocity
from granflow_cli.model.status import Status
from granflow_cli.plot.closures import PAPER_THETA_RANGE, fits
from granflow_cli.sweep.config import Closure

from .rows import FIG7_THETA, FULL_VELOCITY, NOT_REPRODUCED, REPRODUCED, Claim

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
    eta_map = np.asarray(ds["eta_bvp"].transpose("theta", "l").values, float)
    eta_mono = eta_map[monotone]
    # eta L of (12) at the file's y_m (outer_not_monotone where it reaches pi)
    y_m = (np.asarray(ds["y_m"].values, float) if "y_m" in ds.variables else
           np.array([float(fits(t)[2]) for t in ds["theta"].values]))
    x_mono = _finite((eta_map * (1.0 - y_m)[:, None])[monotone])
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
        f"{close:g}. Where flow_regime_bvp is monotone, eta_bvp is {_range_text(eta_mono)}"
        + (f" and eta (1 - y_m) {_range_text(x_mono)}" if x_mono.size else "")
        + ("; velocity_status_bvp flags (12) there: "
           + ", ".join(f"{w} {n}" for w, n in counts.items()) if counts else ""),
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
