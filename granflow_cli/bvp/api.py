"""Public entry point of the numerical phi solve: :func:`solve_phi`."""

import time

import numpy as np

from granflow_cli.model.closures import phi_regime
from granflow_cli.model.status import MESSAGES, Status

from . import collocation
from .equations import phi_from_xi, surface_expansion
from .solution import DensePhi, PhiSolution
from .validate import check_solution, half_value_depth, l2_relative_error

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


def solver_fields(res, solver):
    """The PhiSolution fields a solver's result gives: its name and, for the fast solver,
    its a-posteriori error bounds (docs/bvp.md section 10)."""
    return dict(solver=solver, phi_error_bound=getattr(res, "phi_error_bound", np.nan),
                alpha_star_error_bound=getattr(res, "alpha_star_error_bound", np.nan))


def unsolved(res, solver):
    """(status, message) of a solver result that is not a solution."""
    if solver == "scipy":
        return Status.BVP_NOT_CONVERGED, (f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: solve_bvp "
                                          f"status {res.status}: {res.message}")
    if res.status == collocation.NOT_RESOLVED:
        return Status.NOT_RESOLVED, f"{MESSAGES[Status.NOT_RESOLVED]}: {res.message}"
    return Status.BVP_NOT_CONVERGED, f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: {res.message}"


def residual_limit(res, solver):
    """The residuals that validation holds to tol: solve_bvp's (its own stopping test);
    None for the fast solver, whose error bound it already held to tol."""
    return res.rms_residuals if solver == "scipy" else None


def _empty(y, status, message, start, **kw):
    """A result without a profile (phi NaN), for points where no solve is attempted."""
    nan = np.full(y.shape, np.nan)
    fields = dict(phi=nan, alpha_star=np.nan, p_c_surface=np.nan, surface_layer=np.nan,
                  surface_slope=np.nan, l2_error=np.nan, n_nodes=0, status=int(status),
                  message=message, wall_time=time.perf_counter() - start, mass_error=np.nan,
                  max_residual=np.nan, warnings=(), niter=0, phi_last_iterate=nan)
    fields.update(kw)
    return PhiSolution(**fields)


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
        message = (f"{MESSAGES[regime]}: phi_bar = {phi_bar:.6g} >= phi_max = {phi_max:.6g} "
                   "(theta below ~18.07 deg with the fits (8)); no solve attempted")
        return _empty(y, regime, message, start, **common)
    if method == "paper":
        from .paper import solve_paper
        return solve_paper(phi_max, phi_bar, l_star, y, alpha_star, tol, start)
    if mode == "regular":
        return _solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start, solver)
    from .fixed import solve_fixed_alpha
    return solve_fixed_alpha(phi_max, phi_bar, l_star, y, alpha_star, tol, start, solver)


def _solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start, solver="fast"):
    from .guess import GuessError
    from .regular import solve_regular
    try:
        res, s0, recorded = solve_regular(phi_max, phi_bar, l_star, tol, solver=solver)
    except GuessError as error:
        # Very dilute layers (theta above ~59 deg with the fits): reported, never raised.
        return _empty(y, Status.BVP_NOT_CONVERGED,
                      f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: {error}", start,
                      mode="regular", method="logit", tol=tol)
    q = float(res.p[0])
    alpha = float(np.exp(q))
    phi0 = float(phi_from_xi(res.y[0, 0], phi_max)[0])
    _, p0, c1, c3 = surface_expansion(phi0, s0, q, phi_max, l_star)
    dense = DensePhi(res.sol, res.x, phi_max, alpha, l_star, s0, c1, c3)
    phi_last = dense(y)
    # p_c(1) = p_c(s0) - (mass above s0): the residual of the surface condition.
    p_c_surface = float(dense.states_t(np.array([np.log(s0)]))[2][0] - p0)
    max_res = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.nan
    common = dict(alpha_star=alpha, n_nodes=int(res.x.size), max_residual=max_res,
                  warnings=tuple(recorded), niter=int(res.niter), mode="regular",
                  method="logit", tol=tol, s_truncation=s0, phi_last_iterate=phi_last,
                  **solver_fields(res, solver))
    if res.status != 0:
        return _empty(y, *unsolved(res, solver), start, **common)
    mass_error, reasons = check_solution(dense, phi_max, phi_bar, tol, residual_limit(res, solver))
    if reasons:
        return _empty(y, Status.BVP_INVALID,
                      f"{MESSAGES[Status.BVP_INVALID]}: " + "; ".join(reasons), start,
                      mass_error=mass_error, **common)
    l2 = l2_relative_error(dense, phi_max, phi_bar)
    message = f"valid: {res.message}"
    if not np.isfinite(l2):
        message += "; l2_error undefined: the asymptotic profile (7) needs 0 < y_m < 1"
    return PhiSolution(phi=phi_last, p_c_surface=p_c_surface,
                       surface_layer=half_value_depth(dense), surface_slope=c1,
                       l2_error=l2, status=int(Status.VALID), message=message,
                       wall_time=time.perf_counter() - start, mass_error=mass_error,
                       dense=dense, **common)
