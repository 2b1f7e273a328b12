"""The error bounds of C (13), u (12) and ratio_full (7.4) against mpmath, and the
accuracy target: bounds at least the true error, at most 100 times it where it exceeds
1e-14, and the error of every valid entry within rtol (rtol 1e-3, 1e-6, 1e-9).

A moderate grid of the hard cases (near R0, large C, the steep crossing at eta 12, y_m
0.85); ``python -m granflow_cli.bench.accuracy`` runs the 200-point one, with eta L
just below pi, whose mpmath references take seconds each.
"""

import numpy as np
import pytest

from granflow_cli.bench.accuracy import point_references, reference_c
from granflow_cli.model import accuracy
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.model.ratio import ratio_limit_small_c, solve_c
from granflow_cli.model.reference_full import ratio_full_mp
from granflow_cli.model.status import Status, is_usable
from granflow_cli.model.velocity import u_profile, u_profile_bounded

Y = np.linspace(0.0, 1.0, 41)


def _grid():
    pts = []
    for eta in (3.0, 7.3, 12.0):
        for y_m in (0.85, 0.93):
            r0 = float(ratio_limit_small_c(eta, y_m))
            pts += [(eta, y_m, r) for r in (-0.1, -1.0, -1e4, -1e30, 1e3)]
            pts += [(eta, y_m, r0 * (1 + d)) for d in (1e-3, 1e-7)]
    return tuple(np.array(v) for v in zip(*pts))


@pytest.fixture(scope="module")
def grid():
    eta, y_m, ratio = _grid()
    return eta, y_m, ratio, point_references(eta, y_m, ratio, Y)


def _errors(out, refs):
    C_ref, u_ref = refs
    with np.errstate(all="ignore"):
        c_err = np.abs(out["C"] / C_ref - 1.0)
        u_err = np.max(np.abs(out["u"] - u_ref), axis=1) / np.abs(u_ref[:, -1])
    return c_err, u_err


@pytest.mark.parametrize("rtol", [None, 1e-3, 1e-6, 1e-9])
def test_bounds_hold_are_tight_and_valid_entries_meet_rtol(grid, rtol):
    eta, y_m, ratio, refs = grid
    out = accuracy.resolve_points(Y, eta, y_m, ratio, -1.0, rtol)
    c_err, u_err = _errors(out, refs)
    have = np.isfinite(refs[0])
    assert have.sum() >= 30  # the grid's roots, with their references
    # the hard cases are in the grid: C few-digit near R0, large C, the steep crossing
    assert np.nanmax(out["solution"].sensitivity[have]) > 1e5
    assert np.nanmax(out["C"][have]) > 70
    for err, bound in ((c_err, out["C_error_bound"]), (u_err, out["u_error_bound"])):
        err, bound = err[have], bound[have]
        assert np.all(err <= bound), (err[err > bound], bound[err > bound])
        big = err > 1e-14
        assert np.all(bound[big] <= 100 * err[big]), bound[big] / err[big]
        if rtol is not None:
            valid = is_usable(out["status"][have])
            assert np.all(err[valid] <= rtol)
            assert np.all(bound[valid] <= rtol)


def test_without_rtol_the_values_are_those_of_solve_c_and_u_profile(grid):
    eta, y_m, ratio, _ = grid
    out = accuracy.resolve_points(Y, eta, y_m, ratio, -1.0, None)
    sol = solve_c(eta, y_m, ratio)
    np.testing.assert_array_equal(out["C"], sol.C)
    np.testing.assert_array_equal(out["status"], sol.status)
    ok = is_usable(sol.status)
    np.testing.assert_array_equal(out["u"][ok], u_profile(Y, sol.C[ok], eta[ok], y_m[ok],
                                                          -1.0, ratio=ratio[ok]))
    assert not out["redone"].any() and not out["reasons"]


