"""The float64 fast path (model/ratio.py, model/velocity.py) against the mpmath reference.

The reference C is found independently (a float64 sign scan to bracket, Anderson refinement
at 40 digits, the largest root as in ``solve_c``), not started from the fast C; the
reference profile is the closed form at 40 digits (model/reference.py).  Tolerances are the
issue's: C and u/u(1) to 1e-12 relative, pointwise for every y > 0.
"""

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granflow_cli.model.ratio import ratio_of_c, solve_c
from granflow_cli.model.reference import (c_scan_bound, ratio_of_c_mp, roots_c_mp, solve_c_mp,
                                          u_profile_mp)
from granflow_cli.model.status import Status, is_usable
from granflow_cli.model.velocity import u_normalized, u_profile, velocity_coefficients

RTOL = 1e-12
Y = np.linspace(0.0, 1.0, 21)

GRID = [(eta, y_m, ratio) for eta in (3.0, 7.3, 9.0) for y_m in (0.90, 0.92, 0.93)
        for ratio in (-0.1, -1.0, -10.0, -100.0)]


def _rel(a, b):
    return abs(float((mp.mpf(float(a)) - b) / b))


def _profile_error(u_fast, u_ref):
    """Largest pointwise relative difference of u/u(1) over y > 0, and |u_fast(0)|/|u(1)|."""
    n_fast, n_ref = u_normalized(u_fast), u_ref / u_ref[-1]
    return (np.max(np.abs(n_fast[1:] - n_ref[1:]) / np.abs(n_ref[1:])),
            abs(u_fast[0] / u_fast[-1]))


def _check_point(eta, y_m, ratio, y=Y):
    sol = solve_c(eta, y_m, ratio)
    assert sol.status == Status.VALID, (eta, y_m, ratio, int(sol.status))
    c_ref = solve_c_mp(eta, y_m, ratio, dps=40)
    assert _rel(sol.C, c_ref) <= RTOL, (eta, y_m, ratio, float(sol.C), float(c_ref))
    u_ref = u_profile_mp(y, c_ref, eta, y_m, dps=40, ratio=ratio)
    for kwargs in ({"ratio": ratio}, {}):  # c1 from the base condition, and from C alone
        err, u0 = _profile_error(u_profile(y, sol.C, eta, y_m, **kwargs), u_ref)
        assert err <= RTOL and u0 <= RTOL, (eta, y_m, ratio, kwargs, err, u0)


@pytest.mark.parametrize("eta, y_m, ratio", GRID)
def test_c_and_normalised_profile_on_the_issue_grid(eta, y_m, ratio):
    _check_point(eta, y_m, ratio)


@settings(max_examples=10, deadline=None)
@given(eta=st.floats(2.0, 10.0), y_m=st.floats(0.88, 0.96),
       log_ratio=st.floats(-1.0, 3.0))
def test_c_and_normalised_profile_on_random_points(eta, y_m, log_ratio):
    # eta (1 - y_m) <= 1.2 and |ratio| <= 1e3: away from the steep crossings and eta L ~ pi,
    # where docs/model.md section 5 says C has fewer digits; those have their own tests below.
    _check_point(eta, y_m, -10.0**log_ratio, y=np.linspace(0.0, 1.0, 11))


def _largest_term_of_13(C, eta, y_m):
    """Largest of the four products summed in (13): float64 R(C) cannot beat eps times it."""
    from granflow_cli.model.reference import _bessel_mp, _outer_terms_mp
    with mp.workdps(30):
        wg, dg = _outer_terms_mp(eta, y_m)
        cs = mp.mpf(C) * mp.exp(-5 * mp.mpf(y_m) / 2)
        i0c, _, k0c, _ = _bessel_mp(C)
        i0s, i1s, k0s, k1s = _bessel_mp(cs)
        return float(max(abs(wg * cs * i0c * k1s), abs(wg * cs * i1s * k0c),
                         abs(0.4 * dg * i0s * k0c), abs(0.4 * dg * i0c * k0s)))


