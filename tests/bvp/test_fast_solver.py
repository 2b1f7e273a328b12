"""The fast solver (docs/bvp.md section 10) against its second methods and its own parts.

References: solve_bvp at tol 1e-9 for phi, the piecewise-Chebyshev reference for the
velocity (same phi), scipy's banded solver and erfcx for the kernels' pieces, and the
numpy first guess for its compiled twin.
"""

import math
import threading

import numpy as np
import pytest
from scipy.linalg import solve_banded
from scipy.special import erfcx

from granflow_cli.bvp import collocation, kernels, solve_phi
from granflow_cli.bvp.guess import explicit_xi
from granflow_cli.bvp.velocity import solve_full_velocity
from granflow_cli.model.status import Status

from .conftest import Y_GRID, fits

#: A grid with l* = 1e-3 and theta up to 50 deg (the accuracy targets' grid).
GRID = [(theta, l_star) for theta in (21.0, 30.0, 50.0) for l_star in (1e-3, 0.1, 10.0)]
MU_S = 0.38


@pytest.fixture(scope="module")
def pairs():
    """(fast tol 1e-6, solve_bvp tol 1e-9) per grid entry."""
    out = {}
    for theta, l_star in GRID:
        pm, pb = fits(theta)
        out[theta, l_star] = (solve_phi(pm, pb, l_star, y=Y_GRID, tol=1e-6),
                              solve_phi(pm, pb, l_star, y=Y_GRID, tol=1e-9, solver="scipy"))
    return out


def _check_points(reference):
    t = reference.dense.t_nodes
    return -np.expm1(np.concatenate((t, 0.5 * (t[1:] + t[:-1]))))


@pytest.mark.parametrize("theta, l_star", GRID)
def test_phi_and_alpha_star_agree_with_solve_bvp_within_their_targets(pairs, theta, l_star):
    fast, ref = pairs[theta, l_star]
    assert fast.status == Status.VALID and ref.status == Status.VALID, fast.message
    y = _check_points(ref)
    d_phi = np.max(np.abs(fast.dense(y) - ref.dense(y)))
    d_alpha = abs(fast.alpha_star / ref.alpha_star - 1.0)
    # targets: alpha* within 1e-6 relative, phi within 1e-7 absolute (measured on this
    # grid: alpha* 1e-9-2e-7, phi 5e-10-3e-8)
    assert d_alpha < 1e-6
    assert d_phi < 1e-7
    # the bounds hold (solve_bvp at 1e-9 is itself within ~1e-10 of the truth)
    assert d_alpha <= fast.alpha_star_error_bound + 1e-9
    assert d_phi <= fast.phi_error_bound + 1e-9


def test_bounds_fall_at_fourth_order_and_stay_below_tol():
    pm, pb = fits(25.0)
    tols = (1e-5, 1e-7, 1e-9)  # above the floor of N_MIN nodes
    sols = [solve_phi(pm, pb, 0.01, y=Y_GRID, tol=tol) for tol in tols]
    for sol, tol in zip(sols, tols):
        assert sol.status == Status.VALID
        assert max(sol.phi_error_bound, sol.alpha_star_error_bound) <= tol
    # nodes grow like tol^(-1/4): a 100x smaller tol, ~3.2x the nodes
    assert sols[1].n_nodes / sols[0].n_nodes == pytest.approx(10**0.5, rel=0.1)
    assert sols[2].n_nodes / sols[1].n_nodes == pytest.approx(10**0.5, rel=0.1)


def test_a_tolerance_beyond_one_refinement_is_not_resolved_with_the_reason():
    pm, pb = fits(25.0)
    # tol 1e-15 is below the rounding floor of the bound (~1e-14 in ln alpha*): the first
    # mesh (capped at 20001 nodes) fails it, and so does one refinement
    sol = solve_phi(pm, pb, 0.01, y=Y_GRID, tol=1e-15)
    assert sol.status == Status.NOT_RESOLVED
    assert "after one refinement" in sol.message and "exceed tol 1e-15" in sol.message
    assert np.all(np.isnan(sol.phi))


