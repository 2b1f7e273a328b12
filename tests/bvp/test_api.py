"""Input validation, result checks (BVP_INVALID), implied depth."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from granflow_cli.bvp import DensePhi, implied_depth, solve_phi
from granflow_cli.bvp.validate import check_solution
from granflow_cli.model import Status

from .conftest import Y_GRID, fits


@pytest.mark.parametrize("kwargs, match", [
    (dict(tol=0.0), "tol must be a positive"),
    (dict(tol=-1e-6), "tol must be a positive"),
    (dict(tol=2.0), r"tol must be in \(0, 1\)"),
    (dict(y=np.array([-0.1, 0.5, 1.0])), r"y must lie in \[0, 1\]"),
    (dict(y=np.array([0.0, 1.2])), r"y must lie in \[0, 1\]"),
    (dict(y=np.zeros((2, 2))), "1-D"),
    (dict(y=np.array([0.0, np.nan])), "finite"),
    (dict(mode="shooting"), "mode must be one of"),
    (dict(method="rk4"), "method must be one of"),
    (dict(alpha_star=1e-9), "unknown in mode='regular'"),
    (dict(mode="fixed_alpha"), "needs alpha_star"),
    (dict(mode="fixed_alpha", alpha_star=-1.0), "alpha_star must be a positive"),
    (dict(method="paper", alpha_star=None), "method='paper'"),
])
def test_programmer_errors_raise_with_expected_and_actual(kwargs, match):
    args = dict(y=Y_GRID)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        solve_phi(*fits(25.0), 0.01, **args)


@pytest.mark.parametrize("bad", [0.0, -1.0, np.nan, np.inf, "x"])
def test_bad_l_star_raises(bad):
    with pytest.raises(ValueError, match="l_star"):
        solve_phi(*fits(25.0), bad, y=Y_GRID)


def test_phi_max_above_one_raises():
    with pytest.raises(ValueError, match="phi_max"):
        solve_phi(1.5, 0.8, 0.01, y=Y_GRID)


def test_inputs_are_coerced():
    # numpy scalars, ints in lists: coerced, same answer
    phi_m, phi_b = fits(25.0)
    a = solve_phi(np.float32(phi_m).item(), phi_b, np.float64(0.01), y=[0, 0.5, 1])
    assert a.status == Status.VALID and a.phi.shape == (3,)


def _fake_dense(xi_values, phi_max=0.7):
    """A DensePhi whose xi(t) is given at nodes (to trigger the checks on purpose)."""
    t = np.linspace(np.log(1e-9), 0.0, xi_values.size)
    states = np.vstack((xi_values, np.gradient(xi_values, t), np.zeros_like(t)))
    spline = CubicSpline(t, states, axis=1)
    return DensePhi(spline, t, phi_max, 1e-9, 0.01, 1e-9, 1.0, 0.0)


def test_check_flags_non_monotone_profile():
    t = np.linspace(np.log(1e-9), 0.0, 200)
    xi = t + 3.0 * np.sin(t)  # phi rises and falls
    _, reasons = check_solution(_fake_dense(xi), 0.7, 0.5, 1e-6, np.array([1e-7]))
    assert any("not monotone" in r for r in reasons)


def test_check_flags_wrong_mass_and_residual():
    t = np.linspace(np.log(1e-9), 0.0, 200)
    dense = _fake_dense(np.minimum(t + 20.0, 3.0))
    _, reasons = check_solution(dense, 0.7, 0.4, 1e-6, np.array([1e-3]))
    assert any("mass" in r for r in reasons)
    assert any("residual" in r for r in reasons)


@pytest.mark.parametrize("solver", ["fast", "scipy"])
def test_check_passes_a_real_solution_and_fails_it_for_another_phi_bar(solve_cache, solver):
    sol = solve_cache(25.0, 0.01, solver=solver)
    phi_m, phi_b = fits(25.0)
    # solve_bvp's residuals are held to tol; the fast solver has held its bound to tol
    rms = np.array([sol.max_residual]) if solver == "scipy" else None
    assert check_solution(sol.dense, phi_m, phi_b, 1e-6, rms)[1] == []
    assert check_solution(sol.dense, phi_m, phi_b + 1e-4, 1e-6, rms)[1] != []


def test_implied_depth_round_trip():
    alpha, rho_s, g, theta = 0.5, 2500.0, 9.81, 25.0
    depth = implied_depth(1.0234e-9, alpha, rho_s, g, theta)
    assert alpha / (rho_s * g * depth * np.cos(np.deg2rad(theta))) == pytest.approx(1.0234e-9,
                                                                                   rel=1e-14)
    assert np.isnan(implied_depth(np.nan, alpha, rho_s, g, theta))
    out = implied_depth(np.array([1e-9, 0.0]), alpha, rho_s, g, theta)
    assert out.shape == (2,) and np.isnan(out[1])
