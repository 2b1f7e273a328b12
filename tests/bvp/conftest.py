"""Shared helpers for the phi-solve tests."""

import numpy as np
import pytest

from granflow_cli.model.closures import phi_bar, phi_max

#: Sweep-like grid: uniform on [0, 1] with both ends.
Y_GRID = np.linspace(0.0, 1.0, 201)


def dense_check_points(layer):
    """Uniform y plus log-spaced points into the surface layer (the sweep grid misses it)."""
    s = np.logspace(np.log10(layer) - 3.0, -1.0, 400)
    return np.sort(np.concatenate((np.linspace(0.0, 0.999, 1000), 1.0 - s)))


def pressure_from_phi(phi_at, s, phi_max, alpha_star, l_star):
    """p_c = Pi(phi) - l*^2 Pi'(phi) phi'' of (1b) at s = 1 - y, from phi alone.

    ``phi_at(s)`` evaluates the profile at distances s from the surface; phi'' is the
    4th-order central difference with step s/100.
    """
    h = 1e-2 * s
    f = phi_at(s + h * np.arange(-2, 3))
    d2 = (-f[0] + 16 * f[1] - 30 * f[2] + 16 * f[3] - f[4]) / (12 * h**2)
    phi = f[2]
    e = phi_max - phi
    pi = alpha_star * phi**2 / e**5
    dpi = alpha_star * phi * (2 * phi_max + 3 * phi) / e**6
    return pi - l_star**2 * dpi * d2


def fits(theta):
    return float(phi_max(theta)), float(phi_bar(theta))


@pytest.fixture(scope="session")
def solve_cache():
    """Session cache of regular solves keyed by (theta, l*, tol, solver): each is solved
    once."""
    from granflow_cli.bvp import solve_phi
    cache = {}

    def get(theta, l_star, tol=1e-6, solver="fast"):
        key = (theta, l_star, tol, solver)
        if key not in cache:
            cache[key] = solve_phi(*fits(theta), l_star, y=Y_GRID, tol=tol, solver=solver)
        return cache[key]

    return get