def test_a_looser_rtol_does_less_work_and_records_it():
    eta, y_m, ratio = 7.3, 0.92, -1.0
    # Newton stops early: the root moves by less than rtol / 100 and its bound says so
    tight, loose = solve_c(eta, y_m, ratio), solve_c(eta, y_m, ratio, rtol=1e-3)
    assert abs(loose.C / tight.C - 1) <= 1e-5 and loose.error_bound <= 1e-3
    # wider panels: fewer of them, and the profile within its bound of the tight one
    C = np.array([tight.C])
    u_tight, _ = u_profile_bounded(Y, C, eta, y_m, ratio=ratio)
    u_loose, bound = u_profile_bounded(Y, C, eta, y_m, ratio=ratio, rtol=1e-3)
    assert 0 < np.max(np.abs(u_loose - u_tight)) / abs(u_tight[0, -1]) <= bound[0] <= 1e-3
    from granflow_cli.model.velocity import PANEL_LAMBDA_H, panel_lambda

    assert panel_lambda(None) == PANEL_LAMBDA_H < panel_lambda(1e-9) < panel_lambda(1e-3)


def test_an_entry_above_rtol_is_redone_in_mpmath():
    eta, y_m = 3.0, 0.9
    ratio = float(ratio_limit_small_c(eta, y_m)) * (1 + 1e-9)  # C has ~6 digits
    plain = solve_c(eta, y_m, ratio)
    assert plain.error_bound > 1e-9
    out = accuracy.resolve_points(Y, np.array([eta]), np.array([y_m]), np.array([ratio]),
                                  -1.0, 1e-9)
    assert out["redone"][0] and out["C_error_bound"][0] <= 1e-9
    exact = float(reference_c(eta, y_m, ratio, plain.C))
    assert abs(out["C"][0] / exact - 1) <= 1e-15  # the mpmath root, rounded
    assert is_usable(out["status"][0])


def test_an_entry_the_reference_cannot_redo_is_not_resolved_with_its_reason():
    # eta L just below pi: C ~ 1300, where the mpmath closed form of u is not tried;
    # at rtol 1e-13 the float64 u's bound (its rounding at large C) is above it
    eta, y_m, ratio = np.pi * 0.97 / 0.1, 0.9, -1.0
    out = accuracy.resolve_points(Y, np.array([eta]), np.array([y_m]), np.array([ratio]),
                                  -1.0, 1e-13)
    assert out["C"][0] > accuracy.REFERENCE_C_MAX
    assert out["u_error_bound"][0] > 1e-13
    assert out["status"][0] == Status.NOT_RESOLVED
    assert "C = " in out["reasons"][0] and "mpmath" in out["reasons"][0]
    assert np.isfinite(out["u"][0]).all() and np.isfinite(out["C_error_bound"][0])


def test_ratio_full_bound_holds_and_the_redo_uses_mpmath():
    eta, y_m = (v.ravel() for v in np.meshgrid(np.geomspace(0.05, 150, 15),
                                               (0.5, 0.9, 0.97, 0.99)))
    full = full_velocity_asymptotic(np.ones(1), eta, y_m, compare=False)
    keep = np.isfinite(full.ratio_full)
    assert keep.sum() >= 30
    ref = np.array([float(ratio_full_mp(e, m)) for e, m in zip(eta[keep], y_m[keep])])
    err = np.abs(full.ratio_full[keep] / ref - 1)
    bound = full.ratio_full_error_bound[keep]
    assert np.all(err <= bound)
    assert np.all(bound <= 1e-12)  # not a bound that always says 1e-3
    assert np.all(np.isnan(full.ratio_full_error_bound[~keep]))
    ratio, b = full.ratio_full[keep].copy(), bound.copy()
    worst = int(np.argmax(b))
    redone = accuracy.resolve_ratio_full(eta[keep], y_m[keep], ratio, b, 0.5 * bound[worst])
    assert worst in redone and b[worst] <= 0.5 * bound[worst]
    assert abs(ratio[worst] / ref[worst] - 1) <= 2.3e-16
