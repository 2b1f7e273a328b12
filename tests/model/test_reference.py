"""The mpmath reference (model/reference.py) checked on its own, against independent mpmath.

Every expected value here is computed in the test by a route the reference does not use:
``mpmath.quad`` of the defining integrals, ``mpmath.besselk`` (the reference sums its own
K0 series), a 2x2 linear solve of the matching conditions, ``mpmath.diff`` of the closed
form (for the ODEs and boundary conditions), and ``mpmath.meijerg``.
"""

import mpmath as mp
import numpy as np
import pytest

from granflow_cli.model.reference import (_k0_mp, e_k_mp, f_i_mp, ratio_of_c_mp, roots_c_mp,
                                          solve_c_mp, u_inner_mp, u_outer_mp,
                                          u_profile_meijerg, u_profile_mp, u_profile_mpf,
                                          velocity_coefficients_mp)

DPS = 30

#: (eta, y_m, ratio) for the profile checks: a figure-7 point, the c1-cancellation point of
#: docs/model.md section 5 (eta 9, y_m 0.9, R -0.1), a steep large-ratio point, and eta (1 - y_m) = 2.5
#: (near pi: the root runs to C = 160).
PROFILE_CASES = [(7.3, 0.92, -1.0), (9.0, 0.90, -0.1), (3.0, 0.93, -100.0), (25.0, 0.90, -1.0)]


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("z", ["0.05", "1", "5.5", "20", "60", "160"])
def test_e_k_series_is_the_tail_integral_of_k0_over_t(z):
    with mp.workdps(DPS):
        z = mp.mpf(z)
        # K0(t) = int_0^inf exp(-t cosh v) dv, so E_K(z) = int_0^inf E1(z cosh v) dv.
        # The integrand is cut where it is e^-150 of its peak, scaled by e^z (quad's
        # tolerance is absolute) and split on the peak's width 1/sqrt(z).
        v_max, pts = mp.acosh(1 + 150 / z), [mp.mpf(0)]
        while pts[-1] < v_max:
            pts.append(min(v_max, (pts[-1] + 1 / (4 * mp.sqrt(z))) * 1.6))
        expected = mp.exp(-z) * mp.quad(lambda v: mp.exp(z) * mp.e1(z * mp.cosh(v)), pts)
        assert _rel(e_k_mp(z), expected) < mp.mpf(10) ** (-DPS + 3)


@pytest.mark.parametrize("z", ["0.3", "4", "15"])
def test_e_k_is_a_quarter_of_the_meijer_g_of_12a(z):
    # docs/model.md section 4.4: G^{3,0}_{1,3}(z^2/4 | 1; 0,0,0) = 4 E_K(z), and the paper's generalised
    # form G(z/2, r=1/2) is the same function.
    with mp.workdps(DPS):
        z = mp.mpf(z)
        g = mp.meijerg([[], [1]], [[0, 0, 0], []], z**2 / 4)
        g_r = mp.meijerg([[], [1]], [[0, 0, 0], []], z / 2, r=mp.mpf(1) / 2)
        assert _rel(4 * e_k_mp(z), g) < mp.mpf(10) ** (-DPS + 3)
        assert _rel(g_r, g) < mp.mpf(10) ** (-DPS + 3)


@pytest.mark.parametrize("a, b", [("0.01", "0.5"), ("0.5", "7"), ("3", "25")])
def test_f_i_is_an_antiderivative_of_i0_over_t(a, b):
    with mp.workdps(DPS):
        a, b = mp.mpf(a), mp.mpf(b)
        expected = mp.quad(lambda t: mp.besseli(0, t) / t, [a, b])
        assert _rel(f_i_mp(b) - f_i_mp(a), expected) < mp.mpf(10) ** (-DPS + 3)
        # and its constant: F_I(s) = ln s + s^2/8 + s^4/256 + O(s^6), no constant term
        s = mp.mpf("1e-3")
        assert abs(f_i_mp(s) - mp.log(s) - s**2 / 8 - s**4 / 256) < s**6 / 10000


@pytest.mark.parametrize("z", ["0.7", "6"])
def test_g20_of_12a_is_minus_two_f_i_plus_the_constant_of_model_md(z):
    with mp.workdps(DPS):
        z = mp.mpf(z)
        g = mp.meijerg([[], [1]], [[0, 0], [0]], -z**2 / 4)
        expected = -2 * f_i_mp(z) + 2 * mp.log(2) - 2 * mp.euler - 1j * mp.pi
        assert abs(g - expected) < mp.mpf(10) ** (-DPS + 3) * abs(expected)


