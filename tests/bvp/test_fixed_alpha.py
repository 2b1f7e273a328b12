"""fixed_alpha mode above the threshold: the surface pressure p_c(1) = P > 0 (docs/bvp.md section 8).

Each solution is checked against physics that the solver does not use: (1b) rebuilt from
phi alone, (4a) by adaptive quadrature, an independent shooting integration from the base
with solve_ivp, the exact local solution at the surface, and refinement.
"""

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.special import erfcx

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.fixed import solve_given_pressure
from granflow_cli.model import Status

from .conftest import Y_GRID, fits, pressure_from_phi


@pytest.fixture(scope="module")
def fixed_cache(solve_cache):
    """Module cache of fixed_alpha solves keyed by (theta, l*, alpha*/alpha*_c, tol)."""
    cache = {}

    def get(theta, l_star, factor, tol=1e-6):
        key = (theta, l_star, factor, tol)
        if key not in cache:
            alpha_c = solve_cache(theta, l_star, tol).alpha_star
            cache[key] = solve_phi(*fits(theta), l_star, y=Y_GRID, mode="fixed_alpha",
                                   alpha_star=factor * alpha_c, tol=tol)
        return cache[key]

    return get


def _pressure(sol, y):
    return sol.dense.evaluate(np.atleast_1d(np.asarray(y, float)))[2]


# The grid the previous direct formulation (unknown ln P at given alpha*) failed on in
# 27 of 36 cases; every one must now converge and validate.
@pytest.mark.parametrize("theta", (20.0, 25.0, 30.0))
@pytest.mark.parametrize("l_star", (0.01, 1.0))
@pytest.mark.parametrize("factor", (1.0001, 1.01, 1.1, 2.0, 10.0, 100.0))
def test_above_threshold_converges_and_carries_surface_pressure(fixed_cache, theta, l_star,
                                                                 factor):
    phi_m, phi_b = fits(theta)
    sol = fixed_cache(theta, l_star, factor)
    assert sol.status == Status.VALID, sol.message
    assert sol.p_c_surface > 0.0 and np.isinf(sol.surface_slope)
    # (4a): the base carries the grains and the surface pressure
    assert _pressure(sol, 0.0)[0] == pytest.approx(phi_b + sol.p_c_surface, rel=1e-6)
    assert _pressure(sol, 1.0)[0] == pytest.approx(sol.p_c_surface, rel=1e-12)
    assert abs(sol.mass_error) < 1e-8
    # the profile solves the problem at the given alpha*, within tol
    assert abs(np.log(sol.dense.alpha_star / sol.alpha_star)) <= sol.tol
    assert np.all(np.diff(sol.phi) <= 1e-12) and sol.phi[-1] == 0.0
    assert np.all(sol.phi[:-1] > 0.0) and np.all(sol.phi < phi_m)


@pytest.mark.parametrize("l_star", (1e-3, 100.0))
@pytest.mark.parametrize("factor", (1e3, 1e4))
def test_large_surface_pressure_converges(fixed_cache, l_star, factor):
    # P of 60-2500: the mass above is 3e-4 of p_c, the case that needed the mass M (not
    # ln p_c) as the state
    sol = fixed_cache(25.0, l_star, factor)
    assert sol.status == Status.VALID, sol.message
    assert sol.p_c_surface > 50.0
    assert abs(sol.mass_error) < 1e-8


def test_surface_pressure_increases_with_alpha_star(fixed_cache):
    factors = (1.0001, 1.01, 1.1, 2.0, 10.0, 100.0)
    pressures = [fixed_cache(25.0, 0.01, f).p_c_surface for f in factors]
    assert np.all(np.diff(pressures) > 0.0)
    # and it vanishes at the threshold: alpha*/alpha*_c - 1 = 1e-4 needs P ~ 1e-8
    assert pressures[0] < 1e-6


def test_threshold_band_returns_the_regular_solution(fixed_cache, solve_cache):
    # within 10 tol of alpha*_c the problem cannot tell alpha* from alpha*_c
    reg = solve_cache(25.0, 0.01)
    sol = fixed_cache(25.0, 0.01, 1.0 + 5e-6)
    assert sol.status == Status.VALID and abs(sol.p_c_surface) < 1e-20
    np.testing.assert_array_equal(sol.phi, reg.phi)


