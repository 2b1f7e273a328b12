"""Benchmark of the fast solver against its second methods (docs/bvp.md section 10).

Three tables, every number from this run:

* ``phi``: for each (theta, l*) of a grid with l* = 1e-3 and theta up to 50 deg, the fast
  phi solve at tol 1e-3, 1e-6 and 1e-9 against solve_bvp at tol 1e-9: time per solve
  (median of repeats), alpha* relative error, max |d phi| over the reference's own mesh
  and midpoints, and the solver's error bounds; with solve_bvp's time at tol 1e-6.
* ``velocity``: on each fast phi at tol 1e-6, the compiled collocation march against the
  piecewise-Chebyshev reference (same phi): the ratio and u(1) relative errors, the verdict
  (monotone or reversing) and the first zero; with the DOP853 method's time.
* ``per_entry``: phi + full velocity per (theta, l*) at tol 1e-6, fast against scipy +
  DOP853, in one run: the speed-up.

Run: ``python -m granflow_cli.bench.fast [--quick]``.  Other processes on the machine make
times noisy: compare ratios within one run.
"""

import math
import sys

import numpy as np

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import solve_full_velocity
from granflow_cli.bvp.warm import compile_kernels
from granflow_cli.model.closures import phi_bar, phi_max
from granflow_cli.model.status import Status

from .measure import median_time

THETAS = (21.0, 25.0, 30.0, 35.0, 50.0)
L_STARS = (1e-3, 1e-2, 0.1, 1.0, 10.0)
QUICK_THETAS = (25.0, 35.0)
QUICK_L_STARS = (1e-3, 0.1)
TOLS = (1e-3, 1e-6, 1e-9)
REFERENCE_TOL = 1e-9
MU_S = 0.38
Y = np.linspace(0.0, 1.0, 201)


def _phi_error(solution, reference):
    """max |phi - phi_ref| at the reference's nodes and midpoints (they resolve its
    layers), through both continuous solutions."""
    t = reference.dense.t_nodes
    t = np.concatenate((t, 0.5 * (t[1:] + t[:-1])))
    y = -np.expm1(t)
    return float(np.max(np.abs(solution.dense(y) - reference.dense(y))))


def phi_rows(thetas, l_stars, repeats):
    rows = []
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            ref = solve_phi(pm, pb, l_star, y=Y, tol=REFERENCE_TOL, solver="scipy")
            _, t_scipy, _ = median_time(lambda: solve_phi(pm, pb, l_star, y=Y, tol=1e-6,
                                                          solver="scipy"), 1)
            for tol in TOLS:
                sol, seconds, _ = median_time(lambda: solve_phi(pm, pb, l_star, y=Y,
                                                                tol=tol), repeats)
                ok = sol.status == Status.VALID and ref.status == Status.VALID
                rows.append(dict(
                    theta=theta, l_star=l_star, tol=tol, status=int(sol.status),
                    n_nodes=int(sol.n_nodes), ms=1e3 * seconds,
                    alpha_rel_error=abs(sol.alpha_star / ref.alpha_star - 1.0) if ok else np.nan,
                    alpha_bound=sol.alpha_star_error_bound,
                    phi_error=_phi_error(sol, ref) if ok else np.nan,
                    phi_bound=sol.phi_error_bound, scipy_ms_tol_1e6=1e3 * t_scipy))
    return rows


def velocity_rows(thetas, l_stars, repeats):
    rows = []
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            sol = solve_phi(pm, pb, l_star, y=Y, tol=1e-6)
            if sol.status != Status.VALID:
                continue
            fast, seconds, _ = median_time(lambda: solve_full_velocity(
                sol, theta, MU_S, y=Y, method="collocation"), repeats)
            ref, t_ref, _ = median_time(lambda: solve_full_velocity(sol, theta, MU_S, y=Y,
                                                                     method="reference"), 1)
            _, t_dop, _ = median_time(lambda: solve_full_velocity(sol, theta, MU_S, y=Y,
                                                                   method="fast"), 1)
            monotone = ref.status == Status.VALID
            rows.append(dict(
                theta=theta, l_star=l_star, verdict="monotone" if monotone else "reverses",
                same_verdict=bool(fast.monotone == ref.monotone),
                ratio_rel_error=abs(fast.ratio / ref.ratio - 1.0) if monotone else np.nan,
                # through ln|u(1)|: u(1) itself exceeds float64 at l* = 1e-3
                u1_rel_error=abs(math.expm1(fast.log_abs_u_surface
                                            - ref.log_abs_u_surface)),
                first_zero_error=(abs(fast.first_zero - ref.first_zero) if not monotone
                                  else np.nan),
                steps=int(fast.n_steps), ms=1e3 * seconds, reference_ms=1e3 * t_ref,
                dop853_ms=1e3 * t_dop))
    return rows


def per_entry_rows(thetas, l_stars, repeats):
    """phi + velocity per (theta, l*), fast against scipy + DOP853, tol 1e-6."""
    def both(theta, pm, pb, l_star, solver, method):
        sol = solve_phi(pm, pb, l_star, y=Y, tol=1e-6, solver=solver)
        if sol.status == Status.VALID:
            solve_full_velocity(sol, theta, MU_S, y=Y, method=method)

    fast_total = scipy_total = 0.0
    n = 0
    for theta in thetas:
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in l_stars:
            fast_total += median_time(lambda: both(theta, pm, pb, l_star, "fast",
                                                   "collocation"), repeats)[1]
            scipy_total += median_time(lambda: both(theta, pm, pb, l_star, "scipy", "fast"),
                                       1)[1]
            n += 1
    return [dict(entries=n, fast_ms_per_entry=1e3 * fast_total / n,
                 scipy_ms_per_entry=1e3 * scipy_total / n, speedup=scipy_total / fast_total)]


def run(quick=False):
    """The three tables as one list of rows, each with its ``table``."""
    thetas, l_stars = (QUICK_THETAS, QUICK_L_STARS) if quick else (THETAS, L_STARS)
    repeats = 3 if quick else 5
    compile_kernels()
    rows = []
    for table, make in (("phi", phi_rows), ("velocity", velocity_rows),
                        ("per_entry", per_entry_rows)):
        rows.extend(dict(table=table, **row) for row in make(thetas, l_stars, repeats))
    return rows


def format_rows(rows):
    if not rows:
        return "(no rows)"
    keys = list(rows[0])

    def cell(v):
        if isinstance(v, float):
            return f"{v:.3g}"
        return str(v)

    table = [keys] + [[cell(r[k]) for k in keys] for r in rows]
    widths = [max(len(line[i]) for line in table) for i in range(len(keys))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(line, widths)) for line in table)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    rows = run(quick="--quick" in argv)
    for table in dict.fromkeys(row["table"] for row in rows):
        part = [{k: v for k, v in row.items() if k != "table"} for row in rows
                if row["table"] == table]
        print(f"\n## {table}\n{format_rows(part)}")


if __name__ == "__main__":
    main()
