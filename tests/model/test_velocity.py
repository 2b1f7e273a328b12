"""u(y) of (12) as corrected in docs/model.md section 4: ODEs, boundary and matching conditions, quadrature."""

import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import iv, kv

from granflow_cli.model.ratio import solve_c
from granflow_cli.model.velocity import u_normalized, u_profile, velocity_coefficients

def _F_I(s):
    """int I0(t)/t dt = ln s + (s^2/8) 2F3(1,1;2,2,2;s^2/4) (docs/model.md section 4.4, the closed form)."""
    return mp.log(s) + s**2 / 8 * mp.hyp2f3(1, 1, 2, 2, 2, s**2 / 4)


def _E_K(z):
    """E_K(z) = int_z^inf K0(t)/t dt = G^{3,0}_{1,3}(z^2/4 | 1; 0,0,0) / 4 (docs/model.md section 4.4)."""
    return mp.meijerg([[], [1]], [[0, 0, 0], []], z**2 / 4) / 4


def _u_inner_mp(y, c1, c2, C):
    """Closed form u_i(y) = (2/5) {c1 [F_I(C) - F_I(s)] + c2 [E_K(s) - E_K(C)]} in mpmath
    (independent of the quadrature under test; mp.quad of the Bessel form is too slow)."""
    c1, c2, C = mp.mpf(float(c1)), mp.mpf(float(c2)), mp.mpf(float(C))
    s = C * mp.exp(-5 * mp.mpf(float(y)) / 2)
    return mp.mpf(2) / 5 * (c1 * (_F_I(C) - _F_I(s)) + c2 * (_E_K(s) - _E_K(C)))


CASES = [(3.0, 0.9, -0.1), (7.3, 0.92, -1.0), (9.0, 0.93, -100.0), (3.0, 0.9, -1e12),
         (9.0, 0.9, -0.1), (5.0, 0.6, -10.0)]


def _w_mp(c1, c2, C):
    """Inner shear rate w(y) = c1 I0(s) + c2 K0(s) at 30 digits from float c1, c2, C."""
    c1, c2, C = mp.mpf(float(c1)), mp.mpf(float(c2)), mp.mpf(float(C))

    def w(y):
        s = C * mp.exp(-5 * mp.mpf(y) / 2)
        return c1 * mp.besseli(0, s) + c2 * mp.besselk(0, s)

    def dw(y):  # analytic: dw/dy = -(5/2) s [c1 I1(s) - c2 K1(s)]
        s = C * mp.exp(-5 * mp.mpf(y) / 2)
        return -mp.mpf(5) / 2 * s * (c1 * mp.besseli(1, s) - c2 * mp.besselk(1, s))

    return w, dw


