"""Benchmark of the full model's velocity (4b): time against error, both phis.

Numerical phi (``granflow_cli.bvp.velocity``), per (theta, l*) with mu_s = 0.38 over
theta in {21, 21.5, 22, 25, 30} deg x l* in {0.01, 0.1, 1, 10} (quick: 21.5, 25 x 0.01, 1):

* ``phi solve``: the regular phi solve at tol 1e-6 it runs on (for scale);
* ``reference``: the Chebyshev integral-form method (errors are against it);
* ``fast``: DOP853 at rtol 1e-8, 1e-10, 1e-12 (the default);
* ``compare (12)``: ``compare_bvp``, (12) at eta_bvp and ratio_full_bvp against u_full_bvp.

Errors: the relative error of the ratio R = u'(0)/u''(1) and of u(1) for a monotone flow;
of the first zero's depth (and of u(1), the continuation on the w < 0 branch) for a
reversing one; ``max_rel_error`` is the largest of those a row has.

Asymptotic phi (7) (``granflow_cli.model.full_velocity``), on a grid of (eta, y_m):
eta in 3-9 x y_m in 0.85-0.95 (40 x 25 = 1000 points; quick 20 x 10) on a 201-point y:

* ``full (7): ratio_full + u_full + u_l2_error``: ``full_velocity_asymptotic``, compare on;
* ``(12): C + u``: ``solve_c`` and ``u_profile`` at the same points and the same ratios,
  side by side (the issue's target: the first at most 5 x the second);
* ``mpmath dps=30``: the largest relative error of ratio_full and u_full (u/u(1) on every
  10th y) against ``reference_full`` on a sample of the grid's points.

Time is ``time.perf_counter`` (wall) and ``time.thread_time`` (the CPU time of this
thread, which other processes on a shared machine inflate much less): the median over
repeats (numerical phi), the minimum over interleaved repeats (the vectorised (7) rows,
per point).  Compare ratios from one run.

Run: ``python -m granflow_cli.bench.full_velocity [--quick]``.
"""

import sys
import time

import numpy as np

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import compare_bvp, solve_full_velocity
from granflow_cli.model.closures import phi_bar, phi_max
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.model.ratio import solve_c
from granflow_cli.model.reference_full import ratio_full_mp, u_full_profile_mp
from granflow_cli.model.status import Status
from granflow_cli.model.velocity import u_profile

from .measure import median_time

MU_S = 0.38
THETAS = (21.0, 21.5, 22.0, 25.0, 30.0)
L_STARS = (0.01, 0.1, 1.0, 10.0)
RTOLS = (1e-8, 1e-10, 1e-12)
PHI_TOL = 1e-6
Y = np.linspace(0.0, 1.0, 201)


def _rel(a, b):
    return abs(a / b - 1.0) if np.isfinite(a) and np.isfinite(b) and b != 0 else np.nan


def _errors(res, ref):
    """Relative errors of a full-velocity result against the reference method's."""
    e = dict(rel_error_ratio=np.nan, rel_error_u_surface=_rel(res.u_surface, ref.u_surface),
             rel_error_first_zero=np.nan)
    if ref.monotone and res.monotone:
        e["rel_error_ratio"] = _rel(res.ratio, ref.ratio)
    elif not ref.monotone and not res.monotone:
        e["rel_error_first_zero"] = _rel(res.first_zero, ref.first_zero)
    else:
        e["rel_error_ratio"] = np.inf           # disagree on monotone or not
    finite = [v for v in e.values() if np.isfinite(v) or v == np.inf]
    e["max_rel_error"] = max(finite) if finite else np.nan
    return e


