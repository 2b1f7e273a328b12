"""Benchmark of the numerical phi solve: time and accuracy per method and tolerance.

For each theta (20, 25, 30 deg; quick: 25 only) at l* = 0.01:

* reference: the regular solve by solve_bvp at tol 1e-10;
* regular mode at tol 1e-3, 1e-6, 1e-9, by solve_bvp ("logit") and by the fast solver
  ("fast", docs/bvp.md section 10), against the same reference;
* the paper's method at alpha* = alpha*_c(l*) of the reference (the one alpha* at which the
  paper's three conditions have the regular solution), at solve_bvp's default tol 1e-3;
* fixed_alpha mode above the threshold (full run only), at alpha* = 2 and 100 alpha*_c:
  its own reference (solve_bvp) at tol 1e-10, then tol 1e-3, 1e-6, 1e-9 on both solvers,
  with the surface pressure p_c(1) and its relative error against the reference.

Every timed call returns phi on a 201-point sweep grid.  Accuracy is measured against the
reference on the union of a uniform 201-point grid and the Gauss-Legendre points of the
reference's own mesh (which resolve the surface layer), evaluating the returned continuous
solution (the paper's method: its last iterate):
``max |d phi|`` over those points and the L2 norm ``(int_0^1 (phi - phi_ref)^2 dy)^(1/2)``
(absolute, integrated with the Gauss weights).  A method that does not converge is measured
on its last iterate (``phi_last_iterate``), with its status.  Time is the median wall time
of ``solve_phi`` (validation and diagnostics included) over repeats, on one core; other
processes on the machine make it noisy, so compare ratios from one run.

Run: ``python -m granflow_cli.bench.bvp [--quick]``.

``python -m granflow_cli.bench.bvp --fixed-grid`` instead runs fixed_alpha mode over the
grids of docs/bvp.md section 8 (210 solves, about a minute) and prints how many converge
and validate, with the median and largest wall time per solve.
"""

import itertools
import sys
import time

import numpy as np

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.validate import gauss_points_t
from granflow_cli.model.closures import phi_bar, phi_max
from granflow_cli.model.status import Status

from .measure import median_time

L_STAR = 0.01
REFERENCE_TOL = 1e-10
TOLS = (1e-3, 1e-6, 1e-9)
#: alpha*/alpha*_c of the fixed_alpha rows: moderate (P ~ 0.1) and large (P ~ 20)
FIXED_FACTORS = (2.0, 100.0)
PAPER_TOL = 1e-3
#: The solvers of the regular-mode rows, with their method labels: solve_bvp ("logit",
#: the formulation of docs/bvp.md section 3) and the fast solver (section 10).
SOLVERS = (("scipy", "logit"), ("fast", "fast"))
#: The grid every timed call returns phi on (a sweep's y axis).
Y_SWEEP = np.linspace(0.0, 1.0, 201)


def _check_grid(reference):
    """Sorted y points and quadrature weights (dy) resolving the reference's surface layer."""
    t, w = gauss_points_t(reference.dense.t_nodes)
    y_gauss = -np.expm1(t)
    weights = w * np.exp(t)
    y_uniform = np.linspace(0.0, 1.0, 201)
    y = np.concatenate((y_gauss, y_uniform))
    wt = np.concatenate((weights, np.zeros(y_uniform.size)))
    order = np.argsort(y, kind="stable")
    return y[order], wt[order]


def _errors(phi, phi_ref, weights):
    d = phi - phi_ref
    if not np.all(np.isfinite(d)):
        return np.inf, np.inf
    return float(np.max(np.abs(d))), float(np.sqrt(np.sum(weights * d**2)))


def _timed(repeats, **kwargs):
    """(solve_phi(**kwargs), its median wall time [s]) over ``repeats`` calls."""
    sol, seconds, _ = median_time(lambda: solve_phi(**kwargs), repeats)
    return sol, seconds


