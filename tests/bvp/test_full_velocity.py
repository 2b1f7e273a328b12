"""The full model's velocity on a numerical phi: physics residual, two methods, reversal.

Checks use what the code under test does not compute: the stress balance of (1a) + (3b)
written out here with u''' from finite differences of the returned u', phi and p_c from
the phi solve, Pi recomputed from phi; the independent reference method (Chebyshev
panels in s against DOP853 in ln s); and a brute-force trapezoid for the L2 difference.
"""

import math

import numpy as np
import pytest

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp import velocity
from granflow_cli.bvp.velocity import SURFACES, compare_bvp, eta_bvp
from granflow_cli.model.closures import eta_from_material, matching_point
from granflow_cli.model.full_velocity import u12_layers
from granflow_cli.model.status import Status

from .conftest import Y_GRID, fits

MU_S = 0.38          # tan(20.8 deg): monotone flows exist just above 21 deg


def solve_full_velocity(*args, method="fast", **kwargs):
    """The DOP853 method unless another is named: these tests, and their measured
    tolerances, are of it and of the Chebyshev reference (the compiled march has its own,
    tests/bvp/test_fast_velocity.py)."""
    return velocity.solve_full_velocity(*args, method=method, **kwargs)


@pytest.fixture(scope="module")
def phi_cache():
    """solve_bvp's phi: these tests are of the DOP853 and Chebyshev methods, whose measured
    tolerances below were set on it (the compiled march on the fast phi has its own
    tests, tests/bvp/test_fast_velocity.py)."""
    cache = {}

    def get(theta, l_star, factor=None):
        key = (theta, l_star, factor)
        if key not in cache:
            pm, pb = fits(theta)
            reg = solve_phi(pm, pb, l_star, y=Y_GRID, tol=1e-6, solver="scipy")
            if factor is None:
                cache[key] = reg
            else:
                cache[key] = solve_phi(pm, pb, l_star, y=Y_GRID, tol=1e-6,
                                       mode="fixed_alpha", alpha_star=factor * reg.alpha_star,
                                       solver="scipy")
        return cache[key]

    return get


def stress_residual(full, sol, theta, y):
    """(sigma - sigma(1) - tan(theta) M) / (tan(theta) M) at y, sigma from (1a).

    ``sigma = mu_s sgn(w) p_c - mu_s l*^2 Pi(phi) w''/|w|`` with w'' = u''' from a 4th-order
    central difference of the returned u' (step 0.003/k, k the local wavenumber of the
    branch, from phi's own Pi and M; at most 0.003 and a fifth of the distance to either
    end), and sigma(1) = mu_s p_c(1).  Measured: the difference error is 1e-9 to 3e-8 of
    w'' (h^4 truncation at larger h, rounding of u' at smaller).
    """
    d = sol.dense
    phi, _, p_c = d.evaluate(y)
    P = d.p_surface
    M = p_c - P
    pi = d.alpha_star * phi**2 / (d.phi_max - phi) ** 5
    tan = math.tan(math.radians(theta))
    w0 = full.dense.du_dy(y)
    k2_plus = (tan - MU_S) / (MU_S * d.l_star**2) * M / pi
    k2_minus = (tan + MU_S) / (MU_S * d.l_star**2) * M / pi + 2 * P / (d.l_star**2 * pi)
    # h k = 0.003; h <= 0.003 where k is small (large l*: w varies on the scale of the
    # coefficient, not 1/k); the stencil stays inside (0, 1)
    h = np.minimum(np.minimum(0.003 / np.sqrt(np.where(w0 > 0, k2_plus, k2_minus)), 0.003),
                   0.2 * np.minimum(y, 1.0 - y))
    w = [full.dense.du_dy(y + j * h) for j in (-2, -1, 0, 1, 2)]
    w2 = (-w[0] + 16 * w[1] - 30 * w[2] + 16 * w[3] - w[4]) / (12 * h**2)
    sigma = MU_S * np.sign(w[2]) * p_c - MU_S * d.l_star**2 * pi * w2 / np.abs(w[2])
    return (sigma - MU_S * P - tan * M) / (tan * M), w[2]


def k_plus(sol, theta, y):
    """The local wavenumber sqrt(kappa M/Pi) of the w > 0 branch, from phi."""
    d = sol.dense
    phi, _, p_c = d.evaluate(np.atleast_1d(y))
    pi = d.alpha_star * phi**2 / (d.phi_max - phi) ** 5
    tan = math.tan(math.radians(theta))
    return np.sqrt((tan - MU_S) / (MU_S * d.l_star**2) * (p_c - d.p_surface) / pi)


