"""Benchmark of the numerical solves' error bounds against requested accuracy
(docs/bvp.md section 11).

For each rtol of ``[accuracy] rtol`` (1e-3, 1e-6, 1e-9, 1e-12) and without it (the
defaults), every entry of a (theta, l*) grid is solved as a sweep's task solves it (the
phi, then the full velocity with its bounds and, with rtol, the escalation of an entry
above it) and compared with the second methods: solve_bvp at tol 1e-10 for phi, alpha*
and eta_bvp (where it runs away, at l* = 1e-3, the fast solver refined to tol 1e-13 or
1e-12 and checked against solve_bvp at 1e-9: :func:`reference_phi`; column
``fast_refs``), and the piecewise-Chebyshev velocity on that phi for ratio_full_bvp and u
(u itself relative to |u(1)|, where it does not exceed float64; u/u(1) everywhere, against
the same bound).

One row per (rtol, output): the entries, those valid (their flag), the time per entry
(phi and velocity, bounds included), the largest error where valid, how many valid
errors exceed rtol, the share of entries whose bound is at least the error ("held"), and
bound / error (median and largest, where the error exceeds 1e-14).  At rtol 1e-12 the
reference's own error (~1e-11) is larger than rtol: those errors measure the reference.

Run: ``python -m granflow_cli.bench.bounds [--quick]`` (the full grid: 20 x 10 = 200
entries, about 3 minutes on the 2-core machine).
"""

import sys
import time

import numpy as np

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import (COLLOCATION_KH, COLLOCATION_SUBSTEPS, eta_bvp,
                                       march_steps, solve_full_velocity)
from granflow_cli.bvp.warm import compile_kernels
from granflow_cli.model.closures import matching_point, phi_bar, phi_max
from granflow_cli.model.status import Status
from granflow_cli.sweep import tasks

from .fast import format_rows

MU_S = 0.38
Y = np.linspace(0.0, 1.0, 201)
#: theta 20.5 to 50 deg (across the reversal band's edge at l* ~ 0.1-10) x l* 1e-3 to 10
THETAS = tuple(np.round(np.linspace(20.5, 50.0, 20), 3))
L_STARS = tuple(np.geomspace(1e-3, 10.0, 10))
QUICK_THETAS = (22.0, 30.0, 45.0)
QUICK_L_STARS = (1e-3, 0.03, 1.0)
RTOLS = (None, 1e-3, 1e-6, 1e-9, 1e-12)
REFERENCE_TOL = 1e-10
#: The fast solver's tolerances where it is the reference (:func:`reference_phi`), the
#: first its own check accepts: its bound on alpha* is then ~3e-15 (1e-13), ~3e-14 (1e-12,
#: where 1e-13 is below its rounding floor: theta 20.5 deg at l* 2.8e-3, 23.6 deg at 1e-3).
FALLBACK_TOLS = (1e-13, 1e-12)
#: u_full_bvp_normalized (u/u(1)) shares u_full_bvp's bound, which holds both.
OUTPUTS = ("phi_bvp", "alpha_star", "eta_bvp", "ratio_full_bvp", "u_full_bvp",
           "u_full_bvp_normalized")


def references(thetas, l_stars):
    """{(theta, l*): (phi solve, Chebyshev velocity, whether the phi is the fast
    solver's)} of the second methods (the phi: :func:`reference_phi`)."""
    out = {}
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            ref, fast = reference_phi(pm, pb, l_star)
            if ref is None:
                continue
            full = solve_full_velocity(ref, theta, MU_S, y=Y, method="reference")
            out[(theta, l_star)] = (ref, full, fast)
    return out


def reference_phi(pm, pb, l_star):
    """The phi the errors are measured against: solve_bvp at REFERENCE_TOL; where that
    runs away (l* = 1e-3: its mesh grows past 1e5 nodes at its rounding floor), the fast
    solver refined to FALLBACK_TOLS, taken only where it agrees with solve_bvp at 1e-9 to
    1e-9 in alpha*.  solve_bvp at 1e-9 itself is no reference at rtol 1e-9: on the same
    Hermite-Simpson scheme, it shares the fast solver's discretization error (theta 42.24
    deg, l* 1e-3: both 1.6e-11 from the refined alpha*, 2.5e-13 from each other).
    Returns (solution or None where neither holds, whether it is the fast solver's)."""
    ref = solve_phi(pm, pb, l_star, y=Y, tol=REFERENCE_TOL, solver="scipy")
    if ref.status == Status.VALID:
        return ref, False
    coarse = solve_phi(pm, pb, l_star, y=Y, tol=1e-9, solver="scipy")
    if coarse.status != Status.VALID:
        return None, False
    for tol in FALLBACK_TOLS:
        fine = solve_phi(pm, pb, l_star, y=Y, tol=tol)
        if fine.status == Status.VALID:
            agrees = abs(fine.alpha_star / coarse.alpha_star - 1.0) <= 1e-9
            return (fine, True) if agrees else (None, False)
    return None, False


