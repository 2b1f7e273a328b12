"""Public entry point of the numerical phi solve: :func:`solve_phi`."""

import time

import numpy as np

from granflow_cli.model.closures import phi_regime
from granflow_cli.model.status import MESSAGES, Status

from .regular import solve_regular_mode
from .solution import empty_solution

MODES = ("regular", "fixed_alpha")
METHODS = ("logit", "paper")
#: "fast": Newton collocation on a mesh placed in advance (docs/bvp.md section 10);
#: "scipy": solve_bvp with its adaptive mesh, the second method.
SOLVERS = ("fast", "scipy")


def _as_positive_float(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not (np.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _validate(phi_max, phi_bar, l_star, y, mode, alpha_star, tol, method, solver):
    """Coerce, then check every input (scipy style); ValueError names expected vs actual."""
    phi_max = _as_positive_float("phi_max", phi_max)
    phi_bar = _as_positive_float("phi_bar", phi_bar)
    if phi_max > 1.0:
        raise ValueError(f"phi_max is a volume fraction: expected 0 < phi_max <= 1, got {phi_max!r}")
    l_star = _as_positive_float("l_star", l_star)
    tol = _as_positive_float("tol", tol)
    if not tol < 1.0:
        raise ValueError(f"tol must be in (0, 1), got {tol!r}")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if mode == "regular" and alpha_star is not None:
        raise ValueError("alpha_star is the unknown in mode='regular' (got alpha_star="
                         f"{alpha_star!r}); use mode='fixed_alpha' to prescribe it")
    if mode == "fixed_alpha":
        if alpha_star is None:
            raise ValueError("mode='fixed_alpha' needs alpha_star (got None)")
        alpha_star = _as_positive_float("alpha_star", alpha_star)
    if method == "paper" and mode != "fixed_alpha":
        raise ValueError("method='paper' solves the paper's three conditions at a given "
                         "alpha*: use mode='fixed_alpha' with alpha_star (got mode="
                         f"{mode!r})")
    y = np.asarray(y, dtype=float)
    if y.ndim != 1 or y.size < 1:
        raise ValueError(f"y must be a 1-D array with at least one point, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("y must be finite")
    if y.min() < 0.0 or y.max() > 1.0:
        raise ValueError(f"y must lie in [0, 1], got range [{y.min()!r}, {y.max()!r}]")
    return phi_max, phi_bar, l_star, y, alpha_star, tol


def solve_phi(phi_max, phi_bar, l_star, *, y, mode="regular", alpha_star=None, tol=1e-6,
              method="logit", solver="fast"):
    r"""Numerical volume fraction phi(y) of (4a) + (1b) + (2) with solve_bvp.

    .. math:: \frac{dp_c}{dy} = -\phi,\quad p_c = \Pi - \ell^{*2}\Pi'(\phi)\phi'',\quad
              \Pi = \alpha^*\frac{\phi^2}{(\phi_{max}-\phi)^5}

    Parameters
    ----------
    phi_max : float -- densest packing fraction phi_max(theta) [1], e.g. from (8a)
    phi_bar : float -- mean volume fraction phi-bar(theta) [1], e.g. from (8b)
    l_star : float -- nonlocal length l* = l/H [1], > 0
    y : ndarray (n_y,) -- heights in [0, 1] (base 0, surface 1) where phi is returned
    mode : "regular" (default) or "fixed_alpha"
        "regular": alpha* is the unknown eigen-parameter, with phi'(0) = 0, phi(1) = 0,
        p_c(1) = 0 and mean phi = phi_bar (the well-posed problem; docs/bvp.md section 2).
        "fixed_alpha": alpha* given, the paper's three conditions; a solution exists only
        for alpha* >= alpha*_c(l*) and then carries p_c(1) > 0.
    alpha_star : float -- alpha* [1]; required in "fixed_alpha", must be None in "regular"
    tol : float -- tolerance: for solver "fast", of the a-posteriori error bounds of phi
        (absolute) and alpha* (relative); for "scipy", of solve_bvp's collocation residual
        and boundary conditions
    method : "logit" (default) or "paper"
        "paper": the paper's own procedure (third order in phi, phi'(0) = 0, phi(1) = 0,
        phi(0) shot on until the mean matches within 1e-3, initial guess phi = phi_bar,
        1000 nodes); a baseline only: it does not converge (docs/bvp.md section 7) and reports so.
    solver : "fast" (default) or "scipy"
        "fast": Newton collocation on a mesh placed in advance, compiled, with an error
        bound and one refinement (docs/bvp.md section 10); "scipy": solve_bvp with its
        adaptive mesh (the second method).  Either for mode "regular" and "fixed_alpha".

    Returns
    -------
    PhiSolution -- ``status`` is a :class:`Status` code: VALID, NO_COMPRESSIBLE_SOLUTION
    (``phi_bar >= phi_max``: no solve attempted), BVP_NOT_CONVERGED, BVP_INVALID (converged
    but failed a check), BVP_BELOW_THRESHOLD (fixed_alpha with alpha* < alpha*_c),
    NOT_RESOLVED (fast solver: the error bound exceeds tol after its refinement).

    Raises
    ------
    ValueError -- for programmer errors (non-positive tol or l_star, y outside [0, 1], ...).

    References
    ----------
    Eqs. (1b), (2), (4a) of the paper; the asymptotic profile compared against is (7).
    """
    start = time.perf_counter()
    phi_max, phi_bar, l_star, y, alpha_star, tol = _validate(
        phi_max, phi_bar, l_star, y, mode, alpha_star, tol, method, solver)
    common = dict(mode=mode, method=method, tol=tol)
    regime = Status(int(phi_regime(phi_max, phi_bar)))
    if regime == Status.NO_COMPRESSIBLE_SOLUTION:
        # the inputs are the two volume fractions, whatever closure gave them
        message = (f"{MESSAGES[regime]}: phi_bar = {phi_bar:.6g} >= phi_max = {phi_max:.6g}; "
                   "no solve attempted")
        return empty_solution(y, regime, message, start, **common)
    if method == "paper":
        # imported on first use: start-up time (scipy's solve_bvp set-up)
        from .paper import solve_paper
        return solve_paper(phi_max, phi_bar, l_star, y, alpha_star, tol, start)
    if mode == "regular":
        return solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start, solver)
    # imported on first use, as the paper's method above: start-up time
    from .fixed import solve_fixed_alpha
    return solve_fixed_alpha(phi_max, phi_bar, l_star, y, alpha_star, tol, start, solver)