def check_points(sol, theta, first_zero=np.nan):
    """Bulk points and points into the surface layer, away from a first zero of u'.

    The surface-layer points stop where k s < 0.05: closer to the surface w is nearly
    linear, the stencil (at most s/5 wide) is short against 1/k and rounding of u',
    1e-13/(k h)^2 relative to w'', takes over.  Within 0.1/k of a first zero the stencils
    would straddle the zero, where the fourth derivative of u jumps.
    """
    layer = sol.surface_layer
    y = np.concatenate((np.linspace(0.02, 0.98, 49), 1.0 - layer * np.logspace(-1, 1, 9)))
    y = y[(1.0 - y) * k_plus(sol, theta, y) >= 0.05]
    if np.isfinite(first_zero):
        y = y[np.abs(y - first_zero) > 0.1 / k_plus(sol, theta, first_zero)[0]]
    return y


@pytest.mark.parametrize("theta, l_star, factor", [(21.5, 1.0, None), (21.0, 0.1, None),
                                                   (22.0, 1.0, 2.0), (21.0, 0.1, 100.0)])
def test_stress_balance_of_a_monotone_flow(phi_cache, theta, l_star, factor):
    sol = phi_cache(theta, l_star, factor)
    full = solve_full_velocity(sol, theta, MU_S, y=Y_GRID)
    assert full.status == Status.VALID and full.monotone
    res, w = stress_residual(full, sol, theta, check_points(sol, theta))
    assert np.all(w > 0)
    # the finite differences' own error is 1e-9 to 3e-8 of w'' (measured max 2e-8 here)
    assert np.max(np.abs(res)) < 3e-7
    assert full.surface_traction == pytest.approx(MU_S * sol.dense.p_surface, rel=1e-15)


def test_stress_balance_of_a_reversing_flow_on_both_branches(phi_cache):
    theta, l_star = 25.0, 0.1
    sol = phi_cache(theta, l_star)
    full = solve_full_velocity(sol, theta, MU_S, y=Y_GRID)
    assert full.status == Status.FLOW_REVERSAL and not full.monotone
    assert np.isnan(full.ratio) and 0.0 < full.first_zero < 1.0
    res, w = stress_residual(full, sol, theta, check_points(sol, theta, full.first_zero))
    assert (w < 0).any() and (w > 0).any()            # both branches were checked
    assert np.max(np.abs(res)) < 3e-7                 # measured 8e-8


def test_w_dw_and_sigma_are_continuous_at_the_first_zero(phi_cache):
    theta, l_star = 21.0, 0.01
    sol = phi_cache(theta, l_star)
    full = solve_full_velocity(sol, theta, MU_S, y=Y_GRID)
    y_z = full.first_zero
    assert full.status == Status.FLOW_REVERSAL
    d = full.dense
    scale = np.max(np.abs(d.du_dy(np.linspace(0.0, 1.0, 2001))))
    assert abs(d.du_dy(np.array([y_z]))[0]) < 1e-12 * scale
    eps = 1e-9
    w_above, w_below = d.du_dy(np.array([y_z + eps, y_z - eps]))
    assert w_above > 0 > w_below
    dw = (d.du_dy(np.array([y_z + 2 * eps])) - d.du_dy(np.array([y_z + eps])))[0] / eps
    dw_below = (d.du_dy(np.array([y_z - eps])) - d.du_dy(np.array([y_z - 2 * eps])))[0] / eps
    assert dw_below == pytest.approx(dw, rel=1e-6)    # measured 8e-9: O(eps w''/w')
    # sigma just above and just below, each from a stencil on its own side (0.003/k wide)
    delta = 0.1 / k_plus(sol, theta, y_z)[0]
    res, w = stress_residual(full, sol, theta, np.array([y_z + delta, y_z - delta]))
    assert w[0] > 0 > w[1]
    assert np.max(np.abs(res)) < 1e-7                 # measured 9e-10


GRID = [(theta, l_star) for theta in (21.0, 21.5, 22.0, 25.0, 30.0)
        for l_star in (0.01, 0.1, 1.0, 10.0)]


