"""Closures (8a), (8b), (7a), (10b) and the asymptotic profile (7)."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from granflow_cli.model import (Status, eta_from_material, matching_point, phi_asymptotic,
                                phi_bar, phi_max, phi_regime)


def test_fits_are_the_papers_lines_in_tan_theta():
    t = np.tan(np.deg2rad(30.0))
    assert phi_max(30.0) == pytest.approx(-0.3929 * t + 0.9356, rel=1e-15)
    assert phi_bar(30.0) == pytest.approx(-0.5329 * t + 0.9813, rel=1e-15)


def test_y_m_at_23_75_deg_is_0_958_not_the_papers_0_92():
    # docs/model.md section 3.2: the fits give y_m = 0.958 at 23.75 deg (the paper's figure 7 says 0.92).
    y_m = matching_point(phi_max(23.75), phi_bar(23.75))
    assert y_m == pytest.approx(0.958, abs=5e-4)


def test_compressible_threshold_near_18_07_deg():
    theta_c = brentq(lambda th: phi_bar(th) - phi_max(th), 5.0, 40.0, xtol=1e-12)
    assert theta_c == pytest.approx(18.07, abs=0.01)
    status = phi_regime(phi_max([15.0, 18.0, 18.2, 30.0]), phi_bar([15.0, 18.0, 18.2, 30.0]))
    assert list(status) == [Status.NO_COMPRESSIBLE_SOLUTION, Status.NO_COMPRESSIBLE_SOLUTION,
                            Status.VALID, Status.VALID]


def test_regime_flags_y_m_non_positive_and_nan():
    status = phi_regime([0.8, 0.8, np.nan], [0.39, 0.41, 0.5])
    assert list(status) == [Status.Y_M_OUT_OF_RANGE, Status.VALID,
                            Status.NO_COMPRESSIBLE_SOLUTION]


@pytest.mark.parametrize("theta", [20.0, 25.0, 30.0, 36.0])
def test_asymptotic_profile_conserves_mass_and_meets_boundary_conditions(theta):
    pm, pb = phi_max(theta), phi_bar(theta)
    y_m = matching_point(pm, pb)
    profile = lambda y: phi_asymptotic(np.array([y]), pm, pb)[0]
    mass = quad(profile, 0.0, y_m)[0] + quad(profile, y_m, 1.0)[0]
    assert mass == pytest.approx(pb, rel=1e-12)
    phi = phi_asymptotic(np.array([0.0, y_m, 1.0]), pm, pb)
    assert phi[0] == pm and phi[2] == 0.0
    # continuity at y_m: the outer line (7c) meets phi_max there
    outer_at_ym = pm**2 * (1 - y_m) / (2 * (pm - pb))
    assert outer_at_ym == pytest.approx(pm, rel=1e-13)


def test_asymptotic_profile_is_nan_without_a_compressible_solution():
    phi = phi_asymptotic(np.linspace(0, 1, 5), phi_max(15.0), phi_bar(15.0))
    assert np.isnan(phi).all()


def test_asymptotic_profile_broadcasts_over_points():
    theta = np.array([20.0, 25.0, 30.0])
    phi = phi_asymptotic(np.linspace(0, 1, 11), phi_max(theta), phi_bar(theta))
    assert phi.shape == (3, 11)


def test_eta_from_material_value_and_flags():
    theta, mu_s, l, a = 30.0, 0.4, 0.01, 1e-3
    pm, pb = phi_max(theta), phi_bar(theta)
    eta, status = eta_from_material(theta, mu_s, l, a, pm, pb)
    expected = np.sqrt((np.tan(np.pi / 6) - mu_s) * pm**3 * (pm - pb) / (mu_s * l**2 * a))
    assert eta == pytest.approx(expected, rel=1e-14) and status == Status.VALID
    # tan(theta) <= mu_s: no flow, eta undefined
    eta, status = eta_from_material(20.0, 0.5, l, a, phi_max(20.0), phi_bar(20.0))
    assert np.isnan(eta) and status == Status.ETA_UNDEFINED
    # phi_bar >= phi_max: radicand negative
    eta, status = eta_from_material(15.0, 0.1, l, a, phi_max(15.0), phi_bar(15.0))
    assert np.isnan(eta) and status == Status.ETA_UNDEFINED
