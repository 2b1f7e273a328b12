"""Numerical volume fraction phi(y): the BVP (4a) + (1b) + (2), solved well-posed.

Public API (CONTRACTS.md):

* :func:`solve_phi` -- one solve per (theta, l*, [alpha*], tol) -> :class:`PhiSolution`;
* :func:`implied_depth` -- layer depth H from alpha* = alpha / (rho_s g H cos theta);
* :func:`explicit_profile` -- the explicit l* = 0 solution (the first guess);
* :func:`solve_full_velocity` -- the full model's velocity (4b) on a solved phi ->
  :class:`FullVelocitySolution`; :func:`eta_bvp`, :func:`compare_bvp` ((12) against it).

Imports only numpy, scipy and granflow_cli.model.  See docs/bvp.md for the formulation.
"""

from .api import METHODS, MODES, solve_phi
from .guess import explicit_xi, layer_thickness_estimate
from .solution import DensePhi, PhiSolution, implied_depth
from .velocity import (FullVelocitySolution, compare_bvp, eta_bvp,
                       solve_full_velocity)


def explicit_profile(y, alpha_star, phi_max):
    """phi(y) of the explicit l* = 0 solution (docs/bvp.md section 3), for given alpha*.

    ``1 - y = alpha* [phi_max/e^5 - 3/(4e^4) - 1/(4 phi_max^4)]``, ``e = phi_max - phi``.
    """
    import numpy as np

    from .equations import phi_from_xi
    y = np.asarray(y, float)
    s = 1.0 - y
    out = np.zeros_like(y)
    inner = s > 0
    out[inner] = phi_from_xi(explicit_xi(s[inner], alpha_star, phi_max), phi_max)[0]
    return out


__all__ = ["solve_phi", "PhiSolution", "DensePhi", "implied_depth", "explicit_profile",
           "layer_thickness_estimate", "MODES", "METHODS",
           "solve_full_velocity", "FullVelocitySolution", "eta_bvp", "compare_bvp"]