@pytest.mark.parametrize("eta, y_m, ratio", CASES)
def test_profile_satisfies_odes_boundary_and_matching_conditions(eta, y_m, ratio):
    mp.mp.dps = 30
    g = -1.0
    sol = solve_c(eta, y_m, ratio)
    C = float(sol.C)
    c1, c2, gamma_b = velocity_coefficients(C, eta, y_m, g)
    w, dw = _w_mp(c1, c2, C)
    scale = max(abs(float(w(0))), abs(float(w(y_m))), 1e-300)
    L = 1.0 - y_m

    # base: u'(0) = gamma_b = ratio * gamma_s'
    assert float(w(0)) == pytest.approx(float(gamma_b), rel=1e-12)
    assert float(gamma_b) == pytest.approx(ratio * g, rel=1e-10)
    # inner ODE (9) as u''' = A e^{-5y} u', A = (5C/2)^2: second derivative of w by
    # differentiating the analytic dw once more (mpmath, 30 digits)
    for y in (0.0, 0.3 * y_m, 0.8 * y_m, y_m):
        d2w = mp.diff(dw, mp.mpf(y))
        rhs = (mp.mpf(5) * C / 2) ** 2 * mp.exp(-5 * mp.mpf(y)) * w(y)
        assert float(d2w) == pytest.approx(float(rhs), rel=1e-10, abs=1e-10 * scale)
    # matching at y_m: u' continuous, shear work (11): u_i''(y_m) = u_o'(y_m)/L + u_o''(y_m)
    uo1 = -(g / eta) * np.sin(eta * L)
    uo2 = g * np.cos(eta * L)
    assert float(w(y_m)) == pytest.approx(uo1, rel=1e-10, abs=1e-12 * scale)
    assert float(dw(y_m)) == pytest.approx(uo1 / L + uo2, rel=1e-10, abs=1e-12 * scale)

    # the assembled u: u(0) = 0, inner part the integral of w, outer part the corrected
    # (12b), continuous at y_m
    y = np.array([0.0, 0.25 * y_m, 0.5 * y_m, y_m, y_m + 0.3 * L, 1.0])
    u = u_profile(y, C, eta, y_m, g)
    assert u.shape == y.shape and u[0] == 0.0
    u_ym = float(_u_inner_mp(y_m, c1, c2, C))
    for yi, ui in zip(y[1:4], u[1:4]):
        assert ui == pytest.approx(float(_u_inner_mp(yi, c1, c2, C)), rel=1e-12)
    outer = lambda yy: u_ym + (g / eta**2) * (np.cos(eta * L) - np.cos(eta * (1 - yy)))
    for yi, ui in zip(y[4:], u[4:]):
        assert ui == pytest.approx(outer(yi), rel=1e-12)
    # outer ODE (10a) u''' + eta^2 u' = 0, u'(1) = 0, u''(1) = gamma_s' on that form
    uo = lambda yy: mp.mpf(u_ym) + (g / mp.mpf(eta) ** 2) * (
        mp.cos(eta * mp.mpf(L)) - mp.cos(eta * (1 - yy)))
    for yy in (y_m + 0.5 * L, 1.0):
        d1, d3 = mp.diff(uo, mp.mpf(yy), 1), mp.diff(uo, mp.mpf(yy), 3)
        assert abs(float(d3 + eta**2 * d1)) <= 1e-10 * abs(g)
    assert abs(float(mp.diff(uo, mp.mpf(1), 1))) <= 1e-12
    assert float(mp.diff(uo, mp.mpf(1), 2)) == pytest.approx(g, rel=1e-12)
    # continuity of u at y_m: just above y_m the outer form differs from the inner value
    # only by the first-order step u'(y_m) delta (u' is continuous), up to O(delta^2)
    delta = 1e-9
    u_near = u_profile(np.array([y_m, y_m + delta]), C, eta, y_m, g)
    slope = -(g / eta) * np.sin(eta * L)  # u_o'(y_m), equal to u_i'(y_m)
    assert abs(u_near[1] - u_near[0] - slope * delta) <= 1e-10 * abs(u_near[0])


@pytest.mark.parametrize("eta, y_m, ratio", [(3.0, 0.9, -0.1), (7.3, 0.92, -10.0),
                                             (9.0, 0.93, -100.0), (5.0, 0.6, -1e6)])
def test_quadrature_agrees_with_scipy_quad(eta, y_m, ratio):
    C = float(solve_c(eta, y_m, ratio).C)
    c1, c2, _ = velocity_coefficients(C, eta, y_m)
    w = lambda t: c1 * iv(0, C * np.exp(-2.5 * t)) + c2 * kv(0, C * np.exp(-2.5 * t))
    y = np.sort([0.05, 0.2, 0.5, 0.8 * y_m, y_m])
    u = u_profile(y, C, eta, y_m)
    ref = [quad(w, 0.0, yi, epsabs=0, epsrel=2e-14, limit=200)[0] for yi in y]
    np.testing.assert_allclose(u, ref, rtol=1e-12)


@pytest.mark.parametrize("eta, y_m, ratio", [(7.3, 0.92, -0.1), (9.0, 0.93, -1e4),
                                             (3.0, 1.0 - 1e-9, -0.1)])
def test_normalised_profile_against_the_30_digit_closed_form(eta, y_m, ratio):
    mp.mp.dps = 30
    y = np.array([0.0, 0.001, 0.01, 0.1, 0.5, 0.9, 0.95, 1.0])
    C = float(solve_c(eta, y_m, ratio).C)
    Cm, em, ym = mp.mpf(C), mp.mpf(eta), mp.mpf(y_m)
    x = em * (1 - ym)
    Wg, Dg = -mp.sin(x) / em, mp.cos(x) - mp.sin(x) / x
    Cs = Cm * mp.exp(-5 * ym / 2)
    c1 = -(Cs * Wg * mp.besselk(1, Cs) - mp.mpf(2) / 5 * Dg * mp.besselk(0, Cs))
    c2 = -(Cs * Wg * mp.besseli(1, Cs) + mp.mpf(2) / 5 * Dg * mp.besseli(0, Cs))
    u_ym = _u_inner_mp(y_m, c1, c2, C)
    ref = [_u_inner_mp(yi, c1, c2, C) if yi <= y_m
           else u_ym - (mp.cos(x) - mp.cos(em * (1 - mp.mpf(yi)))) / em**2 for yi in y]
    ref = np.array([float(r / ref[-1]) for r in ref])
    u = u_normalized(u_profile(y, C, eta, y_m))
    np.testing.assert_allclose(u, ref, rtol=1e-13, atol=1e-16)


