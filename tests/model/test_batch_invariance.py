"""Every point's C and u(y) depend on that point's inputs only, bit for bit.

A sweep evaluates its points in chunks whose size and position depend on ``chunk_size``,
the scheduler and the shards; the threads of BLAS depend on the machine and the scheduler
(a dask worker runs with one BLAS thread).  None of that may change a single bit of a
result: these tests compare the raw bytes of the arrays (NaN included), not values to a
tolerance.
"""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from granflow_cli.model.ratio import log_ratio_of_c, ratio_of_c, solve_c
from granflow_cli.model.velocity import u_normalized, u_profile, velocity_coefficients

Y = np.linspace(0.0, 1.0, 201)
#: Sub-batch sizes: one point, small odd batches, and chunk_size = 1234 (a size that divides no other).
SIZES = (1, 2, 7, 64, 1234)

#: Hard cases mixed into the batch: very negative ratios (C ~ 800, panel level 10), the steep
#: crossing (eta 12, y_m 0.85), two roots (eta 9, y_m 0.9, ratio 0.3; eta L above pi),
#: eta L near pi, a small y_m, y_m on the grid, no root, and invalid points.
HARD = [(3.0, 0.9, -1e300), (3.0, 0.9, -1e12), (12.0, 0.85, -1.0), (9.0, 0.9, 0.3),
        (50.0, 0.9, -0.45), (3.1 / 0.1, 0.9, -1.0), (5.0, 0.6, -10.0), (7.3, 0.9, -1.0),
        (3.0, 0.9, -0.05), (3.0, 1.0, -1.0), (0.0, 0.9, -1.0), (3.0, 0.9, np.nan),
        (9.0, 0.93, -100.0)]


def _points(n_random=1500, seed=11):
    """A sweep-grid slice (ratio fastest, as the sweep flattens it), random points of
    the sweep box (eta 2-9, y_m 0.88-0.95, ratio -0.1..-1000), random points of a wide
    box (eta 0.5-60, y_m 0.3-0.99, |ratio| 1e-2..1e12, both signs: folds, several roots,
    steep crossings) and the hard cases."""
    ym, eta, ratio = np.meshgrid([0.88, 0.9125], np.linspace(2.0, 9.0, 5),
                                 -np.geomspace(0.1, 1000.0, 40), indexing="ij")
    rng = np.random.default_rng(seed)
    n_wide = n_random // 5
    hard = np.array(HARD).T
    eta = np.concatenate((eta.ravel(), rng.uniform(2.0, 9.0, n_random),
                          rng.uniform(0.5, 60.0, n_wide), hard[0]))
    y_m = np.concatenate((ym.ravel(), rng.uniform(0.88, 0.95, n_random),
                          rng.uniform(0.3, 0.99, n_wide), hard[1]))
    ratio = np.concatenate((ratio.ravel(), -10.0 ** rng.uniform(-1.0, 3.0, n_random),
                            -10.0 ** rng.uniform(-2.0, 12.0, n_wide)
                            * rng.choice([1.0, 1.0, 1.0, -1.0], n_wide), hard[2]))
    return eta, y_m, ratio


def _same_bits(a, b):
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _n_differing(a, b):
    return int((a.view(np.uint64) != b.view(np.uint64)).sum())


def _in_batches(fn, n, size, order=None):
    """``fn(index)`` on consecutive sub-batches of ``order`` (default 0..n-1), put back in
    the order of the points."""
    order = np.arange(n) if order is None else order
    parts = [fn(order[i:i + size]) for i in range(0, n, size)]
    out = np.concatenate(parts)
    back = np.empty_like(out)
    back[order] = out
    return back


FIELDS = ("C", "roots", "n_roots", "status", "sensitivity", "ratio_limit")


@pytest.fixture(scope="module")
def points():
    eta, y_m, ratio = _points()
    sol = solve_c(eta, y_m, ratio)
    return eta, y_m, ratio, sol


def test_solve_c_does_not_depend_on_the_batch(points):
    # The scan is shared between the points of a batch with the same (eta, y_m): in
    # batches of one nothing is shared, and the bits must not change.  (Batches of one
    # and two on every 3rd point: the array path's overhead per call is large.)
    eta, y_m, ratio, whole = points
    n = eta.size
    rng = np.random.default_rng(3)
    for size, order in [(s, None) for s in SIZES] + [(n, rng.permutation(n)),
                                                     (97, rng.permutation(n))]:
        if order is None:
            order = np.arange(n) if size > 2 else np.arange(0, n, 3)
        got = {field: np.empty_like(getattr(whole, field)) for field in FIELDS}
        for lo in range(0, order.size, size):
            i = order[lo:lo + size]
            sol = solve_c(eta[i], y_m[i], ratio[i])
            for field in FIELDS:
                got[field][i] = getattr(sol, field)
        for field in FIELDS:
            assert _same_bits(got[field][order], getattr(whole, field)[order]), (size, field)


def test_solve_c_of_one_point_is_the_array_result(points):
    # The scalar path (0-d inputs, no numpy overhead) gives the bits of the array path.
    eta, y_m, ratio, whole = points
    for i in range(0, eta.size, 7):
        one = solve_c(eta[i], y_m[i], ratio[i])
        for field in FIELDS:
            assert _same_bits(getattr(one, field), getattr(whole, field)[i]), (i, field)


