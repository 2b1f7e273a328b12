"""C from the relation (13): physics checks, every hard case of docs/model.md section 5, vectorisation."""

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.special import iv, ive, kv, kve

from granflow_cli.model import Status
from granflow_cli.model.ratio import (MAX_ROOTS, log_ratio_of_c, ratio_limit_small_c,
                                      ratio_of_c, solve_c)
from granflow_cli.model.special import dg_factor

EPS = np.finfo(float).eps


def _scaled_residual_independent(C, eta, y_m, ratio):
    """e^{-D} (R(C) - ratio) from scipy's ive/kve (not the i0e/k0e the package uses)."""
    L = 1.0 - y_m
    x = eta * L
    Wg, Dg = -np.sin(x) / eta, np.cos(x) - np.sin(x) / x
    Cs = C * np.exp(-2.5 * y_m)
    E = np.exp(-(C - Cs))
    S = (Wg * Cs * (ive(0, C) * kve(1, Cs) + ive(1, Cs) * kve(0, C) * E * E)
         + 0.4 * Dg * (ive(0, Cs) * kve(0, C) * E * E - ive(0, C) * kve(0, Cs)))
    return S - ratio * E


def _dense_root_cells(eta, y_m, ratio, c_hi, n=40000):
    """Independent dense scan: the cells (lo, hi) where e^{-D}(R(C) - ratio) changes sign."""
    C = np.geomspace(1e-6, c_hi, n)
    F = _scaled_residual_independent(C, eta, y_m, ratio)
    k = np.flatnonzero(np.sign(F[:-1]) != np.sign(F[1:]))
    return list(zip(C[k], C[k + 1]))


def _noise(C, eta, y_m):
    """Relative rounding error of the evaluated R(C): eps * (sum of |terms|) / |R|,
    from scipy's iv/kv (moderate C only)."""
    L = 1.0 - y_m
    x = eta * L
    Wg, Dg = -np.sin(x) / eta, np.cos(x) - np.sin(x) / x
    Cs = C * np.exp(-2.5 * y_m)
    terms = [Wg * Cs * iv(0, C) * kv(1, Cs), Wg * Cs * iv(1, Cs) * kv(0, C),
             0.4 * Dg * iv(0, Cs) * kv(0, C), -0.4 * Dg * iv(0, C) * kv(0, Cs)]
    return EPS * sum(abs(t) for t in terms) / abs(sum(terms))


def _crosses(C, eta, y_m, ratio, rel=1e-11, sensitivity=0.0):
    """R(C) - ratio changes sign across [C (1 - rel), C (1 + rel)].

    Where C is sensitive to the ratio (|d ln C / d ln R| large, near R0) the interval is
    widened to what float64 can resolve there, 100 |sensitivity| (eps + noise of R).
    """
    if sensitivity:
        rel = rel + 100 * abs(sensitivity) * (EPS + _noise(C, eta, y_m))
    f = _scaled_residual_independent(np.array([C * (1 - rel), C * (1 + rel)]), eta, y_m, ratio)
    return np.sign(f[0]) != np.sign(f[1])


def _reproduces(sol, eta, y_m, ratio, margin=64):
    """ln|R(C)| = ln|ratio| to what the conditioning allows: eps / |kappa| (the float64 C)
    plus the rounding noise of R itself (C < 700 only for the noise estimate)."""
    C = float(sol.C)
    log_abs, sign = log_ratio_of_c(C, eta, y_m)
    noise = _noise(C, eta, y_m) if C < 700 else EPS
    tol = margin * (EPS * (1.0 + 1.0 / abs(float(sol.sensitivity))) + noise)
    return sign == np.sign(ratio) and abs(float(log_abs) - np.log(abs(ratio))) <= tol


# --- the relation itself ------------------------------------------------------------------

@pytest.mark.parametrize("C, eta, y_m", [(0.5, 3.0, 0.9), (3.0, 7.3, 0.92), (8.0, 9.0, 0.93),
                                         (20.0, 5.0, 0.6), (2.0, 30.0, 0.9)])
