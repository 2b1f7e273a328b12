r"""The fast phi solve: Newton on Hermite-Simpson collocation, on a mesh placed in advance.

Same equations, variables, surface conditions and first guess as the scipy solve
(:mod:`granflow_cli.bvp.regular`, :mod:`granflow_cli.bvp.fixed`); what differs is the
solver (docs/bvp.md section 10):

* the mesh is not adapted during Newton: its nodes equidistribute a density built from
  the layer estimate (:func:`initial_nodes`), with a node count set by tol;
* ``q = ln alpha*`` is a fourth state, so each Newton step is one band LU
  (:mod:`granflow_cli.bvp.kernels`, compiled, the GIL released); Newton runs from the
  guess on every eighth node (every fourth where the node count does not allow it),
  then every fourth, every other, then all of them;
* the error is bounded a posteriori from the solution on every other node
  (:func:`error_bound`); where a bound exceeds tol, every interval is halved once and the
  solve repeated from the first solution; if a bound still exceeds tol the solve is not
  resolved, with both bounds in the message.

:func:`solve` returns a :class:`CollocationResult` with the attributes of a solve_bvp
result that the rest of the package reads (``x, y, p, sol, status, message, niter,
rms_residuals``), so validation, the dense solution and the fixed_alpha search are shared
by both solvers.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly

from . import kernels

#: Nodes of the first mesh at tol 1e-6, and how the count scales with tol: the error falls
#: like h^4 (docs/bvp.md section 10), so n ~ tol^(-1/4); rounded to 4k + 1 nodes.
N_AT_1E6 = 241
N_EXPONENT = 0.25
#: At least this many: at 61 the three levels of the bound missed the base layer at l* =
#: 3e-3 alike, and alpha*'s bound fell to 0.06-0.9 of its error (tol 1e-3).
N_MIN = 121
N_MAX = 20001
#: The error bound is the coarse-fine difference over this (see :func:`error_bound`).
BOUND_DIVISOR = 8.0
#: Mesh density terms (docs/bvp.md section 10), each a weight (its share of the nodes):
#: uniform in t, a Gaussian in t of width GAUSS_WIDTH around the layer estimate, uniform in
#: y, and below l* = BASE_LAYER_BELOW the base layer (1/(y + l*) in y).
W_UNIFORM_T = 5.0
W_GAUSS = 1.0
GAUSS_WIDTH = 2.5
W_UNIFORM_Y = 1.0
W_BASE = 1.0
BASE_LAYER_BELOW = 0.05
#: Kernel status -> message.
KERNEL_MESSAGES = {kernels.OK: "converged", kernels.NOT_CONVERGED: "Newton did not converge "
                   f"in {kernels.NEWTON_MAX_ITER} iterations",
                   kernels.SINGULAR: "singular Newton matrix",
                   kernels.NOT_FINITE: "a Newton iterate is not finite"}
#: Status codes of a :class:`CollocationResult` (solve_bvp's 0, a failed Newton, and an
#: error bound above tol).
CONVERGED = 0
FAILED = 1
NOT_RESOLVED = 4


#: The coarsest level of the first Newton iterations: every COARSEST-th node (where the
#: node count allows it, every 4th otherwise).
COARSEST = 8


def node_count(tol):
    """Nodes of the first mesh for tolerance tol: 4k + 1, so that every other node and
    every fourth node are meshes too."""
    n = int(min(N_MAX, max(N_MIN, round(N_AT_1E6 * (1e-6 / tol) ** N_EXPONENT))))
    return 4 * max(2, round((n - 1) / 4)) + 1


def initial_nodes(s0, delta, l_star, n):
    """The first mesh in t = ln(1 - y) on [ln s0, 0] (ascending), n nodes."""
    return kernels.equidistributed_mesh(math.log(s0), int(n), math.log(delta), float(l_star),
                                        W_UNIFORM_T, W_GAUSS, GAUSS_WIDTH, W_UNIFORM_Y,
                                        W_BASE, BASE_LAYER_BELOW)


@dataclass
class CollocationResult:
    """What the package reads of a solve: solve_bvp's names (``p = [ln alpha*]``)."""

    x: np.ndarray
    y: np.ndarray
    p: np.ndarray
    sol: PPoly
    status: int
    message: str
    niter: int
    rms_residuals: np.ndarray
    refined: bool = False
    phi_error_bound: float = np.nan
    alpha_star_error_bound: float = np.nan
    #: the solve on every other node that the bounds compare with (x, y (3, n), p, sol),
    #: None without one: the full velocity's bound solves on it too
    coarse_x: np.ndarray = None
    coarse_y: np.ndarray = None
    coarse_p: np.ndarray = None
    coarse_sol: PPoly = None


def hermite_ppoly(t, Y, fn):
    """The C1 cubic through the first three states of ``Y`` (n, 4) with slopes ``fn``
    (n, 4) at the nodes t: the interpolant solve_bvp returns (``create_spline``), as a
    PPoly with axis 1.  Its coefficients come from a kernel in PPoly's own layout, and
    construct_fast skips the constructor's checks (they cost more than building c), c
    and t being valid by construction."""
    c = kernels.hermite_coefficients(t, Y, fn, 3)
    return PPoly.construct_fast(c, t, extrapolate=True, axis=1)