def test_ode_residual_evaluated_independently(fixed_cache):
    # (1b) rebuilt from phi alone (phi'' by a 4th-order finite difference of the returned
    # continuous phi) against p_c = P + int_y^1 phi dy (4a) by adaptive quadrature.  phi
    # is evaluated at s = 1 - y directly (``states_t``): 1 - s in float64 would quantise a
    # stencil of width 1e-11 near the surface.
    sol = fixed_cache(25.0, 0.01, 2.0, 1e-9)
    assert sol.status == Status.VALID, sol.message
    phi_m, l_star, alpha = fits(25.0)[0], 0.01, sol.dense.alpha_star
    big_p = sol.p_c_surface

    def phi_at(s):
        return sol.dense.states_t(np.log(np.asarray(s, float)))[0]

    s = np.concatenate((np.logspace(-9, np.log10(0.05), 30), np.linspace(0.1, 0.9, 9)))
    rel = []
    s0 = sol.s_truncation
    for si in s:
        p_from_phi = pressure_from_phi(phi_at, si, phi_m, alpha, l_star)       # (1b)
        weight, _ = quad(lambda u: phi_at(u)[()], s0, si, epsabs=1e-15, epsrel=1e-11,
                         limit=200)
        weight += phi_at(s0)[()] * s0 / 2.0                       # linear above s0
        rel.append(abs(p_from_phi / (big_p + weight) - 1.0))    # (4a), p_c(1) = P
    # A wrong sign or factor of the surface-pressure term gives O(1).
    assert np.median(rel) < 1e-7
    assert max(rel) < 1e-5


def test_independent_shooting_from_the_base(fixed_cache):
    # Integrate (1b) + (4a) upwards from the base with solve_ivp (DOP853, rtol 1e-12) from
    # the solution's phi(0), phi'(0) = 0, p_c(0) = phi_bar + P.  At l* = 1 the initial-value
    # problem is only mildly unstable, so the shot must follow the BVP solution and arrive
    # with p_c = P where phi vanishes.
    theta, l_star = 30.0, 1.0
    sol = fixed_cache(theta, l_star, 2.0, 1e-9)
    assert sol.status == Status.VALID, sol.message
    phi_m, phi_b = fits(theta)
    alpha, big_p = sol.dense.alpha_star, sol.p_c_surface

    def rhs(y, state):
        phi, dphi, p_c = state
        e = phi_m - phi
        pi = alpha * phi**2 / e**5
        dpi = alpha * phi * (2 * phi_m + 3 * phi) / e**6
        return [dphi, (pi - p_c) / (l_star**2 * dpi), -phi]

    y_check = np.array([0.25, 0.5, 0.75, 0.9, 0.99])
    start = [float(sol.dense(np.array([0.0]))[0]), 0.0, phi_b + big_p]
    shot = solve_ivp(rhs, (0.0, 0.99), start, method="DOP853", rtol=1e-12, atol=1e-14,
                     t_eval=y_check)
    assert shot.success
    np.testing.assert_allclose(shot.y[0], sol.dense(y_check), rtol=1e-6)
    np.testing.assert_allclose(shot.y[2], _pressure(sol, y_check), rtol=1e-7)


def test_surface_is_the_exact_local_solution(fixed_cache):
    # Near the surface p_c ~ P and (1b) is phi phi'' = -K.  Its exact solution with
    # phi(1) = 0 is s = phi sqrt(pi/2K) erfcx(phi_s/sqrt(2K)) (phi ~ s sqrt(2K ln(1/s))).
    # The solver imposes it only at the truncation s0; above s0 the returned profile must
    # follow it (to the variation of K with phi), and not the regular linear s = phi/phi_s.
    theta, l_star = 25.0, 0.01
    phi_m = fits(theta)[0]
    for factor in (1.1, 10.0):
        sol = fixed_cache(theta, l_star, factor)
        alpha = sol.dense.alpha_star
        for s in sol.s_truncation * np.array([3.0, 10.0]):
            phi, dphi_dy, p_c = (v[0] for v in sol.dense.evaluate(np.array([1.0 - s])))
            slope = -dphi_dy
            e = phi_m - phi
            den = l_star**2 * (2.0 * phi_m + 3.0 * phi)
            k = p_c * e**6 / (alpha * den) - phi**2 * e / den
            exact = phi * np.sqrt(np.pi / (2.0 * k)) * erfcx(slope / np.sqrt(2.0 * k))
            # measured: 1.6e-4 at 3 s0, 6e-4 at 10 s0; the linear law misses by 8-11 %
            assert abs(exact / s - 1.0) < 2e-3
            assert abs(phi / slope / s - 1.0) > 0.05


