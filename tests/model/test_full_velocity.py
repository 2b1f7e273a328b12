"""The full model's velocity on the asymptotic phi (7): closed form, flags, and (12) against it.

Every expected value here comes from something the code under test does not use: a
solve_ivp integration of the ODE in y (the constant-k formula R6 checks that harness
first), 30-digit mpmath Bessel and 1F2 functions (model/reference_full.py, itself checked
against mpmath quadrature), a brute-force trapezoid L2 norm, and u_profile.
"""

import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granflow_cli.model.full_velocity import (C_LAYER, X_OUTER_ZERO, compare_with_analytic,
                                              full_velocity_asymptotic, ratio_closed_form,
                                              u12_layers)
from granflow_cli.model.ratio import ratio_limit_small_c, solve_c
from granflow_cli.model.reference_full import (first_zero_mp, ratio_full_mp, u_full_mp,
                                               w_full_mp)
from granflow_cli.model.status import Status
from granflow_cli.model.velocity import u_profile

Y = np.linspace(0.0, 1.0, 41)


def integrate_from_surface(k2_of_y, y_m, y_out):
    """w'' = -k^2(y) w above y_m, w'' = 0 below, w(1) = 0, w'(1) = -1, by solve_ivp in y.

    Returns (R = w(0)/w'(1), u(y_out)) with u = int_0^y w; integrated downwards from the
    surface with state (w, w', int_y^1 w), DOP853 at rtol 1e-13, stopping at y_m and
    continuing with k = 0 (the solver never steps across the kink of k at y_m).
    """
    def rhs(y, s, k2):
        return [s[1], -k2(y) * s[0], -s[0]]

    top = solve_ivp(rhs, (1.0, y_m), [0.0, -1.0, 0.0], method="DOP853", rtol=1e-13,
                    atol=1e-15, dense_output=True, args=(k2_of_y,))
    bottom = solve_ivp(rhs, (y_m, 0.0), top.y[:, -1], method="DOP853", rtol=1e-13,
                       atol=1e-15, dense_output=True, args=(lambda y: 0.0,))
    w0, above_0 = bottom.y[0, -1], bottom.y[2, -1]       # above(y) = int_y^1 w dy
    above = np.where(y_out >= y_m, top.sol(np.clip(y_out, y_m, 1.0))[2],
                     bottom.sol(np.clip(y_out, 0.0, y_m))[2])
    return w0 / -1.0, above_0 - above                    # u(y) = int_0^1 w - int_y^1 w