def entry_inputs(theta, l_star, rtol):
    """The inputs of one entry's tasks (as the phi_bvp and full_velocity_bvp kinds build
    them for ``[accuracy] rtol``; None: no [accuracy])."""
    pm, pb = float(phi_max(theta)), float(phi_bar(theta))
    tol = 1e-6 if rtol is None else rtol
    kh, substeps = march_steps(rtol)
    common = dict(start=0, stop=1, theta=theta, phi_max=pm, phi_bar=pb, l_star=l_star, y=Y)
    phi = dict(common, mode="regular", alpha_star=None, tol=tol, method="logit",
               solver="fast", depth=None)
    velocity = dict(common, y_m=float(matching_point(pm, pb)), mu_s=MU_S,
                    gamma_s_prime=-1.0, gamma_b=None, compares=False,
                    velocity_method="collocation", kh_max=kh, min_substeps=substeps,
                    rtol=rtol, tol=tol)
    return phi, velocity


def _errors(host, out, ref, full_ref, theta):
    """Errors of an entry's outputs against the second methods (NaN where undefined)."""
    t = ref.dense.t_nodes
    t = np.concatenate((t, 0.5 * (t[1:] + t[:-1])))
    dense = tasks.dense_phi(host)
    phi_error = (float(np.max(np.abs(dense(-np.expm1(t)) - ref.dense(-np.expm1(t)))))
                 if dense is not None else np.nan)
    alpha = float(host["alpha_star"][0])
    eta_ref = eta_bvp(theta, MU_S, ref, float(phi_bar(theta)))[0]
    ratio = float(out["ratio_full_bvp"][0])
    # u against the reference relative to |u(1)|, as its bound (NaN where u exceeds
    # float64, as in the file: the row of u/u(1) covers those entries)
    u = out["u_full_bvp"][0]
    u_error = _max_abs((u - full_ref.u) / abs(full_ref.u_surface))
    return {
        "phi_bvp": phi_error,
        "alpha_star": abs(alpha / ref.alpha_star - 1.0),
        "eta_bvp": abs(float(out["eta_bvp"][0]) / eta_ref - 1.0),
        "ratio_full_bvp": (abs(ratio / full_ref.ratio - 1.0)
                           if full_ref.monotone and np.isfinite(ratio) else np.nan),
        "u_full_bvp": u_error,
        "u_full_bvp_normalized": _max_abs(out["u_full_bvp_normalized"][0]
                                          - full_ref.u_normalized),
    }


def _max_abs(d):
    """max |d| over its finite values; NaN where there are none (no flow solved)."""
    d = np.abs(d[np.isfinite(d)])
    return float(d.max()) if d.size else np.nan


def _valid(host, out, name):
    if name in ("phi_bvp", "alpha_star", "eta_bvp"):
        return int(host["phi_bvp_status"][0]) == Status.VALID
    return int(out["velocity_status_bvp"][0]) in (Status.VALID, Status.FLOW_REVERSAL)


def run(quick=False):
    thetas, l_stars = (QUICK_THETAS, QUICK_L_STARS) if quick else (THETAS, L_STARS)
    compile_kernels()
    refs = references(thetas, l_stars)
    rows = []
    for rtol in RTOLS:
        records = {name: [] for name in OUTPUTS}
        seconds = 0.0
        for (theta, l_star), (ref, full_ref, fast_ref) in refs.items():
            phi_in, velocity_in = entry_inputs(theta, l_star, rtol)
            started = time.perf_counter()
            host = tasks.solve_phi_entry(phi_in)
            out = tasks.solve_full_velocity_entry(velocity_in, host)
            seconds += time.perf_counter() - started
            errors = _errors(host, out, ref, full_ref, theta)
            bounds = {"phi_bvp": host["phi_bvp_error_bound"][0],
                      "alpha_star": host["alpha_star_error_bound"][0],
                      "eta_bvp": out["eta_bvp_error_bound"][0],
                      "ratio_full_bvp": out["ratio_full_bvp_error_bound"][0],
                      "u_full_bvp": out["u_full_bvp_error_bound"][0],
                      "u_full_bvp_normalized": out["u_full_bvp_error_bound"][0]}
            for name in OUTPUTS:
                records[name].append((errors[name], float(bounds[name]),
                                      _valid(host, out, name),
                                      fast_ref))
        for name in OUTPUTS:
            rows.append(_row(rtol, name, records[name], seconds / max(len(refs), 1)))
    return rows


def _row(rtol, name, records, seconds):
    err, bound, valid, fast_ref = (np.array(column) for column in zip(*records))
    defined = valid & np.isfinite(err) & np.isfinite(bound)
    big = defined & (err > 1e-14)
    over = bound[big] / err[big]
    limit = np.inf if rtol is None else rtol
    return dict(rtol="default" if rtol is None else f"{rtol:g}", rtol_value=rtol,
                output=name, method=name,
                entries=len(records), fast_refs=int(fast_ref.sum()), valid=int(valid.sum()),
                ms_per_entry=1e3 * seconds,
                max_error=float(np.max(err[defined], initial=0.0)),
                above_rtol=int(np.sum(err[defined] > limit)),
                held_pct=100.0 * float(np.mean(bound[defined] >= err[defined]))
                if defined.any() else np.nan,
                bound_over_error_median=float(np.median(over)) if over.size else np.nan,
                bound_over_error_max=float(np.max(over)) if over.size else np.nan)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    print(format_rows(run(quick="--quick" in argv)))


if __name__ == "__main__":
    main()