def test_huge_C_profile_is_finite_and_matches_scaled_quadrature():
    # ratio -1e300: C = 777, I0(C) overflows float64; u stays finite in scaled form.
    from scipy.special import i0e, k0e
    eta, y_m, ratio = 3.0, 0.9, -1e300
    C = float(solve_c(eta, y_m, ratio).C)
    y = np.array([0.0, 0.0005, 0.002, 0.01, 0.05, 0.3, y_m, 1.0])
    u = u_profile(y, C, eta, y_m)
    assert np.all(np.isfinite(u)) and u[-1] == pytest.approx(u[-2], rel=1e-250)
    # Reference: scipy quad of w e^{-D} (the outer part is 1e-300 of u(1) here).
    Cs = C * np.exp(-2.5 * y_m)
    x = eta * (1 - y_m)
    Wg, Dg = -np.sin(x) / eta, np.cos(x) - np.sin(x) / x
    a1 = Cs * Wg * float(kv(1, Cs)) * np.exp(Cs) - 0.4 * Dg * float(kv(0, Cs)) * np.exp(Cs)
    a2 = (Cs * Wg * iv(1, Cs) + 0.4 * Dg * iv(0, Cs)) * np.exp(-Cs)
    D = C - Cs

    def w_scaled(t):
        s = C * np.exp(-2.5 * t)
        return a1 * i0e(s) * np.exp(s - C) + a2 * k0e(s) * np.exp(2 * Cs - s - C)

    # breakpoints: the integrand's scale near the base is 1/(2.5 C) = 5e-4
    pts = np.concatenate(([0.0], np.geomspace(1e-4, y_m, 80)))

    def integral(b):
        edges = np.append(pts[pts < b], b)
        return sum(quad(w_scaled, lo, hi, epsabs=0, epsrel=1e-13)[0]
                   for lo, hi in zip(edges[:-1], edges[1:]))

    ref = np.array([integral(yi) if yi > 0 else 0.0 for yi in y[:-1]]) / integral(y_m)
    np.testing.assert_allclose(u_normalized(u)[:-1], ref, rtol=1e-12, atol=1e-16)
    assert C > 713 and D > 690  # I0(C) overflows float64 (e^{713} > 1.8e308)


def test_c1_from_the_base_condition_where_the_formula_cancels():
    # docs/model.md section 5: the c1 formula cancels at eta 9, y_m 0.9, ratio -0.1; at the steep crossing
    # eta 12, y_m 0.85 (C = 27.77) the formula keeps only ~8 digits of c1.
    mp.mp.dps = 30
    g = -1.0
    for eta, y_m, ratio in [(9.0, 0.9, -0.1), (12.0, 0.85, -1.0)]:
        C = float(solve_c(eta, y_m, ratio).C)
        c1, c2, gamma_b = velocity_coefficients(C, eta, y_m, g, ratio=ratio)
        assert gamma_b == ratio * g
        w, dw = _w_mp(c1, c2, C)
        assert float(w(0)) == pytest.approx(ratio * g, rel=1e-12)  # base condition
        L = 1.0 - y_m
        assert float(w(y_m)) == pytest.approx(-(g / eta) * np.sin(eta * L), rel=1e-12)
        assert float(dw(y_m)) == pytest.approx(
            -(g / eta) * np.sin(eta * L) / L + g * np.cos(eta * L), rel=1e-12)
    # At the steep crossing the two routes really differ (the guard is not decorative):
    c1_formula = velocity_coefficients(C, 12.0, 0.85, g)[0]
    assert abs(c1_formula / c1 - 1) > 1e-10


def test_normalisation_is_independent_of_the_scale():
    y = np.linspace(0, 1, 201)
    C = float(solve_c(7.3, 0.92, -1.0).C)
    a = u_normalized(u_profile(y, C, 7.3, 0.92, -1.0))
    b = u_normalized(u_profile(y, C, 7.3, 0.92, -2.5))
    assert a[-1] == 1.0
    np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-16)


def test_vectorised_equals_point_by_point_and_shapes():
    y = np.linspace(0, 1, 101)
    eta = np.array([[3.0, 7.3, 9.0], [3.0, 5.0, 12.0]])
    y_m = np.array([[0.9, 0.92, 0.93], [0.85, 0.6, 0.95]])
    ratio = np.array([[-0.1, -10.0, -1e4], [-1e12, -1.0, -100.0]])
    C = solve_c(eta, y_m, ratio).C
    u = u_profile(y, C, eta, y_m)
    assert u.shape == (2, 3, 101)
    for i in np.ndindex(C.shape):
        np.testing.assert_allclose(u[i], u_profile(y, C[i], eta[i], y_m[i]), rtol=1e-14)
    c1, c2, gb = velocity_coefficients(C, eta, y_m)
    assert c1.shape == c2.shape == gb.shape == (2, 3)