@pytest.mark.parametrize("z", ["0.01", "3.3", "22", "120"])
def test_k0_series_matches_mpmath_besselk(z):
    with mp.workdps(DPS):
        z = mp.mpf(z)
        assert _rel(_k0_mp(z), mp.besselk(0, z)) < mp.mpf(10) ** (-DPS + 2)


def _ratio_by_linear_solve(C, eta, y_m):
    """R from the matching conditions directly: w = c1 I0(s) + c2 K0(s) with
    w(y_m) = u_o'(y_m) and w'(y_m) = u_o'(y_m)/L + u_o''(y_m), gamma_s' = 1; R = w(0).

    Uses mpmath.besselk and mpmath.diff (not the Wronskian or the closed-form c1, c2).
    """
    C, eta, y_m = mp.mpf(C), mp.mpf(eta), mp.mpf(y_m)
    L = 1 - y_m

    def s(y):
        return C * mp.exp(-5 * y / 2)

    def basis_i(y):
        return mp.besseli(0, s(y))

    def basis_k(y):
        return mp.besselk(0, s(y))

    du_o = -mp.sin(eta * L) / eta  # u_o'(y_m) with gamma_s' = 1, from (10a)
    d2u_o = mp.cos(eta * L)  # u_o''(y_m)
    A = mp.matrix([[basis_i(y_m), basis_k(y_m)],
                   [mp.diff(basis_i, y_m), mp.diff(basis_k, y_m)]])
    c1, c2 = mp.lu_solve(A, mp.matrix([du_o, du_o / L + d2u_o]))
    return c1 * basis_i(0) + c2 * basis_k(0)


@pytest.mark.parametrize("C, eta, y_m", [(4.1, 7.3, 0.90), (0.3, 3.0, 0.93), (7.0, 9.0, 0.90),
                                         (27.77, 12.0, 0.85), (2.0, 32.0, 0.90),
                                         (3.0, 5.0, 1 - 1e-9)])
def test_ratio_matches_a_linear_solve_of_the_matching_conditions(C, eta, y_m):
    with mp.workdps(DPS):
        expected = _ratio_by_linear_solve(C, eta, y_m)
        assert _rel(ratio_of_c_mp(C, eta, y_m, dps=DPS), expected) < mp.mpf(10) ** (-DPS + 8)


def test_ratio_matches_the_papers_printed_13():
    # (13) as printed, with its own denominator 5 C* eta [I0 K1 + I1 K0](C*).
    C, eta, y_m = mp.mpf("5.5"), mp.mpf("7.3"), mp.mpf("0.92")
    with mp.workdps(DPS):
        cs, x, L = C * mp.exp(-5 * y_m / 2), eta * (1 - y_m), 1 - y_m
        I, K = mp.besseli, mp.besselk
        d = I(0, cs) * K(0, C) - I(0, C) * K(0, cs)
        num = (-5 * cs * mp.sin(x) * (I(1, cs) * K(0, C) + I(0, C) * K(1, cs))
               - 2 / L * mp.sin(x) * d + 2 * eta * mp.cos(x) * d)
        den = 5 * cs * eta * (I(0, cs) * K(1, cs) + I(1, cs) * K(0, cs))
        assert _rel(ratio_of_c_mp(C, eta, y_m, dps=DPS), num / den) < mp.mpf(10) ** (-DPS + 3)


def test_ratio_tends_to_the_small_c_limit():
    # R -> R0 = Wg - y_m Dg as C -> 0 (docs/model.md section 5); the correction is O(C^2 ln C).
    eta, y_m = mp.mpf(3), mp.mpf("0.9")
    x = eta * (1 - y_m)
    r0 = -mp.sin(x) / eta - y_m * (mp.cos(x) - mp.sin(x) / x)
    assert abs(ratio_of_c_mp(mp.mpf("1e-8"), eta, y_m, dps=DPS) - r0) < mp.mpf("1e-14")
    assert float(r0) == pytest.approx(-0.0717, abs=1e-4)


