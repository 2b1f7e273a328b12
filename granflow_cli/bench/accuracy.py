"""Benchmark of the accuracy target and the error bounds of the analytic kinds.

For C of (13), u of (12) (:func:`granflow_cli.model.accuracy.resolve_points`) and
ratio_full of the closed form on (7), at ``[accuracy] rtol`` in 1e-3, 1e-6, 1e-9, 1e-12
and without it (``none``), on a grid of the hard cases of docs/model.md section 5:

* points: eta in {3, 5, 7.3, 9, 12} x y_m in {0.8, 0.85, 0.9, 0.93, 0.96} x ratios -0.1 to
  -1e30 (large C), just past the small-C limit R0 (``R0 (1 + d)``, d = 1e-2, 1e-5, 1e-8:
  C loses digits), positive (the steep crossing at eta 12, y_m 0.85), and eta L just
  below pi (roots running to large C); those with a root, about 200 (quick: 40);
* ratio_full: eta from 0.05 to 150 x y_m in 0.5-0.99, the monotone ones (quick: fewer).

The true error is against mpmath (:mod:`granflow_cli.model.reference`: C by Newton at 40
digits from the float64 root, the scan where that fails; u by the closed form at that C,
30 digits; :func:`~granflow_cli.model.reference_full.ratio_full_mp`), computed once per
point.  Columns: ``time_per_point_ms`` (the whole batch, redos included, over points);
``max_error_valid`` (the largest true error where the flag is valid or
valid_ill_conditioned); ``held`` (the fraction of entries whose true error is at most
their bound); ``median_ratio`` (median of bound / true error, true error floored at
1e-17); ``max_ratio_above_1e-14`` (the largest bound / true error where the true error
exceeds 1e-14); ``not_resolved`` and ``redone`` (counts).  The ``bounds overhead`` row:
the time of the float64 points with their bounds over that of ``solve_c`` + ``u_profile``
alone, on 4000 points of a sweep's ratio axis.

Run: ``python -m granflow_cli.bench.accuracy [--quick]``.
"""

import sys
import time

import numpy as np

from granflow_cli.model.accuracy import resolve_points, resolve_ratio_full
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.model.ratio import ratio_limit_small_c, solve_c
from granflow_cli.model.reference import solve_c_mp, u_profile_mp
from granflow_cli.model.reference_full import ratio_full_mp
from granflow_cli.model.status import Status, is_usable
from granflow_cli.model.velocity import u_profile

RTOLS = (None, 1e-3, 1e-6, 1e-9, 1e-12)
#: The profiles' grid (41 points: the mpmath reference costs per point of y).
Y = np.linspace(0.0, 1.0, 41)
_RATIOS = (-0.1, -1.0, -10.0, -100.0, -1e4, -1e30, 10.0, 1e3)
_NEAR_R0 = (1e-2, 1e-5, 1e-8)
_FLOOR = 1e-17


def point_grid(quick=False):
    """``(eta, y_m, ratio)`` of the points grid (1-D arrays), every root-less point
    included (solve_c flags them no_root; they are left out of the error columns)."""
    etas = (3.0, 12.0) if quick else (3.0, 5.0, 7.3, 9.0, 12.0)
    y_ms = (0.85, 0.93) if quick else (0.8, 0.85, 0.9, 0.93, 0.96)
    ratios = (-1.0, -1e4, -1e30, 1e3) if quick else _RATIOS
    near = (1e-5, 1e-8) if quick else _NEAR_R0
    pts = []
    for eta in etas:
        for y_m in y_ms:
            r0 = float(ratio_limit_small_c(eta, y_m))
            pts += [(eta, y_m, r) for r in ratios] + [(eta, y_m, r0 * (1 + d)) for d in near]
    for delta in ((3e-2,) if quick else (3e-2, 6e-2)):  # eta L just below pi (C ~ 1e3)
        for y_m in (0.9, 0.93):
            pts += [(np.pi * (1 - delta) / (1 - y_m), y_m, r) for r in (-1.0, -10.0)]
    return tuple(np.array(v) for v in zip(*pts))


def reference_c(eta, y_m, ratio, C):
    """C of (13) at 40 digits, the root the float64 ``C`` approximates: Newton from it,
    the scan (largest root, as solve_c reports) where Newton fails or lands elsewhere."""
    root = solve_c_mp(eta, y_m, ratio, C0=float(C), dps=40)
    if not (np.isfinite(float(root)) and abs(float(root) / float(C) - 1) < 1e-3):
        root = solve_c_mp(eta, y_m, ratio, dps=40)
    return root


def point_references(eta, y_m, ratio, y=Y):
    """``(C_exact, u_exact)``: float64 C (NaN without a root) and (N, n_y) profiles."""
    sol = solve_c(eta, y_m, ratio)
    C = np.full(eta.size, np.nan)
    u = np.full((eta.size, y.size), np.nan)
    for i in np.flatnonzero(np.isfinite(sol.C)):
        root = reference_c(eta[i], y_m[i], ratio[i], sol.C[i])
        if not np.isfinite(float(root)):
            continue
        C[i] = float(root)
        u[i] = u_profile_mp(y, root, eta[i], y_m[i], -1.0, dps=30, ratio=ratio[i])
    return C, u


def _stats(err, bound, valid):
    """The error columns of a row from true errors and bounds (NaN entries left out)."""
    have = np.isfinite(err) & np.isfinite(bound)
    err, bound, valid = err[have], bound[have], valid[have]
    big = err > 1e-14
    return {"entries": int(err.size),
            "max_error_valid": float(err[valid].max()) if valid.any() else np.nan,
            "held": float(np.mean(err <= bound)) if err.size else np.nan,
            "median_ratio": float(np.median(bound / np.fmax(err, _FLOOR))) if err.size else np.nan,
            "max_ratio_above_1e-14": float((bound[big] / err[big]).max()) if big.any() else np.nan}


