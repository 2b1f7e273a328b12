"""Regular mode: alpha* as eigen-parameter, p_c(1) = 0 (docs/bvp.md sections 2 and 6)."""

import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from granflow_cli.bvp import explicit_profile, solve_phi
from granflow_cli.bvp.guess import _explicit_deficit
from granflow_cli.bvp.regular import solve_regular
from granflow_cli.model import Status, phi_asymptotic

from .conftest import Y_GRID, dense_check_points, fits, pressure_from_phi

THETAS = (20.0, 25.0, 30.0)
SOLVERS = ("fast", "scipy")
L_STARS = (1e-3, 1e-2, 0.1, 1.0, 100.0)

# docs/bvp.md section 6: independent solves on the project's machines (not from this code).
ALPHA_C_L001 = {20.0: 1.307e-12, 25.0: 1.023e-9, 30.0: 2.093e-8}
#: E2 of docs/bvp.md section 6's table, per (theta, l*), quoted to 4 decimals: a solve
#: must round to it (within 5e-5, the quoting, plus 1e-5, the tol 1e-6 solve's change of
#: E2 between meshes; measured: within 4.9e-5 of every entry, the quoting itself).
L2_TABLE = {20.0: (0.0647, 0.0623, 0.0582, 0.0566, 0.0566),
            25.0: (0.1251, 0.1197, 0.1064, 0.1014, 0.1013),
            30.0: (0.1690, 0.1621, 0.1403, 0.1313, 0.1311)}


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("theta", THETAS)
@pytest.mark.parametrize("l_star", L_STARS)
def test_cold_start_converges_and_validates(solve_cache, theta, l_star, solver):
    sol = solve_cache(theta, l_star, solver=solver)
    assert sol.status == Status.VALID, sol.message
    phi_m, phi_b = fits(theta)
    assert np.all(np.isfinite(sol.phi))
    assert sol.phi[-1] == 0.0                               # phi(1) = 0
    assert np.all(sol.phi[:-1] > 0) and np.all(sol.phi < phi_m)
    assert np.all(np.diff(sol.phi) <= 0)                    # monotone decrease
    assert abs(sol.mass_error) < 1e-8                       # mean = phi_bar
    assert abs(sol.p_c_surface) < 1e-20                     # p_c(1) = 0 (regular)
    if solver == "scipy":
        assert sol.max_residual <= 1e-6                     # solve_bvp's own criterion
    else:
        # the fast solver's criterion: its a-posteriori bounds (docs/bvp.md section 10)
        assert sol.phi_error_bound <= 1e-6 and sol.alpha_star_error_bound <= 1e-6
    quoted = L2_TABLE[theta][L_STARS.index(l_star)]
    assert sol.l2_error == pytest.approx(quoted, abs=6e-5)
    assert sol.warnings == ()


@pytest.mark.parametrize("theta", THETAS)
def test_threshold_alpha_matches_independent_reference(solve_cache, theta):
    sol = solve_cache(theta, 0.01)
    # the reference is quoted to 4 digits
    assert sol.alpha_star == pytest.approx(ALPHA_C_L001[theta], rel=5e-4)


def test_convergence_under_refinement(solve_cache):
    # tol 1e-3, 1e-6, 1e-9 must agree with each other within the looser tolerance,
    # everywhere including inside the surface layer.
    sols = {tol: solve_cache(25.0, 0.01, tol) for tol in (1e-3, 1e-6, 1e-9)}
    for sol in sols.values():
        assert sol.status == Status.VALID, sol.message
    y = dense_check_points(sols[1e-9].surface_layer)
    fine = sols[1e-9].dense(y)
    for tol in (1e-3, 1e-6):
        assert np.max(np.abs(sols[tol].dense(y) - fine)) < tol
        assert sols[tol].alpha_star == pytest.approx(sols[1e-9].alpha_star, rel=10 * tol)
        assert sols[tol].l2_error == pytest.approx(sols[1e-9].l2_error, abs=tol)
    assert np.max(np.abs(sols[1e-6].dense(y) - fine)) < 1e-7  # measured ~1e-9


@pytest.mark.parametrize("alpha_factor", [0.1, 10.0])
@pytest.mark.parametrize("layer_scale", [0.2, 5.0])
def test_alpha_star_is_unique_under_perturbed_first_guesses(solve_cache, alpha_factor,
                                                            layer_scale):
    base = solve_cache(25.0, 0.01)
    phi_m, phi_b = fits(25.0)
    res, _, _ = solve_regular(phi_m, phi_b, 0.01, 1e-6, alpha_guess=alpha_factor * 1.2e-9,
                              layer_scale=layer_scale)
    assert res.status == 0
    assert np.exp(res.p[0]) == pytest.approx(base.alpha_star, rel=1e-6)