def test_solve_c_finds_the_root_and_reports_none_beyond_r0():
    C = solve_c_mp(7.3, 0.92, -1.0, dps=DPS)
    assert _rel(ratio_of_c_mp(C, 7.3, 0.92, dps=DPS + 10), mp.mpf(-1)) < mp.mpf(10) ** -(DPS - 2)
    # eta 3, y_m 0.9: R0 = -0.0717 and R(C) decreases from it, so R = -0.05 has no root.
    assert mp.isnan(solve_c_mp(3.0, 0.9, -0.05, dps=DPS))
    assert roots_c_mp(3.0, 0.9, -0.05, c_max=60, dps=DPS) == []


def test_roots_finds_both_roots_of_a_positive_ratio():
    # eta 9, y_m 0.9: R rises from R0 = 0.137 to about 0.478 near C = 5.5, then falls.
    roots = roots_c_mp(9.0, 0.9, 0.3, c_max=30, dps=DPS, n_scan=600)
    assert len(roots) == 2 and roots[0] < 5.5 < roots[1]
    for r in roots:
        assert _rel(ratio_of_c_mp(r, 9.0, 0.9, dps=DPS + 10), mp.mpf("0.3")) < mp.mpf(10) ** -25


def test_solve_c_at_a_very_negative_ratio():
    # docs/model.md section 5: C ~ ln|R| / (1 - e^{-5 y_m/2}), about 35.7 at R = -1e12.
    C = solve_c_mp(7.3, 0.9, -1e12, dps=DPS)
    assert 30 < C < 40
    assert _rel(ratio_of_c_mp(C, 7.3, 0.9, dps=DPS + 10), mp.mpf(-1e12)) < mp.mpf(10) ** -25


def _solved(eta, y_m, ratio):
    return solve_c_mp(eta, y_m, ratio, dps=DPS)


def _derivs(f, y, n):
    """f, f', ..., f^(n) at y by mpmath.diff (its step and working precision)."""
    return list(mp.diffs(f, mp.mpf(y), n))


@pytest.mark.parametrize("eta, y_m, ratio, c1_from_base", [case + (True,) for case in PROFILE_CASES]
                         + [PROFILE_CASES[0] + (False,), PROFILE_CASES[1] + (False,)])
def test_profile_meets_boundary_and_matching_conditions(eta, y_m, ratio, c1_from_base):
    # c1_from_base: c1 from the base condition (the ratio is passed), else from C alone.
    # At eta 25, y_m 0.9 (C = 160, dR/dC ~ 1e62) only the first can hold at 30 digits.
    g = mp.mpf(-1)
    tol = mp.mpf(10) ** -20
    r = ratio if c1_from_base else None
    with mp.workdps(DPS):
        C = _solved(eta, y_m, ratio)

        def ui(y):
            return u_inner_mp(y, C, eta, y_m, g, dps=DPS, ratio=r)

        def uo(y):
            return u_outer_mp(y, C, eta, y_m, g, dps=DPS, ratio=r)

        i0 = _derivs(ui, 0, 1)
        scale = abs(uo(1))
        assert abs(i0[0]) <= tol * scale  # u(0) = 0 (no slip)
        assert _rel(i0[1], ratio * g) < tol  # u'(0) = gamma_b = R gamma_s'
        o1 = _derivs(uo, 1, 2)
        assert abs(o1[1]) <= tol * scale  # u'(1) = 0 (strain-free surface)
        assert _rel(o1[2], g) < tol  # u''(1) = gamma_s'
        im, om = _derivs(ui, y_m, 2), _derivs(uo, y_m, 2)
        L = 1 - mp.mpf(y_m)
        assert abs(im[0] - om[0]) <= tol * scale  # u continuous at y_m
        assert _rel(im[1], om[1]) < tol  # u' continuous at y_m
        assert _rel(im[2], om[1] / L + om[2]) < tol  # (11), reduced form