def test_convergence_under_refinement(fixed_cache):
    # Well-conditioned point (d ln P / d ln alpha* ~ 3): tol 1e-3, 1e-6, 1e-9 agree within
    # the looser tolerance, in phi (including inside the surface layer) and in P.
    sols = {tol: fixed_cache(25.0, 0.01, 2.0, tol) for tol in (1e-3, 1e-6, 1e-9)}
    assert all(s.status == Status.VALID for s in sols.values())
    ref = sols[1e-9]
    assert 1.0 < ref.p_c_surface_condition < 10.0
    layer = ref.surface_layer
    y = np.sort(np.concatenate((np.linspace(0.0, 0.999, 1000),
                                1.0 - np.logspace(np.log10(layer) - 3.0, -1.0, 400))))
    for tol in (1e-3, 1e-6):
        assert np.max(np.abs(sols[tol].dense(y) - ref.dense(y))) < tol
        kappa = ref.p_c_surface_condition
        assert abs(sols[tol].p_c_surface / ref.p_c_surface - 1.0) < kappa * tol


def test_near_threshold_is_reported_ill_conditioned(fixed_cache):
    # alpha*/alpha*_c - 1 = 1e-3: P changes by ~1e3 times any relative change of alpha*
    sol = fixed_cache(25.0, 0.01, 1.001)
    assert sol.status == Status.VALID
    assert sol.p_c_surface_condition > 300.0
    assert "d ln P / d ln alpha*" in sol.message


def test_large_l_star_depends_on_alpha_l2_only(solve_cache):
    # (1b) with l* -> infinity at fixed alpha* l*^2: Pi itself is negligible against the
    # gradient term except where phi is within ~alpha*^(1/5) of phi_max.
    phi_m, phi_b = fits(25.0)
    alpha_l2 = 40.0 * solve_cache(25.0, 100.0).alpha_star * 100.0**2
    sols = [solve_phi(phi_m, phi_b, l_star, y=Y_GRID, mode="fixed_alpha",
                      alpha_star=alpha_l2 / l_star**2) for l_star in (100.0, 1000.0)]
    assert all(s.status == Status.VALID for s in sols)
    assert sols[1].p_c_surface == pytest.approx(sols[0].p_c_surface, rel=1e-3)
    np.testing.assert_allclose(sols[1].phi, sols[0].phi, atol=1e-5)


def test_family_member_is_the_regular_solution_as_pressure_vanishes(solve_cache):
    # P -> 0 in the family solve (P given, alpha* solved for) recovers alpha*_c
    reg = solve_cache(30.0, 1.0)
    res, _, _ = solve_given_pressure(*fits(30.0), 1.0, 1e-12, reg.dense.sol,
                                     np.log(reg.alpha_star), reg.surface_layer, 1e-6)
    assert res.status == 0
    assert np.exp(res.p[0]) == pytest.approx(reg.alpha_star, rel=1e-5)


@pytest.mark.parametrize("first_pressure", (1e-7, 1e-2))
def test_surface_pressure_is_unique_from_other_starts(fixed_cache, monkeypatch,
                                                      first_pressure):
    # the search started elsewhere in P lands on the same P (h(ln P) is monotone)
    from granflow_cli.bvp import fixed

    ref = fixed_cache(25.0, 0.01, 10.0)
    monkeypatch.setattr(fixed, "FIRST_PRESSURE", first_pressure)
    alpha_c = ref.alpha_star_threshold
    sol = solve_phi(*fits(25.0), 0.01, y=Y_GRID, mode="fixed_alpha",
                    alpha_star=10.0 * alpha_c)
    assert sol.status == Status.VALID, sol.message
    kappa = ref.p_c_surface_condition
    assert sol.p_c_surface == pytest.approx(ref.p_c_surface, rel=3 * kappa * ref.tol)
    np.testing.assert_allclose(sol.phi, ref.phi, atol=1e-6)


def test_convergence_grid_benchmark_counts_what_it_solves():
    # the command behind docs/bvp.md section 8's table, on a tiny grid: one above the
    # threshold, one inside the 10 tol band (the regular solution, still valid)
    from granflow_cli.bench.bvp import fixed_alpha_grid

    ok, n, median, worst, (p_lo, p_hi), failures = fixed_alpha_grid(
        (25.0,), (0.01,), (1.0 + 1e-7, 2.0))
    assert (ok, n, failures) == (2, 2, [])
    assert 0.0 < median <= worst
    assert p_lo < 1e-20 and p_hi == pytest.approx(0.1148, rel=1e-3)