def test_ratio_of_c_matches_the_reference():
    rng = np.random.default_rng(7)
    for _ in range(12):
        C, eta, y_m = rng.uniform(0.05, 40), rng.uniform(1, 12), rng.uniform(0.85, 0.97)
        r_ref = float(ratio_of_c_mp(C, eta, y_m, dps=40))
        scale = max(abs(r_ref), _largest_term_of_13(C, eta, y_m))
        assert abs(float(ratio_of_c(C, eta, y_m)) - r_ref) <= 1e-13 * scale, (C, eta, y_m)


def test_velocity_coefficients_match_the_reference():
    from granflow_cli.model.reference import velocity_coefficients_mp
    for eta, y_m, ratio in GRID[::5]:
        C = float(solve_c(eta, y_m, ratio).C)
        c_ref = velocity_coefficients_mp(C, eta, y_m, -1, dps=40, ratio=ratio)
        fast = velocity_coefficients(C, eta, y_m, -1.0, ratio=ratio)
        for a, b in zip(fast, c_ref):
            assert _rel(a, b) <= 1e-12, (eta, y_m, ratio, float(a), float(b))


@pytest.mark.parametrize("ratio", [-1e12, -1e300])
def test_c_at_very_negative_ratios(ratio):
    # docs/model.md section 5: C ~ ln|R| / (1 - e^{-5 y_m/2}); about 777 at -1e300 (I0 overflows past 700).
    sol = solve_c(7.3, 0.9, ratio)
    assert sol.status == Status.VALID
    c_ref = solve_c_mp(7.3, 0.9, ratio, dps=40)
    assert _rel(sol.C, c_ref) <= RTOL, (float(sol.C), float(c_ref))


# -1e300 runs in CI: 1.3 s of mpmath reference (under the 10 s a check may take there)
@pytest.mark.parametrize("ratio", [-1e12, -1e300])
def test_profile_at_huge_negative_ratio(ratio):
    y = np.linspace(0.0, 1.0, 11)
    sol = solve_c(7.3, 0.9, ratio)
    u_ref = u_profile_mp(y, solve_c_mp(7.3, 0.9, ratio, dps=40), 7.3, 0.9, ratio=ratio)
    err, u0 = _profile_error(u_profile(y, sol.C, 7.3, 0.9, ratio=ratio), u_ref)
    assert err <= RTOL and u0 <= RTOL, (err, u0)


HARD = [
    (9.0, 0.90, 0.3),  # a positive ratio with two roots (3.5 and 6.5)
    (5.0, 1 - 1e-9, -1.0),  # y_m -> 1: Dg cancels in float64 without its series
    (25.0, 0.90, -1.0),  # eta L = 2.5: the root runs to C = 160, dR/dC ~ 1e62
    (12.0, 0.85, -10.0),  # the steep crossing of docs/model.md section 5 near C = 27.77
    (30.0, 0.90, -1.0),  # eta L = 3.0: C = 832 (3.1 s of mpmath roots: runs in CI)
]


@pytest.mark.parametrize("eta, y_m, ratio", HARD)
def test_every_root_and_the_profile_at_hard_cases(eta, y_m, ratio):
    sol = solve_c(eta, y_m, ratio)
    assert is_usable(sol.status)
    c_max = c_scan_bound(eta, y_m, ratio)
    ref = roots_c_mp(eta, y_m, ratio, c_max, dps=40, n_scan=int(20 * c_max))
    fast = [float(r) for r in sol.roots[: int(sol.n_roots)]]
    assert len(fast) == len(ref), (list(fast), ref)
    for a, b in zip(fast, ref):
        assert _rel(a, b) <= RTOL, (float(a), float(b))
    y = np.linspace(0.0, 1.0, 11)
    u_ref = u_profile_mp(y, ref[-1], eta, y_m, dps=40, ratio=ratio)
    err, u0 = _profile_error(u_profile(y, sol.C, eta, y_m, ratio=ratio), u_ref)
    assert err <= RTOL and u0 <= RTOL, (err, u0)


def test_no_root_beyond_the_small_c_limit_agrees():
    # eta 3, y_m 0.9: R0 = -0.0717; R = -0.05 lies beyond it.
    sol = solve_c(3.0, 0.9, -0.05)
    assert sol.status == Status.NO_ROOT and np.isnan(sol.C)
    assert roots_c_mp(3.0, 0.9, -0.05, c_max=c_scan_bound(3.0, 0.9, -0.05), dps=30) == []