def test_relation_equals_2x2_solve_of_the_matching_conditions(C, eta, y_m):
    # Independent route: solve u'(y_m) = u_o'(y_m) and the shear-work condition
    # u_i''(y_m) = u_o'(y_m)/L + u_o''(y_m) for c1, c2 with numpy.linalg.solve, then
    # R = (c1 I0(C) + c2 K0(C)) / gamma_s'.
    g = -1.0
    L = 1.0 - y_m
    Cs = C * np.exp(-2.5 * y_m)
    uo1 = -(g / eta) * np.sin(eta * L)  # u_o'(y_m), corrected (12b)
    uo2 = g * np.cos(eta * L)  # u_o''(y_m)
    # w = c1 I0(s) + c2 K0(s); dw/dy = -(5/2) s [c1 I1(s) - c2 K1(s)]
    A = np.array([[iv(0, Cs), kv(0, Cs)], [-2.5 * Cs * iv(1, Cs), 2.5 * Cs * kv(1, Cs)]])
    c1, c2 = np.linalg.solve(A, [uo1, uo1 / L + uo2])
    R_2x2 = (c1 * iv(0, C) + c2 * kv(0, C)) / g
    assert ratio_of_c(C, eta, y_m) == pytest.approx(R_2x2, rel=1e-11)


def test_relation_agrees_with_40_digit_evaluation():
    mp.mp.dps = 40
    for C, eta, y_m in [(1.3, 3.0, 0.9), (27.76, 12.0, 0.85), (500.0, 3.0, 0.9)]:
        Cm, em, ym = mp.mpf(C), mp.mpf(eta), mp.mpf(y_m)
        x = em * (1 - ym)
        Wg, Dg = -mp.sin(x) / em, mp.cos(x) - mp.sin(x) / x
        Cs = Cm * mp.exp(-5 * ym / 2)
        R = (Wg * Cs * (mp.besseli(0, Cm) * mp.besselk(1, Cs)
                        + mp.besseli(1, Cs) * mp.besselk(0, Cm))
             + mp.mpf(2) / 5 * Dg * (mp.besseli(0, Cs) * mp.besselk(0, Cm)
                                     - mp.besseli(0, Cm) * mp.besselk(0, Cs)))
        log_abs, sign = log_ratio_of_c(C, eta, y_m)
        # 27.76 at eta 12 sits next to the steep crossing: the four products cancel to 1e-5.
        rel = 1e-13 if C != 27.76 else 1e-9
        assert float(log_abs) == pytest.approx(float(mp.log(abs(R))), rel=rel)
        assert sign == mp.sign(R)


def test_small_c_limit_is_R0():
    # docs/model.md section 5: R0 = Wg - y_m Dg, about -0.0717 at eta = 3, y_m = 0.9.
    R0 = ratio_limit_small_c(3.0, 0.9)
    assert R0 == pytest.approx(-0.0717, abs=5e-5)
    assert ratio_of_c(1e-9, 3.0, 0.9) == pytest.approx(R0, rel=1e-12)
    assert ratio_of_c(0.0, 3.0, 0.9) == R0


def test_sensitivity_is_dlnC_dlnR():
    sol = solve_c(7.3, 0.92, -10.0)
    C, h = float(sol.C), 1e-6
    la, _ = log_ratio_of_c(np.array([C * (1 - h), C * (1 + h)]), 7.3, 0.92)
    dlnR_dlnC = (la[1] - la[0]) / (2 * h)
    assert float(sol.sensitivity) == pytest.approx(1.0 / dlnR_dlnC, rel=1e-7)


# --- hard cases -----------------------------------------------------------------------------