def _newton(t, Y, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar):
    status, niter, _ = kernels.phi_newton(t, Y, bc_kind, s0, phi_max, l_star, ln_p, ln_phi_bar)
    return int(status), int(niter)


def _midpoints_added(t):
    """The mesh with every interval halved (2n - 1 nodes)."""
    out = np.empty(2 * t.size - 1)
    out[::2] = t
    out[1::2] = 0.5 * (t[:-1] + t[1:])
    return out


def error_bound(coarse, fine, phi_max, coarsest=None):
    """A posteriori error of the ``fine`` solve from the ``coarse`` one on every other node
    (and the ``coarsest``, on every fourth, where there is one).

    All are (t, Y, fn).  Hermite-Simpson is 4th order in h, so the coarse error is about
    16 times the fine one and their difference about 15 times; the bound is the
    difference over 8, twice the asymptotic estimate (measured: coarse - fine over the
    fine error 13-17 for alpha*, 8-15 for phi, docs/bvp.md section 10).  On coarse meshes
    the solves are not yet in that regime (at 61 nodes, tol 1e-3, the difference was down
    to 1.9 times the error): the difference of the two coarser solves says so, and the
    bound follows the convergence it shows (:func:`richardson_factor`).  phi is compared
    at every fine node and midpoint, through both interpolants, so the bound covers phi
    between the nodes too.

    Returns
    -------
    (phi bound [1, absolute], ln alpha* bound [1, = relative error of alpha*])
    """
    d_phi, d_q = _differences(coarse, fine, phi_max)
    if coarsest is None:
        return d_phi / BOUND_DIVISOR, d_q / BOUND_DIVISOR
    d2_phi, d2_q = _differences(coarsest, coarse, phi_max)
    return (d_phi * richardson_factor(d_phi, d2_phi),
            d_q * richardson_factor(d_q, d2_q))


#: Differences below this are at the rounding of the solves: no rate is read from them.
ROUNDING_DIFFERENCE = 1e-12


def richardson_factor(d_fine, d_coarse):
    """Bound of the finest error over ``d_fine`` (finest - middle) from ``d_coarse``
    (middle - coarsest): the rate ``rho = d_coarse / d_fine`` (16 at 4th order) gives the
    error ``d_fine / (rho - 1)``; the bound is twice it, and never below 1/BOUND_DIVISOR
    (the asymptotic bound) nor taken from rounding-level differences.  A rate below 1.5 (no
    convergence shown) gives 4."""
    if not (d_fine > ROUNDING_DIFFERENCE and d_coarse > ROUNDING_DIFFERENCE):
        return 1.0 / BOUND_DIVISOR
    rho = d_coarse / d_fine
    return max(1.0 / BOUND_DIVISOR, 2.0 / (max(rho, 1.5) - 1.0))


def _differences(coarse, fine, phi_max):
    tc, Yc, fnc = coarse
    tf, Yf, fnf = fine
    d_phi = kernels.coarse_fine_phi_difference(tc, Yc, fnc, tf, Yf, fnf, phi_max)
    return d_phi, abs(Yf[0, 3] - Yc[0, 3])