def test_invalid_points_give_nan_rows():
    y = np.linspace(0, 1, 11)
    u = u_profile(y, [np.nan, 2.0, 2.0, 2.0], [3.0, 0.0, 3.0, 3.0], [0.9, 0.9, 1.0, 0.9])
    assert np.isnan(u[:3]).all() and np.isfinite(u[3]).all()
    with pytest.raises(ValueError, match="one-dimensional"):
        u_profile(np.zeros((2, 2)), 2.0, 3.0, 0.9)


def test_unsorted_y_grid_is_refused():
    # The inner/outer split assumes ascending y; a shuffled grid must not give wrong numbers.
    C = solve_c(7.3, 0.92, -1.0).C
    with pytest.raises(ValueError, match="ascending"):
        u_profile(np.array([0.95, 0.1, 1.0, 0.5]), C, 7.3, 0.92)


@pytest.mark.parametrize("y", [np.linspace(0, 1, 1001), np.array([0.0, 0.3, 0.92, 1.0]),
                               np.array([0.95, 1.0]), np.array([0.0, 0.5]), np.array([])])
def test_single_point_path_equals_the_array_path(y):
    # One point with float inputs takes the low-overhead path; a one-element array the
    # general one.  Same formulas, so equal to rounding; also at C ~ 1e3 (2**10 panels, most
    # of them without a grid point for a coarse y), and at a y_m on the grid.
    for eta, y_m, ratio in [(7.3, 0.92, -1.0), (9.0, 0.9, -0.1), (3.0, 0.9, -1e300)]:
        C = float(solve_c(eta, y_m, ratio).C)
        for r in (ratio, None):
            one = u_profile(y, C, eta, y_m, ratio=r)
            arr = u_profile(y, [C], [eta], [y_m], ratio=None if r is None else [r])
            assert one.shape == y.shape and arr.shape == (1, y.size)
            np.testing.assert_allclose(one, arr[0], rtol=1e-15, atol=0)
    assert np.isnan(u_profile(y, np.nan, 3.0, 0.9)).all()
    assert np.isnan(u_profile(y, 2.0, 3.0, 1.0)).all()


def test_integration_matrix_is_the_40_digit_one():
    # Q[i, k] = int_{-1}^{t_i} l_k for the 17 Lobatto nodes, from Lagrange interpolation at
    # 40 digits (mpmath), independent of the Chebyshev closed form the module uses.
    from granflow_cli.model import velocity

    n = velocity.N_NODES
    with mp.workdps(40):
        t = [-mp.cos(mp.pi * j / (n - 1)) for j in range(n)]
        for k in (0, 5, 8, 16):
            # l_k as a polynomial: prod_{j != k} (x - t_j) / (t_k - t_j), integrated exactly
            coeffs = [mp.mpf(1)]
            for j in range(n):
                if j != k:
                    coeffs = [a - t[j] * b for a, b in zip([mp.mpf(0)] + coeffs,
                                                           coeffs + [mp.mpf(0)])]
                    coeffs = [c / (t[k] - t[j]) for c in coeffs]
            integral = [mp.mpf(0)] + [c / (p + 1) for p, c in enumerate(coeffs)]

            def L(x):
                return sum(c * x ** p for p, c in enumerate(integral))

            for i in range(n):
                exact = float(L(t[i]) - L(mp.mpf(-1)))
                assert abs(velocity._Q[i, k] - exact) <= 2e-16, (i, k)
    assert (velocity._Q[0] == 0.0).all()  # u(0) = 0 exactly


@pytest.mark.parametrize("k", [1, 2, 4, 7, 10, 17])
def test_graded_panels_resolve_every_c_of_their_level(k):
    # Each panel is no wider than the local scale allows at its lower end, where s and the
    # rate 2.5 s + 5 of the integrand are largest, for the largest C of the level; the
    # bottom panel is the uniform mesh's 2**-k.
    from granflow_cli.model import velocity

    edges = velocity._panel_edges(k)
    c_k = velocity._level_c(k)
    assert edges[0] == 0.0 and edges[-1] == 1.0 and np.all(np.diff(edges) > 0)
    rate = 2.5 * c_k * np.exp(-2.5 * edges[:-1]) + 5.0
    assert np.all(np.diff(edges) * rate <= velocity.PANEL_LAMBDA_H * (1 + 1e-9))  # rounding
    assert np.diff(edges)[0] == pytest.approx(2.0 ** -k, rel=1e-12)
    # every C of the level has (2.5 C + 5) <= lambda 2**k, i.e. C <= c_k
    C = np.array([c_k * (1 - 1e-12), c_k, c_k * 0.51])
    assert np.all(velocity._panel_level(C) <= k)