@pytest.mark.parametrize("ratio", [-1e12, -1e300])
def test_very_negative_ratios_in_log_form(ratio):
    eta, y_m = 3.0, 0.9
    sol = solve_c(eta, y_m, ratio)
    assert sol.status == Status.VALID and np.isfinite(sol.C) and sol.n_roots == 1
    assert _reproduces(sol, eta, y_m, ratio)
    assert ratio_of_c(sol.C, eta, y_m) == pytest.approx(ratio, rel=1e-12)
    # Asymptotic growth: ln|R| = D + ln(|Wg C* - (2/5) Dg| / (2 sqrt(C C*))) + O(1/C).
    C = float(sol.C)
    a = np.exp(-2.5 * y_m)
    x = eta * (1 - y_m)
    Wg, Dg = -np.sin(x) / eta, np.cos(x) - np.sin(x) / x
    predicted = C * (1 - a) + np.log(abs(Wg * C * a - 0.4 * Dg) / (2 * C * np.sqrt(a)))
    assert predicted == pytest.approx(np.log(abs(ratio)), abs=1.0 / (a * C))  # O(1/C*)
    assert C == pytest.approx(np.log(abs(ratio)) / (1 - a), rel=0.15)


def test_c_grows_like_log_ratio():
    Cs = solve_c(3.0, 0.9, -np.logspace(6, 300, 8)).C
    lnR = np.log(np.logspace(6, 300, 8))
    slope = np.diff(Cs) / np.diff(lnR)
    assert np.allclose(slope, 1.0 / (1.0 - np.exp(-2.25)), rtol=0.02)


def test_ratio_beyond_R0_has_no_root_and_reports_the_limit():
    R0 = float(ratio_limit_small_c(3.0, 0.9))
    sol = solve_c(3.0, 0.9, [-0.05, 0.5, R0 + 1e-4, R0 - 1e-3])
    assert list(sol.status[:3]) == [Status.NO_ROOT] * 3
    assert np.isnan(sol.C[:3]).all() and (sol.n_roots[:3] == 0).all()
    assert (sol.ratio_limit == R0).all()
    # just inside the limit a (small) root exists
    assert sol.status[3] == Status.VALID and 0 < sol.C[3] < 0.5
    assert _crosses(float(sol.C[3]), 3.0, 0.9, R0 - 1e-3, sensitivity=sol.sensitivity[3])


@pytest.mark.parametrize("x", [2.5, 3.0, 3.2, 5.0])
@pytest.mark.parametrize("y_m", [0.5, 0.9])
@pytest.mark.parametrize("ratio", [-1e6, -1.0, -0.45, 0.5, 2.0, 1e3])
def test_eta_L_near_and_above_pi_all_roots(x, y_m, ratio):
    eta = x / (1.0 - y_m)
    sol = solve_c(eta, y_m, ratio)
    cells = _dense_root_cells(eta, y_m, ratio, c_hi=4000.0)
    assert sol.n_roots == len(cells)
    roots = sol.roots[np.isfinite(sol.roots)]
    assert roots.size == min(len(cells), MAX_ROOTS)
    assert np.all(np.diff(roots) > 0)
    for r, (lo, hi) in zip(roots, cells):
        assert lo <= r <= hi  # each root in its own cell of the dense scan
        assert _crosses(r, eta, y_m, ratio)  # and R(C) - ratio changes sign right at it
    if len(cells) == 0:
        assert sol.status == Status.NO_ROOT and np.isnan(sol.C)
    else:
        assert sol.C == roots[-1]  # the rule: the largest root
        assert sol.status in (Status.VALID, Status.VALID_ILL_CONDITIONED)
        if sol.status == Status.VALID:
            assert _reproduces(sol, eta, y_m, ratio)


def test_negative_ratio_two_roots_above_pi():
    # eta L = 5 (> pi), y_m = 0.9: R(C) starts at R0 = -0.409, dips, then rises to +inf.
    sol = solve_c(50.0, 0.9, -0.45)
    assert sol.n_roots == 2


def test_two_roots_for_a_positive_ratio_below_pi():
    # eta 9, y_m 0.9 (eta L = 0.9): R(C) rises from R0 = 0.137 to a maximum, then falls.
    sol = solve_c(9.0, 0.9, 0.3)
    assert sol.n_roots == 2 and sol.status == Status.VALID
    lo, hi = sol.roots[:2]
    assert lo == pytest.approx(3.51509014, rel=1e-7) and hi == pytest.approx(6.47599844, rel=1e-7)
    assert sol.C == hi
    for r in (lo, hi):
        assert _crosses(r, 9.0, 0.9, 0.3)