def measure_points(eta, y_m, ratio, refs, rtol, y=Y):
    """The C and u rows of one rtol: resolve_points on the grid, against ``refs``."""
    started = time.perf_counter()
    out = resolve_points(y, eta, y_m, ratio, -1.0, rtol)
    elapsed = time.perf_counter() - started
    C_ref, u_ref = refs
    with np.errstate(all="ignore"):
        c_err = np.abs(out["C"] / C_ref - 1.0)
        u_err = np.max(np.abs(out["u"] - u_ref), axis=1) / np.abs(u_ref[:, -1])
    valid = is_usable(out["status"])
    common = {"rtol": "none" if rtol is None else f"{rtol:g}", "rtol_value": rtol,
              "time_per_point_ms": 1e3 * elapsed / eta.size,
              "not_resolved": int(np.sum(out["status"] == Status.NOT_RESOLVED)),
              "redone": int(out["redone"].sum())}
    return [dict(common, kind="C (13)", method="C (13)",
                 **_stats(c_err, out["C_error_bound"], valid)),
            dict(common, kind="u (12)", method="u (12)",
                 **_stats(u_err, out["u_error_bound"], valid))]


def ratio_grid(quick=False):
    """``(eta, y_m)`` of the ratio_full grid, the monotone entries only."""
    eta = np.geomspace(0.05, 150.0, 12 if quick else 40)
    y_m = np.array((0.5, 0.9, 0.97) if quick else (0.5, 0.8, 0.85, 0.9, 0.93, 0.97, 0.99))
    E, M = (v.ravel() for v in np.meshgrid(eta, y_m))
    full = full_velocity_asymptotic(np.ones(1), E, M, compare=False)
    keep = np.isfinite(full.ratio_full)
    return E[keep], M[keep]


def measure_ratio(eta, y_m, ref, rtol):
    """The ratio_full row of one rtol."""
    started = time.perf_counter()
    full = full_velocity_asymptotic(np.ones(1), eta, y_m, compare=False)
    ratio, bound = full.ratio_full.copy(), full.ratio_full_error_bound.copy()
    redone = resolve_ratio_full(eta, y_m, ratio, bound, rtol)
    elapsed = time.perf_counter() - started
    err = np.abs(ratio / ref - 1.0)
    return dict({"rtol": "none" if rtol is None else f"{rtol:g}", "kind": "ratio_full (7)",
                 "time_per_point_ms": 1e3 * elapsed / eta.size, "not_resolved": 0,
                 "redone": int(redone.size)},
                **_stats(err, bound, np.ones(err.size, bool)))


def bounds_overhead(n_scene=20, n_ratio=200, y=np.linspace(0.0, 1.0, 201), repeats=3):
    """Time of the points with bounds (rtol None) over solve_c + u_profile alone: a
    sweep's chunk of ``n_scene`` (eta, y_m) x ``n_ratio`` ratios (-0.1 to -100)."""
    E, M, R = (v.ravel() for v in np.meshgrid(np.linspace(3, 9, 5), np.linspace(0.85, 0.95, 4),
                                               -np.geomspace(0.1, 100.0, n_ratio)))
    times = {"plain": [], "bounded": []}
    for _ in range(repeats):  # interleaved: the machine's load hits both alike
        started = time.perf_counter()
        sol = solve_c(E, M, R)
        ok = is_usable(sol.status)
        u_profile(y, sol.C[ok], E[ok], M[ok], -1.0, ratio=R[ok])
        times["plain"].append(time.perf_counter() - started)
        started = time.perf_counter()
        resolve_points(y, E, M, R, -1.0, None)
        times["bounded"].append(time.perf_counter() - started)
    plain, bounded = min(times["plain"]), min(times["bounded"])
    return {"kind": "bounds overhead", "rtol": "none", "entries": int(E.size),
            "time_per_point_ms": 1e3 * bounded / E.size,
            "plain_per_point_ms": 1e3 * plain / E.size, "overhead": bounded / plain - 1.0}


def run(quick=False):
    """The rows: per rtol, C, u and ratio_full; then the bounds' overhead."""
    eta, y_m, ratio = point_grid(quick)
    refs = point_references(eta, y_m, ratio)
    e_r, m_r = ratio_grid(quick)
    ref_r = np.array([float(ratio_full_mp(e, m, dps=30)) for e, m in zip(e_r, m_r)])
    rows = []
    for rtol in RTOLS:
        rows += measure_points(eta, y_m, ratio, refs, rtol)
        rows.append(measure_ratio(e_r, m_r, ref_r, rtol))
    rows.append(bounds_overhead(repeats=2 if quick else 3))
    return rows


_COLUMNS = ("rtol", "kind", "entries", "time_per_point_ms", "max_error_valid", "held",
            "median_ratio", "max_ratio_above_1e-14", "not_resolved", "redone", "overhead")


def table(rows):
    """The rows as a plain-text table."""
    def cell(v):
        if isinstance(v, float):
            return "-" if np.isnan(v) else f"{v:.3g}"
        return str(v)
    lines = ["  ".join(f"{c:>12}" for c in _COLUMNS)]
    lines += ["  ".join(f"{cell(row.get(c, '')):>12}" for c in _COLUMNS) for row in rows]
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(run(quick="--quick" in sys.argv)))