def test_fixed_alpha_fast_agrees_with_solve_bvp():
    pm, pb = fits(25.0)
    reg = solve_phi(pm, pb, 1.0, y=Y_GRID, tol=1e-6)
    fast = solve_phi(pm, pb, 1.0, y=Y_GRID, tol=1e-6, mode="fixed_alpha",
                     alpha_star=2.0 * reg.alpha_star)
    ref = solve_phi(pm, pb, 1.0, y=Y_GRID, tol=1e-9, mode="fixed_alpha",
                    alpha_star=2.0 * reg.alpha_star, solver="scipy")
    assert fast.status == Status.VALID and ref.status == Status.VALID, fast.message
    # P inherits the conditioning (d ln P / d ln alpha* ~ 2-3 here) times tol
    assert fast.p_c_surface == pytest.approx(ref.p_c_surface, rel=1e-5)
    y = _check_points(ref)
    assert np.max(np.abs(fast.dense(y) - ref.dense(y))) < 1e-6


def test_solves_in_two_threads_give_the_same_bits_as_alone():
    pm, pb = fits(30.0)
    alone = solve_phi(pm, pb, 0.01, y=Y_GRID)
    results = [None, None]

    def work(i):
        results[i] = solve_phi(pm, pb, 0.01, y=Y_GRID)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for result in results:
        assert np.array_equal(result.phi, alone.phi) and result.alpha_star == alone.alpha_star


@pytest.mark.parametrize("theta, l_star", GRID)
def test_velocity_march_agrees_with_the_chebyshev_reference(pairs, theta, l_star):
    sol = pairs[theta, l_star][0]
    fast = solve_full_velocity(sol, theta, MU_S, y=Y_GRID, method="collocation")
    ref = solve_full_velocity(sol, theta, MU_S, y=Y_GRID, method="reference")
    assert fast.monotone == ref.monotone and fast.status == ref.status
    if ref.monotone:
        # target 1e-8 (measured 2e-9-3e-9 with 6 sub-steps a phi interval)
        assert fast.ratio == pytest.approx(ref.ratio, rel=1e-8)
        assert fast.u_surface == pytest.approx(ref.u_surface, rel=1e-8)
    else:
        # target 1e-6 (measured 1e-13-1e-11)
        assert abs(fast.first_zero - ref.first_zero) < 1e-6
        # u(1) within 1e-8 relative, as ln|u(1)| (beyond float64 at l* = 1e-3: e^1500);
        # measured 3e-10-3.2e-9 (the linear march of the w < 0 branch: 8e-8-1.9e-6)
        assert abs(fast.log_abs_u_surface - ref.log_abs_u_surface) < 1e-8
    finite = np.isfinite(ref.u_normalized)
    # measured at most 1.1e-8
    assert np.max(np.abs(fast.u_normalized[finite] - ref.u_normalized[finite])) < 1e-7


@pytest.mark.parametrize("solver", ["fast", "scipy"])
def test_a_dense_phi_travels_as_arrays_bit_for_bit(solver):
    from granflow_cli.bvp import DensePhi

    pm, pb = fits(30.0)
    sol = solve_phi(pm, pb, 0.01, y=Y_GRID, tol=1e-6, solver=solver)
    arrays = sol.dense.to_arrays()
    back = DensePhi.from_arrays(arrays)
    y = np.linspace(0.0, 1.0, 1001)
    assert back.c.tobytes() == sol.dense.c.tobytes()
    assert back.evaluate(y)[0].tobytes() == sol.dense.evaluate(y)[0].tobytes()
    n = sol.dense.t_nodes.size
    # the fast solver's as its nodes' states and slopes: half the coefficients' bytes
    assert arrays["cubics"].shape == ((n, 6) if solver == "fast" else (4, n - 1, 3))


