"""fixed_alpha mode at and below the threshold alpha*_c, and the paper's method (baseline,
never status 0).  Above the threshold: test_fixed_alpha.py."""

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


def test_paper_method_reports_that_it_does_not_converge(solve_cache):
    # docs/bvp.md section 7: the paper's procedure never reaches status 0.  At alpha*_c (where the
    # paper's conditions have the regular solution) it must report that, with the error.
    reg = solve_cache(25.0, 0.01)
    sol = solve_phi(*fits(25.0), 0.01, y=Y_GRID, mode="fixed_alpha",
                    alpha_star=reg.alpha_star, method="paper", tol=1e-3)
    assert sol.status == Status.BVP_NOT_CONVERGED
    assert "solve_bvp status" in sol.message
    assert sol.method == "paper" and sol.n_nodes == 1000
    assert np.all(np.isnan(sol.phi))
    assert sol.phi_last_iterate.shape == Y_GRID.shape