@pytest.mark.parametrize("theta", [15.0, 18.0])
def test_no_compressible_solution_below_18_deg(theta):
    sol = solve_phi(*fits(theta), 0.01, y=Y_GRID)
    assert sol.status == Status.NO_COMPRESSIBLE_SOLUTION
    assert "phi_bar" in sol.message and "no solve attempted" in sol.message
    assert sol.n_nodes == 0 and np.all(np.isnan(sol.phi))
    # also in fixed_alpha mode: the physics check comes before anything else
    sol = solve_phi(*fits(theta), 0.01, y=Y_GRID, mode="fixed_alpha", alpha_star=1e-9)
    assert sol.status == Status.NO_COMPRESSIBLE_SOLUTION


def test_large_l_star_depends_on_alpha_l2_only():
    # (1b) with l*^2 Pi' >> Pi: only alpha* l*^2 enters.  l* = 100 and 1000 must agree.
    phi_m, phi_b = fits(25.0)
    a, b = (solve_phi(phi_m, phi_b, l, y=Y_GRID, tol=1e-8) for l in (100.0, 1000.0))
    assert a.status == b.status == Status.VALID
    assert a.alpha_star * 100.0**2 == pytest.approx(b.alpha_star * 1000.0**2, rel=1e-4)
    y = dense_check_points(a.surface_layer)
    assert np.max(np.abs(a.dense(y) - b.dense(y))) < 1e-6
    # and l* = 1 is visibly not yet in that limit (2% in alpha* l*^2): the test can fail
    c = solve_phi(phi_m, phi_b, 1.0, y=Y_GRID, tol=1e-8)
    assert abs(c.alpha_star / (a.alpha_star * 1e4) - 1.0) > 1e-2


def test_small_l_star_approaches_explicit_solution():
    # l* -> 0: alpha* -> the alpha* of the explicit profile with the same mass, and the
    # profile -> the explicit one away from the base and surface layers.
    phi_m, phi_b = fits(25.0)
    from scipy.optimize import brentq
    ln_eb = brentq(lambda u: _explicit_deficit(np.exp(u), phi_m)[1] - (phi_m - phi_b),
                   np.log(1e-12), np.log(0.5 * phi_m), xtol=1e-14)
    alpha0 = _explicit_deficit(np.exp(ln_eb), phi_m)[0]
    errors, alpha_gaps = [], []
    for l_star in (1e-2, 1e-3, 1e-4):
        sol = solve_phi(phi_m, phi_b, l_star, y=Y_GRID, tol=1e-6)
        assert sol.status == Status.VALID, sol.message
        y = np.linspace(0.2, 0.9, 200)
        errors.append(np.max(np.abs(sol.dense(y) - explicit_profile(y, sol.alpha_star, phi_m))))
        alpha_gaps.append(abs(sol.alpha_star / alpha0 - 1.0))
    assert errors[2] < errors[1] < errors[0]
    assert alpha_gaps[2] < alpha_gaps[1] < alpha_gaps[0]
    assert alpha_gaps[2] < 0.02 and errors[2] < 1e-5


#: Median limit of the (1b) check per solver at tol 1e-9.  solve_bvp: measured 6.9e-9
#: (3519 nodes).  fast: measured 1.26e-7 on 1353 nodes, where phi itself is within 2e-11
#: of solve_bvp: the check differentiates the C1 cubic twice, and its phi'' is first order
#: between nodes, so it sees the coarser mesh; the limit leaves 2.4x over the measurement.
ODE_MEDIAN_LIMIT = {"scipy": 1e-7, "fast": 3e-7}


