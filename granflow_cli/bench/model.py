"""Benchmark of the analytic model: C from (13) and the 1001-point u(y) of (12), per path.

Paths, each timed for C alone, for the profile alone (C given) and for both:

* ``fast single``: ``ratio.solve_c`` and ``velocity.u_profile`` on one point (float64);
* ``fast vectorised``: the same functions on a sweep of 10 000 points (quick: 2 000),
  cost per point (the profile in chunks of 1 000 points to bound memory);
* ``meijer-g dps=15``: the paper's route, ``reference.u_profile_meijerg`` (two mpmath
  Meijer-G per point), with C by ``reference.solve_c_mp`` at 15 digits;
* ``mpmath dps=30``: the closed-form reference ``reference.u_profile_mp`` at 30 digits;
* ``fast sweep path``: C and the 201-point u on the sweep box (eta 2-9, y_m 0.88-0.95,
  ratio -0.1..-1000) as a sweep computes them, in chunks of points: 1e4 random points,
  and a sweep grid y_m x eta x ratio (10 x 50 x 200, ratio log-spaced and fastest, as the
  sweep flattens it; quick: 4 x 10 x 50 and 2 000 random points).  Each is computed
  twice, in chunks of 5 000 (C) or 1 000 (u) points and in chunks of 1 234, and
  ``bit_identical`` says whether every byte agreed.

Errors are against the 40-digit closed-form reference (``solve_c_mp``, ``u_profile_mp``):
the relative error of C, and the largest pointwise relative error of u/u(1) over y > 0 on
every 10th point of the 1001-point grid (101 points; evaluating the 40-digit reference on
all 1001 points for every case would take minutes).  Fast paths: over the 36 cases
eta in {3, 7.3, 9} x y_m in {0.90, 0.92, 0.93} x ratio in {-0.1, -1, -10, -100} (quick: 8);
mpmath paths: over 2 of them (quick: 1), as one 1001-point profile costs seconds.

Time is ``time.perf_counter``: the minimum over repeats for the fast single point, then the
median over cases; one timed call for the slow paths.  Other processes on the machine make
it noisy: compare ratios from one run.  The targets: a 1001-point profile with its C
in under 0.3 ms on one core, at least 5000x faster than the Meijer-G path, at <= 1e-13
relative error.

Run: ``python -m granflow_cli.bench.model [--quick]``.
"""

import sys
import time

import mpmath as mp
import numpy as np

from granflow_cli.model.ratio import solve_c
from granflow_cli.model.reference import solve_c_mp, u_profile_meijerg, u_profile_mp
from granflow_cli.model.status import Status
from granflow_cli.model.velocity import u_normalized, u_profile

Y = np.linspace(0.0, 1.0, 1001)
#: Every 10th point of Y: where errors are measured (the 40-digit reference is slow).
CHECK = slice(0, None, 10)
GRID = [(eta, y_m, ratio) for eta in (3.0, 7.3, 9.0) for y_m in (0.90, 0.92, 0.93)
        for ratio in (-0.1, -1.0, -10.0, -100.0)]
QUICK_GRID = [(eta, y_m, ratio) for eta in (3.0, 9.0) for y_m in (0.90, 0.93)
              for ratio in (-0.1, -100.0)]
SLOW_CASES = [(7.3, 0.92, -1.0), (9.0, 0.90, -0.1)]
REFERENCE_DPS = 40

#: The sweep path's profile grid (the default n_y) and its reference points (every 10th).
SWEEP_Y = np.linspace(0.0, 1.0, 201)
SWEEP_CHECK = slice(0, None, 10)
#: Points per chunk: the timed run, then the other chunking (a chunk_size that divides none of the others).
C_CHUNK, U_CHUNK, OTHER_CHUNK = 5000, 1000, 1234


def _reference(case):
    """C and u on Y[CHECK] at 40 digits for one case."""
    eta, y_m, ratio = case
    c_ref = solve_c_mp(eta, y_m, ratio, dps=REFERENCE_DPS)
    u_ref = u_profile_mp(Y[CHECK], c_ref, eta, y_m, dps=REFERENCE_DPS, ratio=ratio)
    return float(c_ref), c_ref, u_ref