@pytest.mark.parametrize("eta, y_m, ratio", PROFILE_CASES[:2])
def test_shear_work_condition_11_with_the_phi_profile_7(eta, y_m, ratio):
    # (11): phi_I' u_i' - phi_I u_i'' = phi_O' u_o' - phi_O u_o'' at y_m, with (7b, 7c).
    with mp.workdps(DPS):
        C = _solved(eta, y_m, ratio)
        phi_max = mp.mpf("0.6")
        phi_bar = phi_max * (1 + mp.mpf(y_m)) / 2  # inverts (7a)

        def phi_o(y):
            return phi_max**2 * (1 - y) / (2 * (phi_max - phi_bar))  # (7c)

        im = _derivs(lambda y: u_inner_mp(y, C, eta, y_m, dps=DPS), y_m, 2)
        om = _derivs(lambda y: u_outer_mp(y, C, eta, y_m, dps=DPS), y_m, 2)
        po = _derivs(phi_o, y_m, 1)
        left = 0 * im[1] - phi_max * im[2]  # phi_I = phi_max, phi_I' = 0
        right = po[1] * om[1] - po[0] * om[2]
        assert _rel(left, right) < mp.mpf(10) ** -20


@pytest.mark.parametrize("eta, y_m, ratio", PROFILE_CASES)  # C = 160: 1.7 s, runs in CI
def test_profile_solves_the_inner_ode_9_and_the_outer_ode_10a(eta, y_m, ratio):
    with mp.workdps(DPS):
        C = _solved(eta, y_m, ratio)
        for y in (mp.mpf("0.1"), mp.mpf(y_m) * 0.8):
            u = _derivs(lambda t: u_inner_mp(t, C, eta, y_m, dps=DPS, ratio=ratio), y, 4)
            terms = [u[1] * u[4], -u[2] * u[3], 5 * u[1] * u[3]]  # (9)
            assert abs(sum(terms)) < mp.mpf(10) ** -18 * sum(abs(t) for t in terms)
        for y in ((1 + mp.mpf(y_m)) / 2, 1 - (1 - mp.mpf(y_m)) / 10):
            u = _derivs(lambda t: u_outer_mp(t, C, eta, y_m, dps=DPS, ratio=ratio), y, 3)
            terms = [u[3], mp.mpf(eta)**2 * u[1]]  # (10a)
            assert abs(sum(terms)) < mp.mpf(10) ** -18 * sum(abs(t) for t in terms)


def test_profile_function_matches_the_branch_functions():
    eta, y_m, ratio = PROFILE_CASES[0]
    C = _solved(eta, y_m, ratio)
    y = [0.0, 0.3, y_m, 0.95, 1.0]
    u = u_profile_mpf(y, C, eta, y_m, dps=DPS)
    expected = [u_inner_mp(v, C, eta, y_m, dps=DPS) if v <= y_m else
                u_outer_mp(v, C, eta, y_m, dps=DPS) for v in y]
    for a, b in zip(u[1:], expected[1:]):
        assert _rel(a, b) < mp.mpf(10) ** -(DPS - 2)
    np.testing.assert_array_equal(u_profile_mp(y, C, eta, y_m, dps=DPS),
                                  np.array([float(v) for v in u]))
    # velocity_coefficients_mp's gamma_b is the ratio times gamma_s'
    assert _rel(velocity_coefficients_mp(C, eta, y_m, -1, dps=DPS)[2], mp.mpf(-ratio)) < 1e-25


@pytest.mark.parametrize("eta, y_m, ratio", [PROFILE_CASES[0], PROFILE_CASES[1]])
def test_meijer_g_route_agrees_with_the_closed_form(eta, y_m, ratio):
    C = _solved(eta, y_m, ratio)
    y = np.linspace(0.0, 1.0, 11)
    closed = u_profile_mp(y, C, eta, y_m, dps=40)
    paper = u_profile_meijerg(y, C, eta, y_m, dps=15)
    np.testing.assert_allclose(paper, closed, rtol=0, atol=1e-13 * np.max(np.abs(closed)))


def test_results_are_stable_when_the_precision_is_raised():
    eta, y_m, ratio = 9.0, 0.90, -0.1  # the point where c1 cancels (docs/model.md section 5)
    c40 = solve_c_mp(eta, y_m, ratio, dps=40)
    c60 = solve_c_mp(eta, y_m, ratio, C0=c40, dps=60)
    assert _rel(c40, c60) < mp.mpf(10) ** -35
    y = [0.05, 0.5, y_m, 0.97, 1.0]
    for a, b in zip(u_profile_mpf(y, c40, eta, y_m, dps=40),
                    u_profile_mpf(y, c60, eta, y_m, dps=60)):
        assert _rel(a, b) < mp.mpf(10) ** -35
