r"""The paper's own procedure (section 3), kept only as the baseline of the benchmark.

As the paper states it: (4a) with (1b) and (2) written third order in phi,

.. math:: \phi''' = \frac{\Pi'\phi' + \phi - \ell^{*2}\,\Pi''\,\phi'\phi''}{\ell^{*2}\,\Pi'},

(from ``d/dy [Pi - l*^2 Pi' phi''] = -phi``), on a uniform mesh of 1000 points over
``y in [0, 1]``, first guess ``phi = phi_bar``, boundary conditions ``phi'(0) = 0``,
``phi(1) = 0`` and ``phi(0)`` given, with ``phi(0)`` adjusted until
``|int phi dy - phi_bar| < 1e-3``.  The paper states neither l* nor alpha*; alpha* must
be given (mode "fixed_alpha").

Why it fails (docs/bvp.md section 2): ``Pi'(0) = 0``, so the surface ``y = 1`` is a singular
point of the equation; the solution with ``phi(1) = 0`` there is regular only if
``p_c(1) = 0`` and otherwise has an infinite slope, and in y the surface layer
(thickness ~1e-5..1e-3) is far below the 1e-3 spacing.  solve_bvp hits its 1000-node limit
(its default ``max_nodes``, which is the paper's mesh size) or a singular Jacobian.  The
status reported is the real one: BVP_NOT_CONVERGED with solve_bvp's message.
"""

import time
import warnings

import numpy as np

from granflow_cli.model.status import MESSAGES, Status

from .solution import PhiSolution

#: The paper's mesh size (section 3), also solve_bvp's default max_nodes.
PAPER_NODES = 1000
#: The paper's convergence criterion on the mean.
PAPER_MASS_TOL = 1e-3
#: Cap on shooting steps (bisection on phi(0) in (phi_bar, phi_max)): the mean criterion
#: 1e-3 needs about log2((phi_max - phi_bar)/1e-3) ~ 3-6 steps when the mean is finite.
MAX_SHOTS = 12


def _pi_derivatives(phi, alpha_star, phi_max):
    """Pi'(phi) and Pi''(phi) of (2) with phi_min = 0."""
    e = phi_max - phi
    d1 = alpha_star * phi * (2.0 * phi_max + 3.0 * phi) / e**6
    d2 = alpha_star * (2.0 / e**5 + 20.0 * phi / e**6 + 30.0 * phi**2 / e**7)
    return d1, d2


def _solve_once(phi0, phi_max, alpha_star, l_star, tol, y_mesh, guess):
    def fun(y, Y):
        phi, d1, d2 = Y
        pi1, pi2 = _pi_derivatives(phi, alpha_star, phi_max)
        d3 = (pi1 * d1 + phi - l_star**2 * pi2 * d1 * d2) / (l_star**2 * pi1)
        return np.vstack((d1, d2, d3))

    def bc(ya, yb):
        return np.array([ya[1], ya[0] - phi0, yb[0]])

    from scipy.integrate import solve_bvp   # here: start-up time of the other methods

    with np.errstate(all="ignore"):
        return solve_bvp(fun, bc, y_mesh, guess, tol=tol, max_nodes=PAPER_NODES)


def _mean(res):
    """Trapezoid mean of phi on the solver's final mesh (NaN if not finite)."""
    phi = res.y[0]
    return float(np.sum(0.5 * (phi[1:] + phi[:-1]) * np.diff(res.x)))


def solve_paper(phi_max, phi_bar, l_star, y, alpha_star, tol, start):
    """The paper's procedure; returns a PhiSolution with its real status (inputs validated)."""
    y_mesh = np.linspace(0.0, 1.0, PAPER_NODES)
    guess = np.vstack((np.full(PAPER_NODES, phi_bar), np.zeros(PAPER_NODES),
                       np.zeros(PAPER_NODES)))
    lo, hi = phi_bar, phi_max * (1.0 - 1e-9)
    niter = 0
    res = None
    with warnings.catch_warnings(record=True) as recorded:
        warnings.simplefilter("always")
        for shot in range(MAX_SHOTS):
            # first shot phi(0) = phi_bar, consistent with the guess phi = phi_bar; then
            # bisection (the paper does not say how phi(0) is adjusted).
            phi0 = 0.5 * (lo + hi) if shot else phi_bar
            res = _solve_once(phi0, phi_max, alpha_star, l_star, tol, y_mesh, guess)
            niter += int(res.niter)
            mismatch = _mean(res) - phi_bar
            if not np.isfinite(mismatch) or abs(mismatch) < PAPER_MASS_TOL:
                break
            if mismatch > 0:   # too much mass: lower phi(0)
                hi = phi0
            else:
                lo = phi0
    phi_last = res.sol(y)[0] if res.sol is not None else np.full(y.shape, np.nan)
    max_res = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.nan
    mass_error = _mean(res) - phi_bar
    reasons = []
    if res.status != 0:
        status = Status.BVP_NOT_CONVERGED
        reasons.append(f"solve_bvp status {res.status}: {res.message}")
    else:
        status = Status.VALID
        if not (np.all(np.isfinite(phi_last)) and np.all(phi_last[y < 1] > 0)
                and np.all(phi_last < phi_max) and np.all(np.diff(phi_last) <= 0)):
            status = Status.BVP_INVALID
            reasons.append("phi outside (0, phi_max) or not monotone")
    if not abs(mass_error) < PAPER_MASS_TOL:
        if status == Status.VALID:
            status = Status.BVP_INVALID
        reasons.append(f"mean phi misses phi_bar by {mass_error:.3g} (criterion 1e-3) "
                       f"after {shot + 1} shots")
    message = MESSAGES[status] if status != Status.VALID else "valid"
    message = f"paper method: {message}: " + "; ".join(reasons) if reasons else message
    valid = status == Status.VALID
    return PhiSolution(
        phi=phi_last if valid else np.full(y.shape, np.nan), alpha_star=float(alpha_star),
        p_c_surface=np.nan, surface_layer=np.nan, surface_slope=np.nan, l2_error=np.nan,
        n_nodes=int(res.x.size), status=int(status), message=message,
        wall_time=time.perf_counter() - start, mass_error=mass_error, max_residual=max_res,
        warnings=tuple(str(w.message) for w in recorded), niter=niter, mode="fixed_alpha",
        method="paper", tol=tol, phi_last_iterate=phi_last)