@pytest.mark.parametrize("solver", SOLVERS)
def test_ode_residual_evaluated_independently(solve_cache, solver):
    # Re-derive p_c = Pi(phi) - l*^2 Pi'(phi) phi'' from phi alone (phi'' by a 4th-order
    # finite difference of the returned continuous phi) and compare with the weight of the
    # grains above, int_y^1 phi dy (4a) with p_c(1) = 0, computed by adaptive quadrature.
    # Uses the tol 1e-9 solve: phi'' of the C1 cubic interpolant is first-order accurate
    # between nodes, so at tol 1e-6 this check measures ~3e-4 in the layer (phi itself is
    # then within 1e-9 of the reference).
    sol = solve_cache(25.0, 0.01, 1e-9, solver=solver)
    phi_m, l_star, alpha = fits(25.0)[0], 0.01, sol.alpha_star
    delta = sol.surface_layer
    s = np.concatenate((np.logspace(np.log10(delta) - 1.5, np.log10(0.05), 25),
                        np.linspace(0.1, 0.9, 10)))
    rel = []
    for si in s:
        p_from_phi = pressure_from_phi(lambda u: sol.dense(1.0 - u), si, phi_m, alpha, l_star)
        weight, _ = quad(lambda u: sol.dense(np.array([1.0 - u]))[0], 0.0, si,
                         points=[delta] if delta < si else None, epsabs=1e-14,
                         epsrel=1e-11, limit=200)
        rel.append(abs(p_from_phi / weight - 1.0))
    # Measured max: 2.7e-6 (scipy), 4.1e-6 (fast) at one point near s = delta/30, where
    # phi is nearly linear (phi'' -> 0) and the finite difference amplifies the
    # interpolant's 1e-12 error.  A wrong term in (1b) gives O(1).
    assert np.median(rel) < ODE_MEDIAN_LIMIT[solver]
    assert max(rel) < 1e-5


def test_mass_by_independent_quadrature(solve_cache):
    sol = solve_cache(30.0, 1e-3)
    phi_b = fits(30.0)[1]
    d = sol.surface_layer
    bulk, _ = quad(lambda y: sol.dense(np.array([y]))[0], 0.0, 1.0 - 50 * d,
                   epsabs=1e-13, limit=200)
    layer, _ = quad(lambda u: sol.dense(np.array([1.0 - u]))[0], 0.0, 50 * d,
                    points=[d], epsabs=1e-15, limit=200)
    assert bulk + layer == pytest.approx(phi_b, abs=1e-8)


def test_l2_error_matches_independent_quadrature(solve_cache):
    sol = solve_cache(20.0, 0.01)
    phi_m, phi_b = fits(20.0)
    y_m = (2 * phi_b - phi_m) / phi_m

    def sq(y):
        y = np.array([y])
        return float((sol.dense(y) - phi_asymptotic(y, phi_m, phi_b))[0] ** 2)

    d = sol.surface_layer
    parts = [quad(sq, a, b, limit=200, epsabs=1e-14)[0]
             for a, b in ((0, y_m), (y_m, 1 - 50 * d), (1 - 50 * d, 1))]
    norm = quad(lambda y: float(phi_asymptotic(np.array([y]), phi_m, phi_b)[0] ** 2),
                0, 1, points=[y_m])[0]
    assert sol.l2_error == pytest.approx(np.sqrt(sum(parts) / norm), rel=1e-6)


def test_solver_warnings_never_escape():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = solve_phi(*fits(30.0), 0.01, y=Y_GRID, tol=1e-3)
    assert isinstance(sol.warnings, tuple)


def test_surface_layer_matches_the_scaling_estimate(solve_cache):
    # docs/bvp.md sections 3 and 6: the layer is 0.93-0.94 times the estimate
    # (112 alpha* l*^2 / phi_max^4)^(1/3).  Measured here (tol 1e-6): 0.9364-0.9406, the
    # largest at 30 deg, l* = 1e-3; the bounds add 0.005, the half-value depth's change
    # between solver meshes at that tolerance.
    from granflow_cli.bvp import layer_thickness_estimate
    for theta in THETAS:
        for l_star in (1e-3, 1.0):
            sol = solve_cache(theta, l_star)
            est = layer_thickness_estimate(sol.alpha_star, l_star, fits(theta)[0])
            assert 0.931 < sol.surface_layer / est < 0.946, (theta, l_star)


def test_very_dilute_layer_returns_a_status_not_an_exception():
    # theta 59.5 deg with the fits: phi_bar < phi_max / 2 (y_m < 0); the first-guess bracket
    # once failed here with brentq's ValueError.  The solve must report, never raise.
    from granflow_cli.model import phi_bar as phi_bar_fit, phi_max as phi_max_fit
    sol = solve_phi(phi_max_fit(59.5), phi_bar_fit(59.5), 0.01, y=np.linspace(0, 1, 11))
    # the numerical phi needs no matching point: it is solved, and valid
    assert sol.status == Status.VALID, sol.message
    assert np.all((sol.phi[:-1] > 0) & (sol.phi[:-1] < phi_max_fit(59.5)))
    assert abs(sol.mass_error) < 1e-5