def test_band_lu_solves_like_scipy():
    rng = np.random.default_rng(3)
    n, kl, ku = 40, kernels.KL, kernels.KU
    dense = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            dense[i, j] = rng.normal()
    dense[0, 0] = 0.0          # a zero diagonal: pivoting must handle it
    b = rng.normal(size=n)
    ab = np.zeros((2 * kl + ku + 1, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            ab[kl + ku + i - j, j] = dense[i, j]
    scipy_ab = ab[kl:]
    expected = solve_banded((kl, ku), scipy_ab, b)
    ipiv = np.empty(n, dtype=np.int64)
    assert kernels.band_lu(ab, kl, ku, ipiv) == 0
    x = b.copy()
    kernels.band_solve(ab, kl, ku, ipiv, x)
    np.testing.assert_allclose(x, expected, rtol=1e-10, atol=1e-12)


def test_erfcx_kernel_matches_scipy():
    x = np.concatenate((np.linspace(-5.0, 30.0, 701), [1e3, 1e6]))
    ours = np.array([kernels.erfcx(v) for v in x])
    # exp(x^2) erfc(x): relative rounding grows like x^2 eps below 26 (measured 2.1e-13
    # just below 26); the margin 1.5x is for other libm builds
    np.testing.assert_allclose(ours, erfcx(x), rtol=3e-13)


def test_compiled_first_guess_matches_the_numpy_one():
    s = np.logspace(-9, 0, 50)
    np.testing.assert_allclose(kernels.explicit_xi(s, 1e-9, 0.6), explicit_xi(s, 1e-9, 0.6),
                               atol=1e-10)


def test_mesh_equidistributes_its_density_and_keeps_the_ends():
    t = collocation.initial_nodes(1e-9, 1e-4, 1e-3, 241)
    assert t[0] == pytest.approx(math.log(1e-9)) and t[-1] == 0.0
    assert np.all(np.diff(t) > 0.0)
    # the base layer of width l* gets its nodes: several within 3 l* of the base
    assert np.sum(-np.expm1(t) < 3e-3) >= 5


def test_compiled_blended_guess_matches_the_numpy_one():
    from granflow_cli.bvp.guess import blended_guess, layer_thickness_estimate

    t = collocation.initial_nodes(1e-9, 3e-4, 0.01, 241)
    alpha, phi_max = 1e-9, 0.6
    delta = layer_thickness_estimate(alpha, 0.01, phi_max)
    np.testing.assert_allclose(kernels.blended_guess(t, alpha, phi_max, delta),
                               blended_guess(t, alpha, phi_max, 0.01), rtol=1e-9, atol=1e-9)


def test_compiled_guess_of_alpha_is_brentq_on_the_python_mismatch():
    # the kernel is a twin of guess._explicit_deficit and layer_thickness_estimate with
    # scipy's brentq: the same root, to the rounding of the two mismatch functions
    from scipy.optimize import brentq

    from granflow_cli.bvp.guess import _explicit_deficit, guess_alpha, layer_thickness_estimate
    from granflow_cli.model.closures import phi_bar, phi_max

    def reference(pm, pb, l_star):
        def mismatch(ln_eb):
            alpha, d0 = _explicit_deficit(np.exp(ln_eb), pm)
            return d0 + pm * layer_thickness_estimate(alpha, l_star, pm) - (pm - pb)
        ln_eb = brentq(mismatch, np.log(1e-14), np.log(0.5 * pm), xtol=1e-10)
        return _explicit_deficit(np.exp(ln_eb), pm)[0]

    checked = 0
    for theta in (18.5, 21.0, 30.0, 45.0, 55.0):
        pm, pb = float(phi_max(theta)), float(phi_bar(theta))
        for l_star in (1e-3, 1e-2, 0.1, 1.0, 10.0):
            got = guess_alpha(pm, pb, l_star)
            assert abs(got / reference(pm, pb, l_star) - 1.0) < 1e-12, (theta, l_star)
            checked += 1
    assert checked == 25
    # the large-l* branch: the layer alone holds the deficit
    pm, pb = float(phi_max(30.0)), float(phi_bar(30.0))
    big = 1e6
    assert guess_alpha(pm, pb, big) == pytest.approx(
        ((pm - pb) / pm) ** 3 * pm**4 / (112.0 * big**2), rel=1e-14)