def test_two_roots_close_to_the_fold_are_both_found():
    # A ratio just below the maximum of R(C): both roots fall in one scan cell.
    C = np.linspace(4.0, 7.0, 30001)
    R = ratio_of_c(C, 9.0, 0.9)
    k = np.argmax(R)
    ratio = R[k] * (1 - 1e-6)
    sol = solve_c(9.0, 0.9, ratio)
    assert sol.n_roots == 2
    assert sol.roots[0] < C[k] < sol.roots[1]
    assert sol.roots[1] - sol.roots[0] < 0.02


def test_y_m_close_to_one_uses_the_series():
    mp.mp.dps = 40
    for x in [1e-8, 1e-4, 0.3, 0.74, 0.76, 2.0]:
        exact = mp.cos(mp.mpf(x)) - mp.sin(mp.mpf(x)) / mp.mpf(x)
        assert float(dg_factor(x)) == pytest.approx(float(exact), rel=4 * EPS)
    eta, y_m, ratio = 3.0, 1.0 - 1e-9, -0.1
    L = 1.0 - y_m
    sol = solve_c(eta, y_m, ratio)
    assert sol.status == Status.VALID and np.isfinite(sol.C)
    assert _reproduces(sol, eta, y_m, ratio)
    # Limit L -> 0: R = -L C* [I0(C) K1(C*) + I1(C*) K0(C)] (1 + O(eta^2 L)).
    C = float(sol.C)
    Cs = C * np.exp(-2.5 * y_m)
    limit = -L * Cs * (iv(0, C) * kv(1, Cs) + iv(1, Cs) * kv(0, C))
    assert ratio_of_c(C, eta, y_m) == pytest.approx(limit, rel=1e-7)
    assert float(sol.ratio_limit) == pytest.approx(-L, rel=1e-6)


def test_steep_crossing_is_flagged_ill_conditioned():
    # docs/model.md section 5: eta 12, y_m 0.85: R(C) falls from +1e6 to -3e6 near C = 27.77.
    # 27.766631426023316 from a 40-digit mpmath findroot of (13) at ratio -1.
    sol = solve_c(12.0, 0.85, -1.0)
    assert sol.status == Status.VALID_ILL_CONDITIONED
    assert float(sol.C) == pytest.approx(27.766631426023316, rel=1e-13)
    assert abs(float(sol.sensitivity)) < 1e-8
    # an ordinary point is not flagged
    assert solve_c(3.0, 0.9, -0.1).status == Status.VALID


def test_invalid_inputs_give_nan_and_a_status():
    sol = solve_c([3.0, 3.0, 3.0, 3.0, 0.0, -1.0, np.nan, 3.0, 3.0],
                  [0.0, 1.0, 1.2, np.nan, 0.9, 0.9, 0.9, 0.9, 0.9],
                  [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, np.nan, -np.inf])
    assert list(sol.status) == [Status.Y_M_OUT_OF_RANGE, Status.NO_COMPRESSIBLE_SOLUTION,
                                Status.NO_COMPRESSIBLE_SOLUTION, Status.Y_M_OUT_OF_RANGE,
                                Status.ETA_UNDEFINED, Status.ETA_UNDEFINED, Status.ETA_UNDEFINED,
                                Status.NO_ROOT, Status.NO_ROOT]
    assert np.isnan(sol.C).all()
    assert np.isnan(sol.ratio_limit[:7]).all() and np.isfinite(sol.ratio_limit[7:]).all()
    assert np.isnan(ratio_of_c([1.0, -1.0], [3.0, 3.0], [1.5, 0.9])).all()