@pytest.mark.parametrize("with_ratio", [True, False])
def test_u_profile_does_not_depend_on_the_batch(points, with_ratio):
    eta, y_m, ratio, sol = points
    C = sol.C
    n = eta.size
    g = -1.0 - np.arange(n) % 3  # a per-point gamma_s' (the sweep's fixed gamma_b does that)

    def profile(i):
        return u_profile(Y, C[i], eta[i], y_m[i], gamma_s_prime=g[i],
                         ratio=ratio[i] if with_ratio else None)

    whole = profile(np.arange(n))
    assert np.isfinite(whole).all(axis=1).sum() > 0.9 * n
    whole_norm = u_normalized(whole)
    rng = np.random.default_rng(5)
    for size, order in [(s, None) for s in SIZES] + [(n, rng.permutation(n)),
                                                     (333, rng.permutation(n))]:
        got = _in_batches(profile, n, size, order)
        assert _same_bits(got, whole), (size, _n_differing(got, whole))
        assert _same_bits(u_normalized(got), whole_norm), size


def test_u_profile_of_one_point_is_the_array_result(points):
    # The single-point path (float inputs) gives the bits of a one-element array, on the
    # sweep grid and on grids with y_m on a grid point or with few points.
    eta, y_m, ratio, sol = points
    for y in (Y, np.linspace(0.0, 1.0, 1001), np.array([0.0, 0.3, 0.9, 1.0])):
        for i in range(0, eta.size, 11):
            if not np.isfinite(sol.C[i]):
                continue
            for r in (ratio[i], None):
                one = u_profile(y, float(sol.C[i]), eta[i], y_m[i], ratio=r)
                arr = u_profile(y, sol.C[i:i + 1], eta[i:i + 1], y_m[i:i + 1],
                                ratio=None if r is None else ratio[i:i + 1])
                assert _same_bits(one, arr[0]), (i, r, y.size, _n_differing(one, arr[0]))


def test_u_profile_does_not_depend_on_the_order_of_levels():
    # Points of very different C (panel levels 1 to 10) in one batch, in any order.
    C = np.array([0.5, 3.0, 40.0, 800.0, 7.0, 0.01])
    eta = np.array([3.0, 7.3, 9.0, 3.0, 5.0, 3.0])
    y_m = np.array([0.9, 0.92, 0.93, 0.9, 0.6, 0.95])
    whole = u_profile(Y, C, eta, y_m)
    for perm in ([5, 4, 3, 2, 1, 0], [3, 0, 4, 1, 5, 2]):
        assert _same_bits(u_profile(Y, C[perm], eta[perm], y_m[perm]), whole[perm])
    for i in range(C.size):
        assert _same_bits(u_profile(Y, C[i:i + 1], eta[i:i + 1], y_m[i:i + 1])[0], whole[i])


def test_the_other_model_functions_do_not_depend_on_the_batch(points):
    eta, y_m, ratio, sol = points
    C = np.where(np.isfinite(sol.C), sol.C, 1.0)
    whole = {"R": ratio_of_c(C, eta, y_m), "lnR": log_ratio_of_c(C, eta, y_m),
             "coef": velocity_coefficients(C, eta, y_m, ratio=ratio),
             "coef_c": velocity_coefficients(C, eta, y_m)}
    for i in range(0, eta.size, 13):
        s = slice(i, i + 1)
        assert _same_bits(ratio_of_c(C[s], eta[s], y_m[s]), whole["R"][s])
        for got, ref in zip(log_ratio_of_c(C[s], eta[s], y_m[s]), whole["lnR"]):
            assert _same_bits(got, ref[s])
        for got, ref in zip(velocity_coefficients(C[s], eta[s], y_m[s], ratio=ratio[s]),
                            whole["coef"]):
            assert _same_bits(got, ref[s])
        for got, ref in zip(velocity_coefficients(C[s], eta[s], y_m[s]), whole["coef_c"]):
            assert _same_bits(got, ref[s])


_CHILD = textwrap.dedent("""
    import hashlib, sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from model.test_batch_invariance import _points
    from granflow_cli.model.ratio import solve_c
    from granflow_cli.model.velocity import u_profile
    eta, y_m, ratio = _points(n_random=2000, seed=1)
    sol = solve_c(eta, y_m, ratio)
    h = hashlib.sha256(sol.C.tobytes() + sol.sensitivity.tobytes())
    for y in (np.linspace(0.0, 1.0, 201), np.linspace(0.0, 1.0, 1001)):
        h.update(u_profile(y, sol.C, eta, y_m, ratio=ratio).tobytes())
    print(h.hexdigest())
""")


def test_results_do_not_depend_on_the_blas_thread_count():
    # threadpoolctl is not a dependency: the thread count is set for a child process, as a
    # dask worker (one BLAS thread) or a laptop (all cores) would have it.
    tests = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    code = _CHILD.format(tests=tests)
    digests = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads,
                   MKL_NUM_THREADS=threads)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=300, check=True)
        digests.append(out.stdout.strip())
    assert len(set(digests)) == 1, digests