def test_fast_and_reference_agree_on_a_grid(phi_cache):
    """R, u(1), u/u(1) to 1e-8 (the target) for monotone flows; monotone or not and the
    first zero to 1e-8 for all 20 (theta, l*).

    A reversing flow's u(1) is dominated by the exponential w < 0 branch (a growth of up
    to e^117 on this grid), which carries DOP853's per-step error through ~900 steps: it
    agrees to 1e-7 (1.5e-8 measured at theta 22, l* 0.01), not 1e-8.
    """
    n_monotone = 0
    for theta, l_star in GRID:
        sol = phi_cache(theta, l_star)
        fast = solve_full_velocity(sol, theta, MU_S, y=Y_GRID, method="fast")
        ref = solve_full_velocity(sol, theta, MU_S, y=Y_GRID, method="reference")
        where = (theta, l_star)
        assert fast.monotone == ref.monotone, where
        assert fast.status == ref.status, where
        if fast.monotone:
            assert fast.u_surface == pytest.approx(ref.u_surface, rel=1e-8), where
            n_monotone += 1
            assert fast.ratio == pytest.approx(ref.ratio, rel=1e-8), where
            np.testing.assert_allclose(fast.u_normalized, ref.u_normalized, rtol=0,
                                       atol=1e-8)
        else:
            assert fast.first_zero == pytest.approx(ref.first_zero, rel=1e-8), where
            assert fast.u_surface == pytest.approx(ref.u_surface, rel=1e-7), where
    # 8 of the 20 flow monotonically (l* = 0.1-10 at 21 and 21.5 deg, 1-10 at 22 deg; none
    # at 25 and 30 deg or at l* = 0.01): the grid holds both regimes, and a change of this
    # count is a change of regime
    assert n_monotone == 8


def test_tolerance_controls_the_error(phi_cache):
    sol = phi_cache(21.5, 1.0)
    ref = solve_full_velocity(sol, 21.5, MU_S, y=Y_GRID, method="reference")
    errors = [abs(solve_full_velocity(sol, 21.5, MU_S, y=Y_GRID, rtol=rtol).ratio / ref.ratio
                  - 1.0) for rtol in (1e-6, 1e-9, 1e-12)]
    assert errors[0] > errors[2]
    assert errors[2] < 1e-10


def test_fixed_alpha_surface_conditions(phi_cache):
    sol = phi_cache(22.0, 1.0, 2.0)
    P = sol.p_c_surface
    assert P > 0
    finite = solve_full_velocity(sol, 22.0, MU_S, y=Y_GRID, surface="finite_curvature")
    assert finite.status == Status.VALID
    assert finite.surface_traction == pytest.approx(MU_S * P, rel=1e-14)
    assert "traction" in finite.message and "Q(1) = 0" in finite.message
    free = solve_full_velocity(sol, 22.0, MU_S, y=Y_GRID, surface="traction_free")
    assert free.status == Status.NOT_COMPUTED and "u''(1) = 0" in free.message
    assert np.isnan(free.ratio)
    regular = phi_cache(22.0, 1.0)
    a, b = (solve_full_velocity(regular, 22.0, MU_S, y=Y_GRID, surface=s) for s in SURFACES)
    assert a.ratio == b.ratio and a.surface_traction == 0.0


def test_statuses_and_bad_input(phi_cache):
    sol = phi_cache(21.5, 1.0)
    still = solve_full_velocity(sol, 21.5, 0.5, y=Y_GRID)            # tan 21.5 < 0.5
    assert still.status == Status.ETA_UNDEFINED and "does not flow" in still.message
    no_phi = solve_phi(*fits(15.0), 0.1, y=Y_GRID)
    res = solve_full_velocity(no_phi, 15.0, MU_S, y=Y_GRID)
    assert res.status == Status.NO_COMPRESSIBLE_SOLUTION and np.all(np.isnan(res.u))
    for kwargs, text in [(dict(method="rk45"), "method"), (dict(surface="free"), "surface"),
                         (dict(gamma_s_prime=1.0), "negative"), (dict(rtol=0.1), "rtol"),
                         (dict(y=np.array([0.0, 2.0])), "y")]:
        args = dict(y=Y_GRID)
        args.update(kwargs)
        with pytest.raises(ValueError, match=text):
            solve_full_velocity(sol, 21.5, MU_S, **args)


def test_velocity_scale_and_output_grid(phi_cache):
    sol = phi_cache(21.5, 1.0)
    a = solve_full_velocity(sol, 21.5, MU_S, y=Y_GRID)
    b = solve_full_velocity(sol, 21.5, MU_S, y=Y_GRID, gamma_s_prime=-2.0)
    np.testing.assert_allclose(b.u, 2.0 * a.u, rtol=1e-13, atol=0)
    assert b.ratio == pytest.approx(a.ratio, rel=1e-13)
    assert a.u[0] == 0.0 and a.u_normalized[-1] == pytest.approx(1.0, rel=1e-15)
    assert a.du_dy[-1] == pytest.approx(0.0, abs=1e-300)
    assert a.du_dy[0] == pytest.approx(a.ratio * -1.0, rel=1e-12)   # u'(0) = R u''(1)


