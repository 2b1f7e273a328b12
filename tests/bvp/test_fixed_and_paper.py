"""fixed_alpha mode (threshold alpha*_c) and the paper's method (baseline, never status 0)."""

import numpy as np
import pytest

from granflow_cli.bvp import solve_phi
from granflow_cli.model import Status

from .conftest import Y_GRID, fits


def test_below_threshold_is_flagged_with_the_threshold(solve_cache):
    alpha_c = solve_cache(25.0, 0.01).alpha_star
    sol = solve_phi(*fits(25.0), 0.01, y=Y_GRID, mode="fixed_alpha", alpha_star=0.5 * alpha_c)
    assert sol.status == Status.BVP_BELOW_THRESHOLD
    assert f"{alpha_c:.6g}" in sol.message
    assert sol.alpha_star_threshold == pytest.approx(alpha_c, rel=1e-6)
    assert np.all(np.isnan(sol.phi))


def test_at_threshold_is_the_regular_solution(solve_cache):
    reg = solve_cache(25.0, 0.01)
    sol = solve_phi(*fits(25.0), 0.01, y=Y_GRID, mode="fixed_alpha", alpha_star=reg.alpha_star)
    assert sol.status == Status.VALID
    assert sol.mode == "fixed_alpha" and abs(sol.p_c_surface) < 1e-20
    np.testing.assert_allclose(sol.phi, reg.phi, atol=1e-8)


def test_above_threshold_carries_surface_pressure(solve_cache):
    # A case where the above-threshold solve converges (30 deg, l* = 1, 2 alpha*_c):
    # p_c(1) = P > 0, the base pressure is phi_bar + P (4a), and the mass holds.
    phi_m, phi_b = fits(30.0)
    alpha_c = solve_cache(30.0, 1.0).alpha_star
    sol = solve_phi(phi_m, phi_b, 1.0, y=Y_GRID, mode="fixed_alpha", alpha_star=2 * alpha_c)
    assert sol.status == Status.VALID, sol.message
    assert sol.p_c_surface > 1e-3
    p_base = sol.dense.evaluate(np.array([0.0]))[2][0]
    assert p_base == pytest.approx(phi_b + sol.p_c_surface, rel=1e-6)
    assert abs(sol.mass_error) < 1e-8
    assert np.isinf(sol.surface_slope)
    # larger alpha* needs a larger surface pressure to hold the same mass
    more = solve_phi(phi_m, phi_b, 1.0, y=Y_GRID, mode="fixed_alpha", alpha_star=10 * alpha_c)
    assert more.status == Status.VALID and more.p_c_surface > sol.p_c_surface


def test_above_threshold_failure_is_an_honest_status(solve_cache):
    # 25 deg, l* = 1, 2 alpha*_c: the above-threshold solve does not converge (docs/bvp.md);
    # it must say so, and return no numbers.
    alpha_c = solve_cache(25.0, 1.0).alpha_star
    sol = solve_phi(*fits(25.0), 1.0, y=Y_GRID, mode="fixed_alpha", alpha_star=2 * alpha_c)
    if sol.status == Status.VALID:   # if a future change makes it converge, it must validate
        assert sol.p_c_surface > 0 and abs(sol.mass_error) < 1e-8
    else:
        assert sol.status == Status.BVP_NOT_CONVERGED
        assert "solve_bvp status" in sol.message
        assert np.all(np.isnan(sol.phi)) and np.isnan(sol.p_c_surface)


def test_paper_method_reports_that_it_does_not_converge(solve_cache):
    # MODEL.md: the paper's procedure never reaches status 0.  At alpha*_c (where the
    # paper's conditions have the regular solution) it must report that, with the error.
    reg = solve_cache(25.0, 0.01)
    sol = solve_phi(*fits(25.0), 0.01, y=Y_GRID, mode="fixed_alpha",
                    alpha_star=reg.alpha_star, method="paper", tol=1e-3)
    assert sol.status == Status.BVP_NOT_CONVERGED
    assert "solve_bvp status" in sol.message
    assert sol.method == "paper" and sol.n_nodes == 1000
    assert np.all(np.isnan(sol.phi))
    assert sol.phi_last_iterate.shape == Y_GRID.shape