def solve(t, guess, q_guess, *, bc_kind, s0, phi_max, phi_bar, l_star, tol,
          ln_p=-np.inf):
    """One collocation solve on the mesh t from the states ``guess(t)`` and ``q_guess``,
    with its error bound.

    The bound (:func:`error_bound`) compares the solve with one on every other node, from
    the solution itself (2 Newton iterations).  Where it exceeds tol, the mesh is halved
    everywhere once and solved again, the first solution becoming the coarse one of the
    new bound; where that fails too, the result is not resolved.

    Parameters
    ----------
    t : ndarray (n,) -- ascending mesh in t = ln(1 - y), t[0] = ln s0, t[-1] = 0; n odd
    guess : callable -- ascending t (m,) -> xi, z, w (3, m): called on the first Newton
        level's nodes only, unless that level fails
    q_guess : float -- ln alpha*
    bc_kind : kernels.BC_REGULAR or kernels.BC_PRESSURE
    ln_p : float -- ln p_c(1) (BC_PRESSURE; -inf for the regular problem)

    Returns
    -------
    CollocationResult -- status 0 when Newton converged and both bounds are at most tol.
    """
    args = (bc_kind, float(s0), float(phi_max), float(l_star), float(ln_p),
            math.log(phi_bar))
    coarsest, coarse, fine, niter = _coarse_to_fine(t, guess, q_guess, args, phi_max,
                                                    l_star, ln_p)
    if fine is None:
        # the coarse levels failed: Newton on the whole mesh from the guess, then its
        # every other node from the solution
        Y = _states(t, guess, q_guess)
        status, more = _newton(t, Y, *args)
        niter += more
        if status != kernels.OK:
            return _failed(t, Y, KERNEL_MESSAGES[status], niter)
        fine = (t, Y, _node_slopes(t, Y, phi_max, l_star, ln_p))
        tc = t[::2].copy()
        Yc = Y[::2].copy()
        status_c, more = _newton(tc, Yc, *args)
        niter += more
        coarse = ((tc, Yc, _node_slopes(tc, Yc, phi_max, l_star, ln_p))
                  if status_c == kernels.OK else None)
    t, Y, fn = fine
    refined = False
    bounds = (np.inf, np.inf)
    if coarse is not None:
        bounds = error_bound(coarse, fine, phi_max, coarsest)
    if not max(bounds) <= tol:
        # one refinement, from the first solution: it becomes the coarse solve
        t2 = _midpoints_added(t)
        Y2 = kernels.hermite_states(t, Y, fn, t2)
        status, niter_2 = _newton(t2, Y2, *args)
        niter += niter_2
        if status != kernels.OK:
            return _failed(t2, Y2, KERNEL_MESSAGES[status] + " after one refinement", niter)
        fn2 = _node_slopes(t2, Y2, phi_max, l_star, ln_p)
        bounds = error_bound(fine, (t2, Y2, fn2), phi_max, coarse)
        coarse = fine
        t, Y, fn, refined = t2, Y2, fn2, True
    rms = _rms_residuals(t, Y, phi_max, l_star, ln_p)
    if max(bounds) <= tol:
        result_status = CONVERGED
        message = ("converged: error bounds phi {:.2g}, alpha* {:.2g} (relative) within tol "
                   "{:g}, {} nodes{}".format(bounds[0], bounds[1], tol, t.size,
                                             ", after one refinement" if refined else ""))
    else:
        result_status = NOT_RESOLVED
        message = ("error bounds phi {:.2g}, alpha* {:.2g} (relative) exceed tol {:g} after "
                   "one refinement ({} nodes)".format(bounds[0], bounds[1], tol, t.size))
    sol = hermite_ppoly(t, Y, fn)
    coarse_fields = {}
    if coarse is not None:
        tc, Yc, fnc = coarse
        coarse_fields = dict(coarse_x=tc, coarse_y=Yc[:, :3].T.copy(),
                             coarse_p=np.array([Yc[0, 3]]),
                             coarse_sol=hermite_ppoly(tc, Yc, fnc))
    return CollocationResult(x=t, y=Y[:, :3].T.copy(), p=np.array([Y[0, 3]]), sol=sol,
                             status=result_status, message=message, niter=niter,
                             rms_residuals=rms, refined=refined, phi_error_bound=bounds[0],
                             alpha_star_error_bound=bounds[1], **coarse_fields)


def _states(t, guess, q_guess):
    """The Newton unknowns (n, 4) at the nodes t from the guess: xi, z, w and q."""
    Y = np.empty((t.size, 4))
    Y[:, :3] = np.asarray(guess(t)).T
    Y[:, 3] = q_guess
    return Y


def _coarse_to_fine(t, guess, q_guess, args, phi_max, l_star, ln_p):
    """Newton from the guess on every COARSEST-th node of t (every fourth where the
    node count does not allow it), then on every fourth and every other node from
    that solution's cubics, then on all of t: the iterations far from the solution cost an
    eighth.  Returns (coarsest, coarse, fine, iterations), each (t, Y, fn), on every
    fourth node, every other node and on t (fine None where a level failed)."""
    niter = 0
    first = COARSEST if (t.size - 1) % COARSEST == 0 else 4
    level_t = t[::first].copy()
    level_Y = _states(level_t, guess, q_guess)
    coarse = coarsest = None
    for step in (COARSEST, 4, 2, 1):
        if step > first:
            continue
        if step != first:
            fn = _node_slopes(level_t, level_Y, phi_max, l_star, ln_p)
            if step == 2:
                coarsest = (level_t, level_Y, fn)
            if step == 1:
                coarse = (level_t, level_Y, fn)
            new_t = t[::step].copy()
            level_Y = kernels.hermite_states(level_t, level_Y, fn, new_t)
            level_t = new_t
        status, more = _newton(level_t, level_Y, *args)
        niter += more
        if status != kernels.OK:
            return None, None, None, niter
    return coarsest, coarse, (level_t, level_Y, _node_slopes(level_t, level_Y, phi_max,
                                                             l_star, ln_p)), niter


def _node_slopes(t, Y, phi_max, l_star, ln_p):
    fn = np.empty_like(Y)
    kernels.phi_slopes(t, Y, phi_max, l_star, ln_p, fn)
    return fn


def _rms_residuals(t, Y, phi_max, l_star, ln_p):
    rms = np.empty(t.size - 1)
    fn = np.empty_like(Y)
    kernels.phi_residuals(t, Y, phi_max, l_star, ln_p, rms, fn)
    return rms


def _failed(t, Y, message, niter):
    nan = np.full(t.size - 1, np.nan)
    sol = hermite_ppoly(t, Y, np.zeros_like(Y))
    return CollocationResult(x=t, y=Y[:, :3].T.copy(), p=np.array([Y[0, 3]]), sol=sol,
                             status=FAILED, message=message, niter=niter, rms_residuals=nan)
