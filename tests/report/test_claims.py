"""Each claim row's number comes from a computation: perturb an input and it moves, and it
agrees with an independent computation (closed forms, finite differences, mpmath)."""

import math

import numpy as np
import pytest

from granflow_cli.model import closures
from granflow_cli.model.ratio import solve_c
from granflow_cli.model.velocity import u_profile
from granflow_cli.report import claims
from granflow_cli.sweep.config import Closure


def test_l2_rows_come_from_solve_phi_and_follow_the_closure():
    default = claims.claim_l2_errors(paper={15.0: 0.04, 25.0: 0.02}, l_stars=(0.01,), tol=1e-3)
    no_solution, at_25 = default
    assert no_solution.granflow == "no solution" and no_solution.verdict == claims.NOT_REPRODUCED
    assert "no compressible solution" in no_solution.reason
    # docs/bvp.md section 6 quotes 0.1197 at 25 deg, l* = 0.01 (tol 1e-6); this tol 1e-3
    # solve gives 0.119724: within the quoting's 5e-5, and 1e-5 for the looser tolerance
    assert at_25.values["l2_l*=0.01"] == pytest.approx(0.1197, abs=6e-5)
    # Shift phi_bar's intercept so that 15 deg has a compressible solution: the row must now
    # carry a number, and 25 deg's number must change.
    shifted = Closure(phi_bar_intercept=0.95)
    row_15, row_25 = claims.claim_l2_errors(paper={15.0: 0.04, 25.0: 0.02}, l_stars=(0.01,),
                                            closure=shifted, tol=1e-3)
    assert np.isfinite(row_15.values["l2_l*=0.01"])
    assert row_15.granflow != "no solution"
    assert abs(row_25.values["l2_l*=0.01"] - at_25.values["l2_l*=0.01"]) > 1e-3


def test_each_l2_row_computes_its_own_reason():
    rows = claims.claim_l2_errors(paper={20.0: 0.02, 30.0: 0.02}, l_stars=(0.01,), tol=1e-3)
    assert [r.verdict for r in rows] == [claims.NOT_REPRODUCED] * 2
    assert rows[0].reason != rows[1].reason
    for row in rows:
        best = row.values["l2_l*=0.01"]
        assert f"closest {best:.3f} (l* = 0.01) is {best - 0.02:.3f} from" in row.reason
        assert "does not converge" not in row.reason


def test_y_m_band_matches_the_closed_form_and_moves_with_the_fits():
    (row,) = claims.claim_y_m_band()
    v = row.values
    # phi_max = phi_bar where tan(theta) = (0.9813 - 0.9356) / (0.5329 - 0.3929)
    assert v["threshold_deg"] == pytest.approx(math.degrees(math.atan(0.0457 / 0.14)), rel=1e-12)
    for theta, level in ((v["band_theta_from"], 0.93), (v["band_theta_to"], 0.90)):
        pm, pb = closures.phi_max(theta), closures.phi_bar(theta)
        assert closures.matching_point(pm, pb) == pytest.approx(level, abs=1e-9)
    assert v["y_m_at_23.75"] == pytest.approx(
        closures.matching_point(closures.phi_max(23.75), closures.phi_bar(23.75)), rel=1e-14)
    assert row.verdict == claims.NOT_REPRODUCED
    (moved,) = claims.claim_y_m_band(closure=Closure(phi_bar_intercept=0.99))
    assert moved.values["band_theta_from"] > v["band_theta_from"] + 0.5
    assert moved.granflow != row.granflow


def test_eta_balance_is_a_root_of_the_c_difference():
    rows = claims.claim_eta_balance(ratios=(-1.0, -100.0))
    for row in rows:
        eta = row.values["eta_crossing"]
        c_a = float(solve_c(eta, 0.90, row.values["ratio"]).C)
        c_b = float(solve_c(eta, 0.93, row.values["ratio"]).C)
        assert c_a == pytest.approx(c_b, rel=1e-8)
    # docs/model.md section 6 (40-digit mpmath): 6.19 at ratio -1, 7.49 at ratio -100
    assert [round(r.values["eta_crossing"], 2) for r in rows] == [6.19, 7.49]
    # the verdict follows the measured difference at eta 7.3, not a list
    assert [r.verdict for r in rows] == [claims.NOT_REPRODUCED, claims.REPRODUCED]
    assert rows[0].values["rel_diff_at_paper_eta"] > claims.BALANCE_REL_DIFF