def _c_error(C, c_ref):
    return abs(float((mp.mpf(float(C)) - c_ref) / c_ref))


def _u_error(u, u_ref):
    """Largest pointwise relative error of u/u(1) over y > 0 (u on Y[CHECK])."""
    n, n_ref = u_normalized(np.asarray(u, float)), u_ref / u_ref[-1]
    return float(np.max(np.abs(n[1:] - n_ref[1:]) / np.abs(n_ref[1:])))


def _min_time(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _row(method, case, time_s, c_err, u_err, n_cases, **extra):
    row = dict(method=method, case=case, time_per_solve_s=time_s,
               max_rel_error=max(e for e in (c_err, u_err) if e is not None),
               c_rel_error=c_err, u_rel_error=u_err, n_cases=n_cases)
    row.update(extra)
    return row


def _fast_single(cases, refs, repeats):
    t_c, t_u, t_cu, e_c, e_u = [], [], [], [], []
    for (eta, y_m, ratio), (_, c_ref, u_ref) in zip(cases, refs):
        tc, sol = _min_time(lambda: solve_c(eta, y_m, ratio), repeats)
        C = sol.C
        tu, u = _min_time(lambda: u_profile(Y, C, eta, y_m, ratio=ratio), repeats)
        tcu, _ = _min_time(lambda: u_profile(Y, solve_c(eta, y_m, ratio).C, eta, y_m,
                                             ratio=ratio), repeats)
        t_c.append(tc), t_u.append(tu), t_cu.append(tcu)
        e_c.append(_c_error(C, c_ref)), e_u.append(_u_error(u[CHECK], u_ref))
    n = len(cases)
    return [_row("fast single", "C", float(np.median(t_c)), max(e_c), None, n),
            _row("fast single", "u 1001", float(np.median(t_u)), None, max(e_u), n),
            _row("fast single", "C + u 1001", float(np.median(t_cu)), max(e_c), max(e_u), n)]


def _fast_vectorised(cases, refs, n_points):
    # A sweep: the cases first (their errors are measured), then random points in the
    # same box of (eta, y_m, ratio).
    rng = np.random.default_rng(0)
    m = n_points - len(cases)
    eta = np.concatenate(([c[0] for c in cases], rng.uniform(3.0, 9.0, m)))
    y_m = np.concatenate(([c[1] for c in cases], rng.uniform(0.90, 0.93, m)))
    ratio = np.concatenate(([c[2] for c in cases], -10.0 ** rng.uniform(-1.0, 2.0, m)))
    t0 = time.perf_counter()
    sol = solve_c(eta, y_m, ratio)
    t_c = time.perf_counter() - t0
    chunk = 1000
    t0 = time.perf_counter()
    u_first = None
    for i in range(0, n_points, chunk):
        s = slice(i, i + chunk)
        u = u_profile(Y, sol.C[s], eta[s], y_m[s], ratio=ratio[s])
        if i == 0:
            u_first = u[: len(cases)]
    t_u = time.perf_counter() - t0
    e_c = max(_c_error(sol.C[k], r[1]) for k, r in enumerate(refs))
    e_u = max(_u_error(u_first[k][CHECK], r[2]) for k, r in enumerate(refs))
    n = len(cases)
    return [_row("fast vectorised", "C", t_c / n_points, e_c, None, n, sweep_points=n_points),
            _row("fast vectorised", "u 1001", t_u / n_points, None, e_u, n,
                 sweep_points=n_points),
            _row("fast vectorised", "C + u 1001", (t_c + t_u) / n_points, e_c, e_u, n,
                 sweep_points=n_points)]


def _random_box(n):
    """n random points of the sweep box: eta 2-9, y_m 0.88-0.95, ratio -0.1..-1000."""
    rng = np.random.default_rng(11)
    return (rng.uniform(2.0, 9.0, n), rng.uniform(0.88, 0.95, n),
            -10.0 ** rng.uniform(-1.0, 3.0, n))


def _sweep_grid(quick):
    """A sweep's points: y_m x eta x ratio (ratio log-spaced), flattened in C order with
    the ratio fastest, as the sweep lays them out."""
    n_ym, n_eta, n_r = (4, 10, 50) if quick else (10, 50, 200)
    y_m, eta, ratio = np.meshgrid(np.linspace(0.88, 0.95, n_ym), np.linspace(2.0, 9.0, n_eta),
                                  -np.geomspace(0.1, 1000.0, n_r), indexing="ij")
    return eta.ravel(), y_m.ravel(), ratio.ravel()


def _chunked(fn, n, size):
    """``fn(slice)`` over consecutive chunks of ``size`` points, concatenated."""
    return np.concatenate([fn(slice(i, min(i + size, n))) for i in range(0, n, size)])


def _solve_chunked(eta, y_m, ratio, size):
    n = eta.size
    parts = [solve_c(eta[i:i + size], y_m[i:i + size], ratio[i:i + size])
             for i in range(0, n, size)]
    return {f: np.concatenate([getattr(p, f) for p in parts])
            for f in ("C", "roots", "n_roots", "status", "sensitivity", "ratio_limit")}


def _sweep_path(quick):
    """Rows of the sweep path: C and the 201-point u per point, on random points and on a
    sweep grid, with the errors at a few of their points and the bit check."""
    rows = []
    for label, (eta, y_m, ratio) in (("random", _random_box(2000 if quick else 10_000)),
                                     ("sweep grid", _sweep_grid(quick))):
        n = eta.size
        t0 = time.perf_counter()
        sol = _solve_chunked(eta, y_m, ratio, C_CHUNK)
        t_c = time.perf_counter() - t0
        other = _solve_chunked(eta, y_m, ratio, OTHER_CHUNK)
        c_same = all(sol[f].tobytes() == other[f].tobytes() for f in sol)
        C = sol["C"]

        def profile(s):
            return u_profile(SWEEP_Y, C[s], eta[s], y_m[s], ratio=ratio[s])

        t0 = time.perf_counter()
        u = _chunked(profile, n, U_CHUNK)
        t_u = time.perf_counter() - t0
        u_same = u.tobytes() == _chunked(profile, n, OTHER_CHUNK).tobytes()
        # Errors against the 40-digit reference at a few points spread over the set.
        valid = np.flatnonzero(sol["status"] == Status.VALID)
        check = valid[np.unique(np.linspace(0, valid.size - 1, 2 if quick else 6).astype(int))]
        e_c, e_u = [], []
        for k in check:
            c_ref = solve_c_mp(eta[k], y_m[k], ratio[k], dps=REFERENCE_DPS)
            u_ref = u_profile_mp(SWEEP_Y[SWEEP_CHECK], c_ref, eta[k], y_m[k],
                                 dps=REFERENCE_DPS, ratio=ratio[k])
            e_c.append(_c_error(C[k], c_ref))
            e_u.append(_u_error(u[k][SWEEP_CHECK], u_ref))
        extra = dict(sweep_points=n, bit_identical=bool(c_same and u_same))
        rows += [_row("fast sweep path", f"C ({label})", t_c / n, max(e_c), None, check.size,
                      bit_identical=c_same, sweep_points=n),
                 _row("fast sweep path", f"u 201 ({label})", t_u / n, None, max(e_u),
                      check.size, bit_identical=u_same, sweep_points=n),
                 _row("fast sweep path", f"C, u 201 ({label})", (t_c + t_u) / n, max(e_c),
                      max(e_u), check.size, **extra)]
    return rows


def _mpmath_path(method, dps, profile, cases, refs):
    t_c, t_u, e_c, e_u = [], [], [], []
    for (eta, y_m, ratio), (_, c_ref, u_ref) in zip(cases, refs):
        t0 = time.perf_counter()
        C = solve_c_mp(eta, y_m, ratio, dps=dps)
        t_c.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        u = profile(Y, C, eta, y_m, dps=dps, ratio=ratio)
        t_u.append(time.perf_counter() - t0)
        e_c.append(_c_error(C, c_ref)), e_u.append(_u_error(u[CHECK], u_ref))
    n = len(cases)
    tc, tu = float(np.median(t_c)), float(np.median(t_u))
    return [_row(method, "C", tc, max(e_c), None, n, dps=dps),
            _row(method, "u 1001", tu, None, max(e_u), n, dps=dps),
            _row(method, "C + u 1001", tc + tu, max(e_c), max(e_u), n, dps=dps)]


def run(quick=False):
    """Rows (dicts) of time per point and max relative error, one per path and quantity."""
    cases = QUICK_GRID if quick else GRID
    slow_cases = SLOW_CASES[:1] if quick else SLOW_CASES
    refs = [_reference(c) for c in cases]
    slow_refs = [refs[cases.index(c)] if c in cases else _reference(c) for c in slow_cases]
    rows = _fast_single(cases, refs, repeats=5 if quick else 20)
    rows += _fast_vectorised(cases, refs, 2000 if quick else 10000)
    rows += _sweep_path(quick)
    rows += _mpmath_path("meijer-g", 15, u_profile_meijerg, slow_cases, slow_refs)
    rows += _mpmath_path("mpmath", 30, u_profile_mp, slow_cases, slow_refs)
    by = {(r["method"], r["case"]): r for r in rows}
    slow = by[("meijer-g", "C + u 1001")]["time_per_solve_s"]
    for r in rows:
        if r["case"] == "C + u 1001":
            r["speedup_vs_meijerg"] = slow / r["time_per_solve_s"]
    return rows


def format_table(rows):
    head = (f"{'method':<16} {'case':<20} {'time/point':>12} {'max rel err':>12} "
            f"{'C err':>9} {'u/u(1) err':>10} {'cases':>5} {'x Meijer-G':>10} {'chunks':>7}")
    lines = [head, "-" * len(head)]
    for r in rows:
        t = r["time_per_solve_s"]
        t_txt = f"{t * 1e6:9.1f} us" if t < 1e-3 else (f"{t * 1e3:9.2f} ms" if t < 1 else
                                                       f"{t:10.2f} s")
        fmt = (lambda v: f"{v:.1e}" if v is not None else "-")
        sp = r.get("speedup_vs_meijerg")
        bits = {True: "same", False: "DIFFER"}.get(r.get("bit_identical"), "")
        lines.append(f"{r['method'] + (' dps=' + str(r['dps']) if 'dps' in r else ''):<16} "
                     f"{r['case']:<20} {t_txt:>12} {fmt(r['max_rel_error']):>12} "
                     f"{fmt(r['c_rel_error']):>9} {fmt(r['u_rel_error']):>10} "
                     f"{r['n_cases']:>5} {(f'{sp:.0f}' if sp else ''):>10} {bits:>7}")
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    t0 = time.perf_counter()
    rows = run(quick=quick)
    print(format_table(rows))
    by = {(r["method"], r["case"]): r for r in rows}
    fast = by[("fast single", "C + u 1001")]
    print(f"\nfast single C + 1001-point u: {fast['time_per_solve_s'] * 1e3:.3f} ms "
          f"(target < 0.3 ms), {fast['speedup_vs_meijerg']:.0f}x faster than Meijer-G "
          f"(target >= 5000x), max rel error {fast['max_rel_error']:.1e} (target <= 1e-13)")
    sweep = [r for r in rows if r["method"] == "fast sweep path"]
    if sweep:
        same = all(r["bit_identical"] for r in sweep)
        print("sweep path: " + ", ".join(f"{r['case']} {r['time_per_solve_s'] * 1e6:.1f} us"
                                         for r in sweep if not r["case"].startswith("C, u"))
              + f"; chunks of {C_CHUNK}/{U_CHUNK} and of {OTHER_CHUNK} give "
              + ("the same bits" if same else "DIFFERENT bits"))
    print(f"benchmark wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