def bvp_rows(thetas, l_stars, repeats):
    """Rows of the numerical-phi part."""
    rows = []
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            sol, t_phi, c_phi = median_time(
                lambda: solve_phi(pm, pb, l_star, y=Y, tol=PHI_TOL), repeats)
            common = dict(theta=theta, l_star=l_star, mu_s=MU_S)
            rows.append(dict(common, method="phi solve", tol=PHI_TOL, status=sol.status,
                             time_ms=1e3 * t_phi, cpu_ms=1e3 * c_phi, message=sol.message))
            if sol.status != Status.VALID:
                continue
            ref, t_ref, c_ref = median_time(lambda: solve_full_velocity(
                sol, theta, MU_S, y=Y, method="reference"), max(1, repeats // 2))
            rows.append(dict(common, method="reference", tol=np.nan, status=ref.status,
                             time_ms=1e3 * t_ref, cpu_ms=1e3 * c_ref, monotone=ref.monotone, ratio=ref.ratio,
                             first_zero=ref.first_zero, u_surface=ref.u_surface,
                             n_panels=ref.n_panels, max_rel_error=0.0, message=ref.message))
            for rtol in RTOLS:
                res, t, c = median_time(lambda: solve_full_velocity(
                    sol, theta, MU_S, y=Y, method="fast", rtol=rtol), repeats)
                rows.append(dict(common, method="fast", tol=rtol, status=res.status,
                                 time_ms=1e3 * t, cpu_ms=1e3 * c, monotone=res.monotone, ratio=res.ratio,
                                 first_zero=res.first_zero, u_surface=res.u_surface,
                                 n_steps=res.n_steps, n_rejected=res.n_rejected,
                                 **_errors(res, ref), message=res.message))
            fast = solve_full_velocity(sol, theta, MU_S, y=Y)
            cmp, t_cmp, c_cmp = median_time(lambda: compare_bvp(fast, theta, MU_S, sol, pb),
                                             max(1, repeats // 2))
            rows.append(dict(common, method="compare (12)", tol=np.nan, status=cmp.status,
                             time_ms=1e3 * t_cmp, cpu_ms=1e3 * c_cmp, eta_bvp=cmp.eta, x=cmp.x, C=cmp.C,
                             u_l2_error=cmp.u_l2_error, n_nodes=cmp.n_nodes,
                             message=cmp.message))
    return rows


def asymptotic_rows(n_eta, n_ym, repeats, n_mp):
    """Rows of the phi (7) part: the full model against C + u of (12), and mpmath."""
    eta, y_m = np.meshgrid(np.linspace(3.0, 9.0, n_eta), np.linspace(0.85, 0.95, n_ym))
    n = eta.size
    best, cbest, res = np.inf, np.inf, None
    best12, cbest12 = np.inf, np.inf
    ratio = None
    for _ in range(repeats):          # interleaved, so that both see the same load
        t0, c0 = time.perf_counter(), time.thread_time()
        res = full_velocity_asymptotic(Y, eta, y_m)
        cbest = min(cbest, time.thread_time() - c0)
        best = min(best, time.perf_counter() - t0)
        ratio = np.where(np.isfinite(res.ratio_full), res.ratio_full, -1.0)
        t0, c0 = time.perf_counter(), time.thread_time()
        cs = solve_c(eta, y_m, ratio)
        u_profile(Y, cs.C, eta, y_m, ratio=ratio)
        cbest12 = min(cbest12, time.thread_time() - c0)
        best12 = min(best12, time.perf_counter() - t0)
    counts = {Status(int(s)).name.lower(): int(np.sum(res.status == s))
              for s in np.unique(res.status)}
    rows = [dict(method="full (7): ratio_full + u_full + u_l2_error", points=n,
                 time_us=1e6 * best / n, cpu_us=1e6 * cbest / n, statuses=counts),
            dict(method="(12): C + u", points=n, time_us=1e6 * best12 / n,
                 cpu_us=1e6 * cbest12 / n, cost_ratio=best / best12,
                 cpu_cost_ratio=cbest / cbest12)]
    # mpmath agreement on a sample of the grid (monotone points)
    idx = np.linspace(0, n - 1, n_mp).astype(int)
    err_r, err_u = 0.0, 0.0
    t0 = time.perf_counter()
    for i in idx:
        e, ym = float(eta.flat[i]), float(y_m.flat[i])
        if not res.monotone.flat[i]:
            continue
        err_r = max(err_r, _rel(float(res.ratio_full.flat[i]), float(ratio_full_mp(e, ym))))
        um = u_full_profile_mp(Y[::10], e, ym)
        un = res.u_full_normalized.reshape(-1, Y.size)[i, ::10]
        err_u = max(err_u, float(np.max(np.abs(un - um / um[-1]))))
    rows.append(dict(method="mpmath dps=30", points=int(idx.size),
                     time_us=1e6 * (time.perf_counter() - t0) / idx.size,
                     max_rel_error=max(err_r, err_u), rel_error_ratio=err_r,
                     max_abs_error_u_normalized=err_u))
    return rows


def run(quick=False):
    """Rows (dicts) of the benchmark; see the module docstring."""
    if quick:
        rows = bvp_rows((21.5, 25.0), (0.01, 1.0), 2)
        rows += asymptotic_rows(20, 10, 2, 3)
    else:
        rows = bvp_rows(THETAS, L_STARS, 5)
        rows += asymptotic_rows(40, 25, 5, 8)
    return rows


def _fmt(v, spec):
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    return format(v, spec)


def format_table(rows):
    bvp = [r for r in rows if "theta" in r]
    head = (f"{'theta':>5} {'l*':>6} {'method':<13} {'tol':>7} {'status':>6} {'time/ms':>8} "
            f"{'cpu/ms':>7} "
            f"{'ratio':>13} {'first zero':>10} {'err R':>8} {'err u(1)':>8} "
            f"{'err zero':>8} {'steps':>6}")
    lines = ["Full velocity on a numerical phi (mu_s = 0.38, phi tol 1e-6):", head,
             "-" * len(head)]
    for r in bvp:
        if r["method"] == "compare (12)":
            lines.append(f"{r['theta']:5.1f} {r['l_star']:6g} {r['method']:<13} {'':>7} "
                         f"{r['status']:6d} {r['time_ms']:8.1f} {r['cpu_ms']:7.1f}   eta_bvp "
                         f"{_fmt(r['eta_bvp'], '.4g')}, eta L {_fmt(r['x'], '.4g')}, C "
                         f"{_fmt(r['C'], '.4g')}, u_l2_error {_fmt(r['u_l2_error'], '.4g')}")
            continue
        lines.append(
            f"{r['theta']:5.1f} {r['l_star']:6g} {r['method']:<13} {_fmt(r['tol'], '7.0e')} "
            f"{r['status']:6d} {r['time_ms']:8.1f} {r['cpu_ms']:7.1f} "
            f"{_fmt(r.get('ratio'), '13.9g')} "
            f"{_fmt(r.get('first_zero'), '10.6g')} {_fmt(r.get('rel_error_ratio'), '8.1e')} "
            f"{_fmt(r.get('rel_error_u_surface'), '8.1e')} "
            f"{_fmt(r.get('rel_error_first_zero'), '8.1e')} {_fmt(r.get('n_steps'), '6d')}")
    lines += ["", *target_lines(rows), "", "Full velocity on the asymptotic phi (7):"]
    for r in rows:
        if "theta" in r:
            continue
        extra = ""
        if "cost_ratio" in r:
            extra = (f"  cost ratio full / (12) = {r['cost_ratio']:.2f} (CPU time: "
                     f"{r['cpu_cost_ratio']:.2f})")
        if "max_rel_error" in r:
            extra = (f"  max error vs mpmath: ratio {r['rel_error_ratio']:.1e}, u/u(1) "
                     f"{r['max_abs_error_u_normalized']:.1e}")
        if "statuses" in r:
            extra = f"  statuses {r['statuses']}"
        cpu = f" ({r['cpu_us']:.1f} CPU)" if "cpu_us" in r else ""
        lines.append(f"  {r['method']:<44} {r['points']:5d} points {r['time_us']:10.1f} "
                     f"us/point{cpu}{extra}")
    return "\n".join(lines)


def target_lines(rows):
    """The issue's numerical-phi targets, measured: time at rtol 1e-12, error of R."""
    fast = [r for r in rows if r.get("method") == "fast" and r.get("tol") == 1e-12
            and r["l_star"] >= 0.01]
    if not fast:
        return []
    mono = [r for r in fast if r.get("monotone")]
    rev = [r for r in fast if not r.get("monotone")]
    out = []
    for key, what in (("time_ms", "wall"), ("cpu_ms", "CPU")):
        out.append(f"target <= 60 ms per (theta, l*) on top of the phi solve, rtol 1e-12, "
                   f"{what} time: max {max(r[key] for r in fast):.1f} ms (monotone max "
                   f"{max((r[key] for r in mono), default=np.nan):.1f} ms, reversing max "
                   f"{max((r[key] for r in rev), default=np.nan):.1f} ms; "
                   f"{sum(r[key] <= 60.0 for r in fast)} of {len(fast)} within 60 ms)")
    if mono:
        out.append(f"target R to 1e-8 against the reference: max "
                   f"{max(r['rel_error_ratio'] for r in mono):.1e} over {len(mono)} "
                   f"monotone points; u(1) max {max(r['rel_error_u_surface'] for r in mono):.1e}")
    if rev:
        out.append(f"reversing points: first zero max "
                   f"{max(r['rel_error_first_zero'] for r in rev):.1e}, u(1) of the w < 0 "
                   f"continuation max {max(r['rel_error_u_surface'] for r in rev):.1e} over "
                   f"{len(rev)}")
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    print(format_table(run(quick="--quick" in argv)))


if __name__ == "__main__":
    main()
