"""The full model's rows of the claims table, each against a check the row did not compute:
direct calls of the physics (solve_phi, solve_full_velocity, eta_bvp, compare_bvp,
full_velocity_asymptotic) and status lookups at the roots found."""

import math

import numpy as np
import pytest

from granflow_cli import run
from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import compare_bvp, eta_bvp, solve_full_velocity
from granflow_cli.model import closures
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.model.status import Status
from granflow_cli.report import claims, full_claims
from tests.plot.sweep_files import FULL_MAP_CONFIG, FULL_PAPER_CONFIG

MU_S = 0.38
Y3 = np.linspace(0.0, 1.0, 3)


@pytest.fixture(scope="module")
def full_paper():
    return run(FULL_PAPER_CONFIG)


@pytest.fixture(scope="module")
def full_map():
    return run(FULL_MAP_CONFIG)


def direct(theta, l_star):
    """The phi solve and the full velocity at (theta, l*), as a user would call them."""
    phi_max, phi_bar = closures.phi_max(theta), closures.phi_bar(theta)
    solution = solve_phi(phi_max, phi_bar, l_star, y=Y3, tol=1e-6)
    return solution, solve_full_velocity(solution, theta, MU_S, y=Y3), phi_bar


@pytest.fixture(scope="module")
def direct_map(full_map):
    """``{(theta, l): (solution, full, phi_bar)}`` over the map's grid."""
    return {(float(t), float(l)): direct(float(t), float(l))
            for t in full_map["theta"].values for l in full_map["l"].values}


def test_eta_row_is_the_eta_of_10b_at_the_solved_alpha(full_map, direct_map):
    (row,) = full_claims.claim_eta_bvp(full_map, MU_S)
    etas = {key: eta_bvp(key[0], MU_S, solution, phi_bar)[0]
            for key, (solution, _, phi_bar) in direct_map.items()}
    finite = [v for v in etas.values() if np.isfinite(v)]
    assert row.values["eta_min"] == pytest.approx(min(finite), rel=1e-9)
    assert row.values["eta_max"] == pytest.approx(max(finite), rel=1e-9)
    monotone = [etas[k] for k, (_, full, _) in direct_map.items() if full.status == Status.VALID]
    assert row.values["eta_monotone_min"] == pytest.approx(min(monotone), rel=1e-9)
    # eta is thousands, nowhere in 3-9 on the map
    assert row.values["n_in_paper_range"] == 0 and min(finite) > 100
    assert row.verdict == claims.NOT_REPRODUCED
    # the inclination the row gives for eta = 9: a direct phi solve there gives 9
    theta = row.values["theta_eta_reaches_max"]
    assert 0 < theta - math.degrees(math.atan(MU_S)) < 1e-3
    solution, _, phi_bar = direct(theta, full_claims.L_FAVOURABLE[0])
    assert eta_bvp(theta, MU_S, solution, phi_bar)[0] == pytest.approx(9.0, rel=1e-4)
    assert f"mu_s = {MU_S:g}" in row.reason and "Pouliquen" in row.reason


def test_ratio_row_is_the_full_models_ratio_on_both_phis(full_paper, full_map, direct_map):
    (row,) = full_claims.claim_ratio_full(full_paper, full_map)
    y_m = np.repeat(full_paper["y_m"].values, full_paper.sizes["eta"])
    eta = np.tile(full_paper["eta"].values, full_paper.sizes["y_m"])
    on_7 = full_velocity_asymptotic(Y3, eta, y_m, compare=False).ratio_full
    assert row.values["ratio_7_min"] == pytest.approx(on_7.min(), rel=1e-12)
    assert row.values["ratio_7_max"] == pytest.approx(on_7.max(), rel=1e-12)
    on_bvp = [full.ratio for _, full, _ in direct_map.values() if full.status == Status.VALID]
    assert row.values["n_bvp"] == len(on_bvp) == 4
    assert row.values["ratio_bvp_min"] == pytest.approx(min(on_bvp), rel=1e-6)
    assert row.values["ratio_bvp_max"] == pytest.approx(max(on_bvp), rel=1e-6)
    # |ratio| < 1: of the paper's -0.1 .. -100 at most -0.1 is reachable (not on this
    # small map, whose monotone ratios reach -0.14)
    assert row.values["max_abs_ratio"] < 1
    assert row.verdict == claims.NOT_REPRODUCED
    every = np.concatenate([on_7, on_bvp])
    assert not any(every.min() <= r <= every.max() for r in full_claims.PAPER_RATIOS)
    assert "-0.1, -1, -10, -100, none lie in the implied range" in row.reason


