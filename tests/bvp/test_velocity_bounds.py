"""The error bounds of the full velocity on the numerical phi (docs/bvp.md section 11):
above the error against the second methods (solve_bvp at tol 1e-10 and the
piecewise-Chebyshev velocity), and not far above it; the march's steps follow rtol."""

import functools

import numpy as np
import pytest

from granflow_cli.bvp import solve_phi
from granflow_cli.bvp.velocity import (COLLOCATION_KH, COLLOCATION_SUBSTEPS, march_steps,
                                       solve_full_velocity, velocity_bounds)
from granflow_cli.model.closures import phi_bar, phi_max

Y = np.linspace(0.0, 1.0, 101)
MU_S = 0.38
#: a monotone flow (theta 21, l* 3), reversing ones at l* 0.01 (where the u bound is
#: tightest, docs/bvp.md section 11) and 0.3, and a steep inclination
CASES = [(21.0, 3.0), (25.0, 0.01), (31.0, 0.3), (45.0, 1.0)]


@functools.lru_cache(maxsize=None)
def _reference(theta, l_star):
    ref = solve_phi(float(phi_max(theta)), float(phi_bar(theta)), l_star, y=Y, tol=1e-10,
                    solver="scipy")
    assert ref.status == 0
    return ref, solve_full_velocity(ref, theta, MU_S, y=Y, method="reference")


@pytest.mark.parametrize("tol, kh", [(1e-6, COLLOCATION_KH), (1e-3, 0.2)])
@pytest.mark.parametrize("theta, l_star", CASES)
def test_the_velocity_bounds_hold_and_are_within_100x(theta, l_star, tol, kh):
    ref, full_ref = _reference(theta, l_star)
    solution = solve_phi(float(phi_max(theta)), float(phi_bar(theta)), l_star, y=Y, tol=tol)
    steps = dict(kh_max=kh, min_substeps=COLLOCATION_SUBSTEPS if kh == COLLOCATION_KH else 3)
    full = solve_full_velocity(solution, theta, MU_S, y=Y, **steps)
    bounds = velocity_bounds(solution, full, theta, MU_S, y=Y, **steps)
    assert full.monotone == full_ref.monotone and bounds.same_verdict
    # u relative to |u(1)|: its shape u/u(1) and its scale u(1), which the phi's error
    # moves most in a reversing flow (2.3e-7 at l* = 0.01, tol 1e-6, where u/u(1) is
    # within 2.8e-9: a bound of u/u(1) alone, as before, did not hold for u)
    shape_error = np.max(np.abs(full.u_normalized - full_ref.u_normalized))
    u_error = np.max(np.abs(full.u - full_ref.u)) / abs(full_ref.u_surface)
    assert shape_error <= bounds.u
    assert u_error <= bounds.u <= 100.0 * u_error
    if full_ref.monotone:
        ratio_error = abs(full.ratio / full_ref.ratio - 1.0)
        assert ratio_error <= bounds.ratio <= 100.0 * ratio_error
    else:
        assert np.isnan(bounds.ratio)


def test_no_coarse_solve_no_bound():
    # solve_bvp keeps no coarse solve: its velocity has no bound (NaN), never a made-up one
    theta, l_star = 25.0, 0.1
    solution = solve_phi(float(phi_max(theta)), float(phi_bar(theta)), l_star, y=Y,
                         solver="scipy")
    full = solve_full_velocity(solution, theta, MU_S, y=Y)
    bounds = velocity_bounds(solution, full, theta, MU_S, y=Y)
    assert np.isnan(bounds.ratio) and np.isnan(bounds.u)


def test_the_march_loosens_with_rtol_and_keeps_the_defaults_below_1e_6():
    assert march_steps(None) == (COLLOCATION_KH, COLLOCATION_SUBSTEPS)
    assert march_steps(1e-9) == march_steps(1e-6) == (COLLOCATION_KH, COLLOCATION_SUBSTEPS)
    steps = [march_steps(r) for r in (1e-6, 1e-5, 1e-4, 1e-3, 1e-1)]
    assert all(a[0] <= b[0] and a[1] >= b[1] for a, b in zip(steps, steps[1:]))
    assert march_steps(1e-3) == march_steps(1e-1) == (0.2, 3)


@pytest.mark.parametrize("rtol", [1e-3, 1e-6])
@pytest.mark.parametrize("theta, l_star", [(21.0, 0.01), (30.0, 1e-3), (50.0, 1.0),
                                           (21.0, 1.0)])
def test_the_march_keeps_its_own_error_below_a_tenth_of_rtol(theta, l_star, rtol):
    """march_steps(rtol) against the march with 8 times the steps on the same phi (at
    tol = rtol): u/u(1), ln u(1) and, where monotone, the ratio (measured on 30 (theta,
    l*): at most 1.0e-5 at rtol 1e-3, 1.1e-8 at 1e-6).  Three of these flows reverse (at
    theta 21 deg, l* 0.01, deep in the layer), one is monotone."""
    solution = solve_phi(float(phi_max(theta)), float(phi_bar(theta)), l_star, y=Y, tol=rtol)
    kh, substeps = march_steps(rtol)
    full = solve_full_velocity(solution, theta, MU_S, y=Y, kh_max=kh, min_substeps=substeps)
    fine = solve_full_velocity(solution, theta, MU_S, y=Y, kh_max=kh / 8,
                               min_substeps=8 * substeps)
    assert full.monotone == fine.monotone == (l_star == 1.0 and theta == 21.0)
    assert np.max(np.abs(full.u_normalized - fine.u_normalized)) < rtol / 10
    assert abs(full.log_abs_u_surface - fine.log_abs_u_surface) < rtol / 10
    if full.monotone:
        assert abs(full.ratio / fine.ratio - 1.0) < rtol / 10