@pytest.mark.parametrize("eta, y_m", [(3.0, 0.9), (7.3, 0.92), (20.0, 0.6), (40.0, 0.8)])
def test_constant_k_harness_gives_R6(eta, y_m):
    """The integration harness on the constant-k model of (10a): R6 = -sin(x)/eta - y_m cos x.

    And R6 differs from the small-C limit R0 of (13) by y_m sin(x)/x, the w' jump that the
    shear-work condition (11) puts at y_m.
    """
    R, _ = integrate_from_surface(lambda y: eta**2, y_m, Y)
    x = eta * (1.0 - y_m)
    r6 = -np.sin(x) / eta - y_m * np.cos(x)
    assert R == pytest.approx(r6, rel=1e-11, abs=1e-13)
    assert float(ratio_limit_small_c(eta, y_m)) == pytest.approx(r6 + y_m * np.sin(x) / x,
                                                                 rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("eta, y_m", [(3.0, 0.9), (7.3, 0.92), (60.0, 0.92), (12.0, 0.3),
                                      (1000.0, 0.999), (25.0, 0.7)])
def test_closed_form_against_solve_ivp(eta, y_m):
    L = 1.0 - y_m
    R, u = integrate_from_surface(lambda y: eta**2 * ((y - y_m) / L) ** 5, y_m, Y)
    res = full_velocity_asymptotic(Y, eta, y_m, compare=False)
    assert bool(res.monotone)
    assert float(res.ratio_full) == pytest.approx(R, rel=1e-11)
    np.testing.assert_allclose(res.u_full, u, rtol=0, atol=1e-11 * abs(u[-1]))
    assert float(ratio_closed_form(eta, y_m)) == pytest.approx(R, rel=1e-11)


# (eta, y_m): monotone at small eta L, reversing in the inner region, in the outer region
# with the series (eta L <= 12) and with the Bessel bracket (up to eta L = 1e4)
CASES = [(0.5, 0.92), (7.3, 0.92), (9.0, 0.9), (60.0, 0.92), (150.0, 0.999), (3.0, 0.5),
         (100.0, 0.92), (113.0, 0.92), (150.0, 0.92), (20.0, 0.5), (60.0, 0.5),
         (1e3, 0.5), (1e4, 0.5), (1e5, 0.9), (1e4, 0.999)]


def test_against_30_digit_mpmath():
    etas = np.array([c[0] for c in CASES])
    yms = np.array([c[1] for c in CASES])
    res = full_velocity_asymptotic(Y, etas, yms, compare=False)
    for i, (eta, y_m) in enumerate(CASES):
        zero = first_zero_mp(eta, y_m)
        assert bool(res.monotone[i]) == (zero is None), (eta, y_m)
        if zero is None:
            assert res.ratio_full[i] == pytest.approx(float(ratio_full_mp(eta, y_m)),
                                                      rel=1e-12)
            ref = np.array([float(u_full_mp(v, eta, y_m)) for v in Y])
            np.testing.assert_allclose(res.u_full[i], ref, rtol=0, atol=1e-12 * abs(ref[-1]))
            assert np.isnan(res.first_zero[i])
        else:
            assert res.status[i] == Status.FLOW_REVERSAL
            assert res.first_zero[i] == pytest.approx(float(zero), rel=1e-12)
            assert np.isnan(res.ratio_full[i]) and np.all(np.isnan(res.u_full[i]))


def test_mpmath_reference_against_its_own_quadrature():
    """The reference's 1F2 integrals against mpmath.quad of its Bessel-form w."""
    with mp.workdps(30):
        for eta, y_m in [(7.3, 0.92), (40.0, 0.8)]:
            for y in (0.5, 0.95, 1.0):
                direct = mp.quad(lambda v: w_full_mp(v, eta, y_m), [0, y_m, y])
                assert abs(u_full_mp(y, eta, y_m) - direct) < mp.mpf(10) ** -25


@pytest.mark.parametrize("eta, y_m", [(100.0, 0.92), (150.0, 0.92), (1e4, 0.5)])
def test_first_zero_is_the_first_zero(eta, y_m):
    """w vanishes at first_zero and is positive on a fine sample above it (mpmath w)."""
    y_z = float(full_velocity_asymptotic(Y, eta, y_m, compare=False).first_zero)
    amp = max(abs(float(w_full_mp(v, eta, y_m))) for v in np.linspace(y_z, 1.0, 50))
    assert abs(float(w_full_mp(y_z, eta, y_m))) < 1e-11 * amp
    above = np.linspace(y_z, 1.0, 400)[1:-1]
    assert min(float(w_full_mp(v, eta, y_m)) for v in above) > 0.0


def test_outer_zero_appears_at_the_first_zero_of_j_one_seventh():
    """The outer w gains a zero when 2 eta L / 7 passes the first zero of J_{1/7}.

    At y_m = 0.999 the flow has already reversed in the inner region there (R > 0 once
    J_{-1/7}(2x/7) < 0, x > 7.63): the first zero jumps from below y_m to above it.
    """
    y_m = 0.999
    L = 1.0 - y_m
    j = float(mp.besseljzero(mp.mpf(1) / 7, 1))
    assert X_OUTER_ZERO == pytest.approx(3.5 * j, rel=1e-14)
    res = full_velocity_asymptotic(Y, np.array([0.999, 1.001]) * X_OUTER_ZERO / L, y_m,
                                   compare=False)
    assert res.status.tolist() == [Status.FLOW_REVERSAL] * 2
    assert res.first_zero[0] < y_m < res.first_zero[1]
    # and the inner reversal starts where J_{-1/7}(2x/7) = 0, i.e. R = 0 (as y_m -> 1)
    x_r = 3.5 * float(mp.findroot(lambda z: mp.besselj(-mp.mpf(1) / 7, z), 2.2))
    res = full_velocity_asymptotic(Y, np.array([0.99, 1.01]) * x_r / L, y_m, compare=False)
    assert res.monotone.tolist() == [True, False]


def test_regimes_and_shapes():
    eta = np.array([[7.3, -1.0], [np.nan, 7.3]])
    y_m = np.array([[1.2, 0.9], [0.9, 0.0]])
    res = full_velocity_asymptotic(Y, eta, y_m)
    assert res.status.tolist() == [[Status.NO_COMPRESSIBLE_SOLUTION, Status.ETA_UNDEFINED],
                                   [Status.ETA_UNDEFINED, Status.Y_M_OUT_OF_RANGE]]
    assert res.u_full.shape == (2, 2, Y.size) and np.all(np.isnan(res.u_full))
    # a grid equals its points one by one
    etas, yms = np.meshgrid([3.0, 7.3, 9.0, 40.0], [0.88, 0.92])
    grid = full_velocity_asymptotic(Y, etas, yms)
    for idx in np.ndindex(etas.shape):
        one = full_velocity_asymptotic(Y, etas[idx], yms[idx])
        assert int(one.status) == grid.status[idx]
        np.testing.assert_array_equal(one.u_full_normalized, grid.u_full_normalized[idx])
        for name in ("ratio_full", "C_at_ratio_full", "u_l2_error"):
            assert float(getattr(one, name)) == pytest.approx(getattr(grid, name)[idx],
                                                              rel=1e-13, nan_ok=True)


def test_velocity_scale():
    a = full_velocity_asymptotic(Y, 7.3, 0.92, -1.0)
    b = full_velocity_asymptotic(Y, 7.3, 0.92, -3.5)
    np.testing.assert_allclose(b.u_full, 3.5 * a.u_full, rtol=1e-15)
    # equal to rounding (the scale multiplies before the division)
    np.testing.assert_allclose(a.u_full_normalized, b.u_full_normalized, rtol=2e-15)
    assert float(a.ratio_full) == float(b.ratio_full)
    with pytest.raises(ValueError, match="negative"):
        full_velocity_asymptotic(Y, 7.3, 0.92, 1.0)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        full_velocity_asymptotic(np.array([0.0, 1.5]), 7.3, 0.92)


@pytest.mark.parametrize("eta, y_m", [(7.3, 0.92), (1000.0, 0.999), (60.0, 0.92)])
def test_u_l2_error_against_a_brute_force_trapezoid(eta, y_m):
    """The Gauss-Legendre L2 norm against the trapezoid rule on 4e5 points (u_profile)."""
    yy = np.linspace(0.0, 1.0, 400_001)
    res = full_velocity_asymptotic(yy, eta, y_m)
    u12 = u_profile(yy, float(res.C_at_ratio_full), eta, y_m, ratio=float(res.ratio_full))
    d2 = (u12 / u12[-1] - res.u_full_normalized) ** 2
    n2 = res.u_full_normalized**2
    trap = np.sqrt(np.sum(d2[1:] + d2[:-1]) / np.sum(n2[1:] + n2[:-1]))
    # the trapezoid's own error, O(h^2) with h = 2.5e-6 at C ~ 1e3-1e4 layers: ~1e-9
    assert float(res.u_l2_error) == pytest.approx(trap, rel=1e-9)


def test_flags_of_the_comparison():
    # eta L in [pi, X_OUTER_ZERO): the full flow is monotone, the outer u' of (12) is not
    res = full_velocity_asymptotic(Y, 60.0, 0.92)
    assert bool(res.monotone) and res.x > np.pi
    assert int(res.status) == Status.OUTER_NOT_MONOTONE
    assert np.isfinite(res.C_at_ratio_full) and np.isfinite(res.u_l2_error)
    # (12) has no root at this ratio_full (eta L = 3.65 >= pi)
    res = full_velocity_asymptotic(Y, 7.3, 0.5)
    assert int(res.status) == Status.NO_ROOT_AT_RATIO_FULL
    assert np.isfinite(res.ratio_full) and np.isnan(res.C_at_ratio_full)
    assert not np.any(np.isnan(res.u_full)) and np.isnan(res.u_l2_error)
    assert "ratio_full" in res.message()
    # a reversing flow keeps its first zero, nothing else
    res = full_velocity_asymptotic(Y, 150.0, 0.92)
    assert int(res.status) == Status.FLOW_REVERSAL and np.isfinite(res.first_zero)
    assert "first zero" in res.message()


def test_unresolvable_outer_oscillation_is_flagged():
    """eta L = 1e6: more outer panels than MAX_OUTER_PANELS (if (13) has a root there)."""
    cmp = compare_with_analytic(lambda y: np.asarray(y), [], 1e7, 0.9, -1e3)
    # (13) has a root there, and its profile is beyond the outer panels
    assert cmp.status == Status.NOT_RESOLVED
    assert np.isnan(cmp.u_l2_error)


def test_layer_quadrature_of_12_matches_u_profile():
    """u12_layers (used above C_LAYER) against u_profile where both work (C 2e3-6e4)."""
    y = np.sort(np.concatenate((np.linspace(0.0, 1.0, 1001), 0.95 - np.logspace(-7, -1, 40),
                                np.logspace(-7, -1, 40))))
    checked = 0
    for eta, y_m in ((500.0, 0.95), (31.4, 0.9)):
        for ratio in (-1e-3, -0.1, -10.0, -1e3):
            for C in solve_c(eta, y_m, ratio).roots:
                if not (C_LAYER <= C <= 6e4):
                    continue
                a = u12_layers(y, C, eta, y_m, ratio)
                b = u_profile(y, C, eta, y_m, ratio=ratio)
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * np.max(np.abs(b)))
                checked += 1
    assert checked >= 4