def test_band_row_edges_and_l_min_hold_at_a_direct_status_lookup():
    (row,) = full_claims.claim_monotone_band(MU_S, fractions=(0.5,), l_favourable=(100.0, 1000.0))
    values = row.values
    lower, upper = values["lower_deg"], values["upper_deg"]
    assert lower == pytest.approx(math.degrees(math.atan(MU_S)), rel=1e-14)
    assert 21.0 < upper < 23.75  # the paper's figure 7 lies outside
    assert values["upper_moved_deg"] < 1e-4
    # the edge: monotone just below it, reversing just above, at l* = 1000
    assert direct(upper - 0.01, 1000.0)[1].status == Status.VALID
    assert direct(upper + 0.01, 1000.0)[1].status == Status.FLOW_REVERSAL
    (theta, l_min), = values["l_star_min"].items()
    assert theta == pytest.approx(0.5 * (lower + upper))
    assert direct(theta, 1.02 * l_min)[1].status == Status.VALID
    assert direct(theta, l_min / 1.02)[1].status == Status.FLOW_REVERSAL
    # the scan behind it is the statuses a direct lookup gives
    for l_star, status in values["scans"][theta].items():
        assert status == direct(theta, l_star)[1].status, l_star
    assert values["sign_changes"][theta] == 1
    assert row.verdict == claims.NOT_REPRODUCED
    assert f"{upper:.3f}" in row.granflow and f"{l_min:.3g}" in row.granflow


def test_l_min_agrees_with_the_maps_statuses(full_map):
    # the map's statuses at 21 deg: reversing at l* = 0.03, monotone at 1 and 30
    statuses = full_map["velocity_status_bvp"].sel(theta=21.0).values
    assert statuses[0] == Status.FLOW_REVERSAL and all(s != Status.FLOW_REVERSAL
                                                       for s in statuses[1:])
    l_min, scan, changes = full_claims.l_star_min(21.0, MU_S, scan=full_map["l"].values)
    assert [scan[l] == Status.FLOW_REVERSAL for l in full_map["l"].values] == \
        [True, False, False]
    assert 0.03 < l_min < 1.0 and changes == 1


def test_u_l2_rows_are_the_files_and_direct_comparisons(full_paper, full_map, direct_map):
    on_7, on_bvp = full_claims.claim_u_l2(full_paper, full_map)
    y_m = np.repeat(full_paper["y_m"].values, full_paper.sizes["eta"])
    eta = np.tile(full_paper["eta"].values, full_paper.sizes["y_m"])
    expected = full_velocity_asymptotic(Y3, eta, y_m).u_l2_error
    got = [on_7.values["u_l2"][(float(a), float(b))] for a, b in zip(y_m, eta)]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert on_7.verdict == claims.NOT_REPRODUCED and min(got) > full_claims.U_L2_CLOSE
    compared = [compare_bvp(full, key[0], MU_S, solution, phi_bar).u_l2_error
                for key, (solution, full, phi_bar) in direct_map.items()
                if full.status == Status.VALID]
    compared = [v for v in compared if np.isfinite(v)]
    assert on_bvp.values["n"] == len(compared) == 2
    assert on_bvp.values["min"] == pytest.approx(min(compared), rel=1e-6)
    assert on_bvp.values["max"] == pytest.approx(max(compared), rel=1e-6)
    assert on_bvp.values["no_comparison"] == {"no_root_at_ratio_full": 2}
    # the criterion is a parameter: with a loose one (12) "is" the model on phi (7)
    loose, _ = full_claims.claim_u_l2(full_paper, full_map, close=1.0)
    assert loose.verdict == claims.REPRODUCED


def test_the_full_rows_are_marked_and_can_be_left_out(full_paper, full_map, monkeypatch):
    monkeypatch.setattr(full_claims, "BAND_FRACTIONS", (0.5,))
    monkeypatch.setattr(full_claims, "L_FAVOURABLE", (1000.0,))
    monkeypatch.setattr(full_claims, "L_SCAN", (0.01, 1.0))
    rows = full_claims.full_velocity_claims(full_paper, full_map)
    assert len(rows) == 5 and {row.section for row in rows} == {full_claims.FULL_VELOCITY}
    base = claims.all_claims(full_velocity=False)
    assert len(base) == 13 and not any(row.section for row in base)