def test_eta_balance_agrees_with_the_mpmath_reference():
    from granflow_cli.model.reference import solve_c_mp

    eta = claims.balance_eta(-10.0)
    c_a = float(solve_c_mp(eta, 0.90, -10.0, dps=30))
    c_b = float(solve_c_mp(eta, 0.93, -10.0, dps=30))
    assert c_a == pytest.approx(c_b, rel=1e-9)


def test_analytic_u_second_derivative_matches_finite_differences_of_u_profile():
    eta, y_m, ratio = 7.3, 0.92, -0.1
    C = float(solve_c(eta, y_m, ratio).C)
    h = 1e-3
    y = np.array([0.1, 0.333, 0.6, 0.95])
    grid = np.sort(np.concatenate([y - h, y, y + h, [0.0, 1.0]]))
    u = u_profile(grid, C, eta, y_m, ratio=ratio)
    index = np.searchsorted(grid, y)
    fd = (u[index + 1] - 2 * u[index] + u[index - 1]) / h**2
    exact = claims.u_second_derivative(y, C, eta, y_m, ratio)
    assert fd == pytest.approx(exact, rel=1e-4, abs=1e-6)


def test_concave_envelope_gap_of_known_shapes():
    y = np.linspace(0.0, 1.0, 1001)
    assert claims.concave_envelope_gap(y, np.sqrt(y)) == pytest.approx(0.0, abs=1e-12)
    # y^2 is convex: its concave envelope is the chord y, the gap max(y - y^2) = 1/4
    assert claims.concave_envelope_gap(y, y**2) == pytest.approx(0.25, abs=1e-6)


def test_fig7_trend_row_from_the_profiles():
    (row,) = claims.claim_fig7_trend()
    v = row.values
    assert v["gap_-0.1"] > claims.S_SHAPED_GAP > claims.CONCAVE_GAP > v["gap_-100"]
    assert v["gap_-0.1"] > v["gap_-1"] > v["gap_-10"] > v["gap_-100"]
    assert 0.0 < v["inflection_-0.1"] < claims.FIG7_Y_M
    assert row.verdict == claims.REPRODUCED
    # At eta = 3 the trend is measured again, with different numbers
    (other,) = claims.claim_fig7_trend(eta=3.0)
    assert other.values["gap_-0.1"] != pytest.approx(v["gap_-0.1"], rel=1e-3)


def test_corrections_measure_the_residuals_the_fixes_remove():
    eta, y_m, g = 7.3, 0.92, -1.0
    rows = {r.claim.split()[0]: r for r in claims.claim_corrections(eta=eta, y_m=y_m)}
    assert {r.verdict for r in rows.values()} == {claims.CORRECTED}
    b = rows["(12b)"].values
    # printed (12b): u' = (g/sqrt eta) sin(sqrt(eta)(1-y)), so
    # u''' + eta^2 u' = (g/sqrt eta)(eta^2 - eta) sin(sqrt(eta)(1-y)); largest of the four
    # points y_m + k L/4 (k = 1..4) is at k = 1.
    L = 1.0 - y_m
    expected = abs(g / math.sqrt(eta) * (eta**2 - eta) * math.sin(math.sqrt(eta) * 0.75 * L))
    assert b["residual_printed"] == pytest.approx(expected, rel=1e-10)
    assert b["residual_fixed"] < 1e-20
    assert b["upp1_printed"] == pytest.approx(-g, rel=1e-12)
    assert b["upp1_fixed"] == pytest.approx(g, rel=1e-12)
    jump = g / math.sqrt(eta) * math.sin(math.sqrt(eta) * L) + g / eta * math.sin(eta * L)
    assert b["jump_printed"] == pytest.approx(jump, rel=1e-9)
    a = rows["(12a)"].values
    assert abs(a["u0_printed"]) > 1.0 and a["fixed_vs_reference"] < 1e-12
    assert a["gamma_b"] == pytest.approx(1.0, rel=1e-12)  # ratio -1, gamma_s' = -1
    four = rows["(4b)"].values
    assert four["residual_9"] < 1e-20 and four["residual_printed_4b"] > 0.1