def test_a_point_has_the_same_bits_alone_and_in_a_batch():
    """The full model's fields are elementwise; the L2 quadrature of a point depends on its
    own (y_m, C, eta) only.  C itself comes from solve_c, whose own batch invariance is
    solve_c's to guarantee: given equal C, u_l2_error must be equal too."""
    etas = np.array([3.0, 7.3, 60.0, 150.0, 1e4, 9.0, 40.0])
    yms = np.array([0.92, 0.92, 0.92, 0.92, 0.5, 0.999, 0.8])
    batch = full_velocity_asymptotic(Y, etas, yms)
    for i in range(etas.size):
        one = full_velocity_asymptotic(Y, etas[i], yms[i])
        for name in ("ratio_full", "u_full", "u_full_normalized", "first_zero", "status"):
            np.testing.assert_array_equal(getattr(one, name), getattr(batch, name)[i])
        if float(one.C_at_ratio_full) == batch.C_at_ratio_full[i]:
            np.testing.assert_array_equal(one.u_l2_error, batch.u_l2_error[i])


def test_layer_quadrature_converges_at_C_1e6(monkeypatch):
    """eta L = pi - 1e-4 at y_m = 0.92 puts C at 1.6e6 (beyond u_profile's 2e5): halving
    the layer panels and widening their span leaves u and u_l2_error unchanged to 1e-13.
    (At C = 1.6e4 the layer quadrature agrees with 30-digit mpmath to 6e-15, measured; the
    mpmath evaluation takes minutes there, so it is not repeated here.)"""
    from granflow_cli.model import full_velocity as fv
    eta = (np.pi - 1e-4) / 0.08
    res = full_velocity_asymptotic(Y, eta, 0.92)
    C, R = float(res.C_at_ratio_full), float(res.ratio_full)
    assert 1e6 < C < 1e7 and np.isfinite(res.u_l2_error)
    assert int(res.status) == Status.VALID_ILL_CONDITIONED    # C's digits, not u's
    y = np.sort(np.concatenate((Y, np.logspace(-9, -5, 30), 0.92 - np.logspace(-8, -4, 30))))
    a = u12_layers(y, C, eta, 0.92, R)
    monkeypatch.setattr(fv, "_LAYER_STEP", 1.0)
    monkeypatch.setattr(fv, "_LAYER_SPAN", 70.0)
    b = u12_layers(y, C, eta, 0.92, R)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * np.max(np.abs(b)))
    finer = full_velocity_asymptotic(Y, eta, 0.92)
    assert float(finer.u_l2_error) == pytest.approx(float(res.u_l2_error), rel=1e-13)