def test_eta_bvp_is_10b_at_the_solved_alpha(phi_cache):
    sol = phi_cache(21.5, 1.0)
    pm, pb = fits(21.5)
    eta, st = eta_bvp(21.5, MU_S, sol, pb)
    expected = math.sqrt((math.tan(math.radians(21.5)) - MU_S) * pm**3 * (pm - pb)
                         / (MU_S * 1.0 * sol.alpha_star))
    assert st == Status.VALID and eta == pytest.approx(expected, rel=1e-14)
    assert float(eta_from_material(21.5, MU_S, 1.0, sol.alpha_star, pm, pb)[0]) == eta


def test_u_l2_error_bvp_against_a_brute_force_trapezoid(phi_cache):
    theta, l_star = 21.5, 10.0
    sol = phi_cache(theta, l_star)
    pm, pb = fits(theta)
    full = solve_full_velocity(sol, theta, MU_S, y=Y_GRID)
    cmp = compare_bvp(full, theta, MU_S, sol, pb)
    assert cmp.status == Status.OUTER_NOT_MONOTONE     # eta_bvp L is in the hundreds
    assert np.isfinite(cmp.u_l2_error) and cmp.C > 2000.0
    y_m = float(matching_point(pm, pb))
    yy = np.unique(np.concatenate((
        np.linspace(0.0, 1.0, 400_001), np.logspace(-10, -2, 20_000),
        y_m - np.logspace(-10, -1.5, 20_000), 1.0 - np.logspace(-10, -1.5, 20_000))))
    yy = yy[(yy >= 0) & (yy <= 1)]
    u12 = u12_layers(yy, cmp.C, cmp.eta, y_m, full.ratio)
    uf = full.dense(yy)
    d2 = (u12 / u12[-1] - uf) ** 2
    n2 = uf**2
    dy = np.diff(yy)
    trap = np.sqrt(np.sum(dy * (d2[1:] + d2[:-1])) / np.sum(dy * (n2[1:] + n2[:-1])))
    assert cmp.u_l2_error == pytest.approx(trap, rel=1e-9)   # measured 2e-13
    # the reference method's profile gives the same number
    ref = solve_full_velocity(sol, theta, MU_S, y=Y_GRID, method="reference")
    assert compare_bvp(ref, theta, MU_S, sol, pb).u_l2_error == pytest.approx(
        cmp.u_l2_error, rel=1e-8)


def test_comparison_of_a_reversing_flow_is_flagged(phi_cache):
    sol = phi_cache(25.0, 0.1)
    full = solve_full_velocity(sol, 25.0, MU_S, y=Y_GRID)
    cmp = compare_bvp(full, 25.0, MU_S, sol, fits(25.0)[1])
    assert cmp.status == Status.FLOW_REVERSAL and np.isnan(cmp.C)
    assert np.isfinite(cmp.eta)


def test_reversal_beyond_float64_keeps_the_normalized_profile():
    """l* = 1e-3: the w < 0 branch grows by e^1486; u/u(1) is finite, u is NaN, flagged."""
    sol = solve_phi(*fits(25.0), 0.001, y=Y_GRID, tol=1e-6)
    fast = solve_full_velocity(sol, 25.0, MU_S, y=Y_GRID)
    ref = solve_full_velocity(sol, 25.0, MU_S, y=Y_GRID, method="reference")
    for res in (fast, ref):
        assert res.status == Status.FLOW_REVERSAL and "exceeds float64" in res.message
        assert np.all(np.isnan(res.u)) and np.isnan(res.u_surface)
        assert np.all(np.isfinite(res.u_normalized)) and res.u_normalized[-1] == 1.0
    assert fast.first_zero == pytest.approx(ref.first_zero, rel=1e-10)
    assert fast.dense.log_scale == pytest.approx(ref.dense.log_scale, rel=1e-10)
    np.testing.assert_allclose(fast.u_normalized, ref.u_normalized, rtol=0, atol=1e-10)


def test_a_solution_pickles(phi_cache):
    """Sweeps move results between processes: the solution and its dense profile pickle."""
    import pickle
    sol = phi_cache(21.0, 0.01)
    for method in ("fast", "reference"):
        res = solve_full_velocity(sol, 21.0, MU_S, y=Y_GRID, method=method)
        back = pickle.loads(pickle.dumps(res))
        np.testing.assert_array_equal(back.u_normalized, res.u_normalized)
        np.testing.assert_array_equal(back.dense(Y_GRID), res.dense(Y_GRID))