def test_broadcast_shapes():
    sol = solve_c(np.array([3.0, 7.3, 9.0])[:, None], np.array([0.9, 0.93]), -1.0)
    assert sol.C.shape == (3, 2) and sol.roots.shape == (3, 2, MAX_ROOTS)
    assert sol.status.dtype == np.int8 and sol.n_roots.shape == (3, 2)


def test_vectorised_equals_point_by_point():
    rng = np.random.default_rng(7)
    n = 40
    eta = rng.uniform(1.0, 40.0, n)
    y_m = rng.uniform(0.5, 0.97, n)
    ratio = -(10.0 ** rng.uniform(-2, 12, n)) * rng.choice([1, 1, 1, -1], n)
    vec = solve_c(eta, y_m, ratio)
    for i in range(n):
        one = solve_c(eta[i], y_m[i], ratio[i])
        assert one.status == vec.status[i] and one.n_roots == vec.n_roots[i]
        np.testing.assert_allclose(one.roots, vec.roots[i], rtol=1e-14, equal_nan=True)
        np.testing.assert_allclose(one.C, vec.C[i], rtol=1e-14, equal_nan=True)
        np.testing.assert_allclose(one.sensitivity, vec.sensitivity[i], rtol=1e-8,
                                   equal_nan=True)
        assert one.ratio_limit == vec.ratio_limit[i]


@settings(max_examples=60, deadline=None)
@given(eta=st.floats(1.0, 12.0), y_m=st.floats(0.85, 0.97), u=st.floats(0.0, 1.0))
def test_random_ratios_below_R0_are_reproduced(eta, y_m, u):
    R0 = float(ratio_limit_small_c(eta, y_m))
    ratio = R0 - (R0 + 1e4) * u ** 3 - 1e-6  # in [-1e4, R0)
    sol = solve_c(eta, y_m, ratio)
    assert sol.status in (Status.VALID, Status.VALID_ILL_CONDITIONED)
    assert _crosses(float(sol.C), eta, y_m, ratio, sensitivity=float(sol.sensitivity))
    if sol.status == Status.VALID:
        assert _reproduces(sol, eta, y_m, ratio)


def _counting(monkeypatch, name):
    """Count the values at which ``ratio.<name>`` is evaluated."""
    from granflow_cli.model import ratio as ratio_module

    counts = []
    original = getattr(ratio_module, name)

    def counted(C, *args):
        counts.append(np.size(C))
        return original(C, *args)

    monkeypatch.setattr(ratio_module, name, counted)
    return counts


def test_refinement_needs_few_evaluations(monkeypatch):
    # Newton from the secant of the scan bracket, ending when the step is below the
    # rounding of C: about 3 evaluations of (13) and R' per point, never the ~50 of a
    # bisection restarted from the far end of the bracket by a rounding-level step.
    rng = np.random.default_rng(4)
    n = 2000
    eta, y_m = rng.uniform(2.0, 9.0, n), rng.uniform(0.88, 0.95, n)
    ratio = -10.0 ** rng.uniform(-1.0, 3.0, n)
    counts = _counting(monkeypatch, "_scaled_relation")
    sol = solve_c(eta, y_m, ratio)
    assert (sol.status == Status.VALID).all()
    assert sum(counts) / n <= 3.5 and len(counts) <= 12


def test_the_scan_is_shared_along_the_ratio_axis(monkeypatch):
    # A sweep's ratio axis (200 ratios at each of 2 (eta, y_m)) is scanned once per
    # (eta, y_m), with the values each point gets alone (test_batch_invariance.py).
    ratio = np.tile(-np.geomspace(0.1, 1000.0, 200), 2)
    eta, y_m = np.repeat([3.0, 7.3], 200), np.repeat([0.9, 0.92], 200)
    counts = _counting(monkeypatch, "_scaled_relation_only")
    sol = solve_c(eta, y_m, ratio)
    assert sum(counts[:1]) <= 2 * 70  # the scan: the first call
    for i in (0, 199, 200, 399):
        one = solve_c(eta[i], y_m[i], ratio[i])
        assert one.C.tobytes() == sol.C[i].tobytes()