def run(quick=False):
    """Rows (dicts) of the benchmark; see the module docstring."""
    thetas = (25.0,) if quick else (20.0, 25.0, 30.0)
    repeats = 3 if quick else 5
    rows = []
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        t0 = time.perf_counter()
        ref = solve_phi(pm, pb, L_STAR, y=np.linspace(0, 1, 3), tol=REFERENCE_TOL,
                        solver="scipy")
        ref_time = time.perf_counter() - t0
        if ref.status != Status.VALID:
            raise RuntimeError(f"reference solve failed at theta={theta}: {ref.message}")
        y, weights = _check_grid(ref)
        phi_ref = ref.dense(y)
        rows.append(dict(theta=theta, l_star=L_STAR, method="logit (reference)",
                         tol=REFERENCE_TOL, status=ref.status, time_ms=1e3 * ref_time,
                         max_abs_dphi=0.0, l2_dphi=0.0, n_nodes=ref.n_nodes,
                         alpha_star=ref.alpha_star, l2_error=ref.l2_error,
                         message=ref.message))
        for solver, label in SOLVERS:
            for tol in TOLS:
                # timed on a sweep-sized grid; errors from the returned continuous solution
                sol, dt = _timed(repeats, phi_max=pm, phi_bar=pb, l_star=L_STAR, y=Y_SWEEP,
                                 tol=tol, solver=solver)
                phi = sol.dense(y) if sol.dense is not None else np.full(y.shape, np.nan)
                emax, el2 = _errors(phi, phi_ref, weights)
                rows.append(dict(theta=theta, l_star=L_STAR, method=label, tol=tol,
                                 status=sol.status, time_ms=1e3 * dt, max_abs_dphi=emax,
                                 l2_dphi=el2, n_nodes=sol.n_nodes, alpha_star=sol.alpha_star,
                                 l2_error=sol.l2_error, message=sol.message))
        paper = dict(phi_max=pm, phi_bar=pb, l_star=L_STAR, mode="fixed_alpha",
                     alpha_star=ref.alpha_star, method="paper", tol=PAPER_TOL)
        sol, dt = _timed(max(1, repeats // 2), y=Y_SWEEP, **paper)
        # its last iterate on the check grid (no continuous solution is returned)
        emax, el2 = _errors(solve_phi(y=y, **paper).phi_last_iterate, phi_ref, weights)
        rows.append(dict(theta=theta, l_star=L_STAR, method="paper", tol=PAPER_TOL,
                         status=sol.status, time_ms=1e3 * dt, max_abs_dphi=emax,
                         l2_dphi=el2, n_nodes=sol.n_nodes, alpha_star=sol.alpha_star,
                         l2_error=np.nan, message=sol.message))
        if not quick:
            for factor in FIXED_FACTORS:
                rows.extend(_fixed_alpha_rows(theta, pm, pb, factor * ref.alpha_star,
                                              factor, max(1, repeats // 2)))
    return rows


def _fixed_alpha_rows(theta, pm, pb, alpha_star, factor, repeats):
    """fixed_alpha rows at one alpha*: reference (solve_bvp) at tol 1e-10, then each tol of
    TOLS on each solver of SOLVERS."""
    method = f"fixed_alpha x{factor:g}"
    fixed = dict(phi_max=pm, phi_bar=pb, l_star=L_STAR, mode="fixed_alpha",
                 alpha_star=alpha_star)
    t0 = time.perf_counter()
    ref = solve_phi(y=Y_SWEEP, tol=REFERENCE_TOL, solver="scipy", **fixed)
    ref_time = time.perf_counter() - t0
    if ref.status != Status.VALID:
        raise RuntimeError(f"fixed_alpha reference failed at theta={theta}: {ref.message}")
    y, weights = _check_grid(ref)
    phi_ref = ref.dense(y)
    rows = [dict(theta=theta, l_star=L_STAR, method=f"{method} (reference)",
                 tol=REFERENCE_TOL, status=ref.status, time_ms=1e3 * ref_time,
                 max_abs_dphi=0.0, l2_dphi=0.0, n_nodes=ref.n_nodes, alpha_star=alpha_star,
                 l2_error=ref.l2_error, p_c_surface=ref.p_c_surface, p_c_surface_rel_error=0.0,
                 message=ref.message)]
    for (solver, label), tol in itertools.product(SOLVERS, TOLS):
        sol, dt = _timed(repeats, y=Y_SWEEP, tol=tol, solver=solver, **fixed)
        phi = sol.dense(y) if sol.dense is not None else np.full(y.shape, np.nan)
        emax, el2 = _errors(phi, phi_ref, weights)
        rows.append(dict(theta=theta, l_star=L_STAR,
                         method=method + (" fast" if solver == "fast" else ""), tol=tol,
                         status=sol.status, time_ms=1e3 * dt, max_abs_dphi=emax,
                         l2_dphi=el2, n_nodes=sol.n_nodes, alpha_star=alpha_star,
                         l2_error=sol.l2_error, p_c_surface=sol.p_c_surface,
                         p_c_surface_rel_error=abs(sol.p_c_surface / ref.p_c_surface - 1.0),
                         message=sol.message))
    return rows


def format_table(rows):
    head = (f"{'theta':>5} {'method':<30} {'tol':>7} {'status':>6} {'time/ms':>9} "
            f"{'max|dphi|':>10} {'L2(dphi)':>10} {'nodes':>6}  {'alpha*':>10}  "
            f"{'p_c(1)':>10} {'dP/P':>8}")
    lines = [head, "-" * len(head)]
    for r in rows:
        pressure = (f"  {r['p_c_surface']:10.4e} {r['p_c_surface_rel_error']:8.1e}"
                    if "p_c_surface" in r else "")
        lines.append(f"{r['theta']:5.0f} {r['method']:<30} {r['tol']:7.0e} {r['status']:6d} "
                     f"{r['time_ms']:9.1f} {r['max_abs_dphi']:10.2e} {r['l2_dphi']:10.2e} "
                     f"{r['n_nodes']:6d}  {r['alpha_star']:.4e}{pressure}")
    lines.append("")
    for theta in sorted({r["theta"] for r in rows}):
        sub = {(r["method"], r["tol"]): r for r in rows if r["theta"] == theta}
        paper = sub[("paper", PAPER_TOL)]
        fast = sub[("logit", 1e-6)]
        lines.append(f"theta {theta:.0f}: paper method status {paper['status']} "
                     f"({Status(paper['status']).name}); max|dphi| {paper['max_abs_dphi']:.2e}; "
                     f"time ratio paper / logit tol 1e-6 = "
                     f"{paper['time_ms'] / fast['time_ms']:.1f}; message: {paper['message']}")
    return "\n".join(lines)


#: The fixed_alpha convergence grids: (thetas, l*s, alpha*/alpha*_c factors).
FIXED_GRIDS = (
    ((20.0, 25.0, 30.0), (1e-3, 1e-2, 0.1, 1.0, 100.0),
     (1 + 1e-4, 1.001, 1.01, 1.1, 2.0, 10.0, 100.0, 1e3, 1e4)),
    ((18.5, 19.0, 35.0, 45.0, 55.0), (1e-3, 0.03, 1e3), (1 + 3e-5, 1.01, 3.0, 1e3, 1e6)),
)


def fixed_alpha_grid(thetas, l_stars, factors, tol=1e-6):
    """fixed_alpha solves over a grid: (n_valid, n, median s, max s, P range, failures)."""
    times, pressures, failures = [], [], []
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            alpha_c = solve_phi(pm, pb, l_star, y=Y_SWEEP, tol=tol).alpha_star
            for factor in factors:
                t0 = time.perf_counter()
                sol = solve_phi(pm, pb, l_star, y=Y_SWEEP, mode="fixed_alpha",
                                alpha_star=factor * alpha_c, tol=tol)
                times.append(time.perf_counter() - t0)
                if sol.status == Status.VALID:
                    pressures.append(sol.p_c_surface)
                else:
                    failures.append(f"theta {theta:g}, l* {l_star:g}, x{factor:g}: "
                                    f"{sol.message}")
    return (len(times) - len(failures), len(times), float(np.median(times)), max(times),
            (min(pressures, default=np.nan), max(pressures, default=np.nan)), failures)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if "--fixed-grid" in argv:
        for thetas, l_stars, factors in FIXED_GRIDS:
            ok, n, median, worst, (p_lo, p_hi), failures = fixed_alpha_grid(thetas, l_stars,
                                                                             factors)
            print(f"theta {thetas}, l* {l_stars}, alpha*/alpha*_c {factors}:\n"
                  f"  {ok} of {n} valid; time per solve median {median:.3f} s, max "
                  f"{worst:.3f} s; p_c(1) from {p_lo:.3g} to {p_hi:.3g}")
            for line in failures:
                print("  failed:", line)
        return
    rows = run(quick="--quick" in argv)
    print(format_table(rows))


if __name__ == "__main__":
    main()
