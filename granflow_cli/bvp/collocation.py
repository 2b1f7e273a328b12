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
  (:func:`granflow_cli.bvp.kernels.phi_error_bound`); where a bound exceeds tol, every
  interval is halved once and the solve repeated from the first solution; if a bound
  still exceeds tol the solve is not resolved, with both bounds in the message.

The levels, the bound and the refinement are one kernel call
(:func:`granflow_cli.bvp.kernels.phi_collocation`): this module makes its mesh and first
guess, and its result's messages and interpolants.

:func:`solve` returns a :class:`CollocationResult` with the attributes of a solve_bvp
result that the rest of the package reads (``x, y, p, sol, status, message, niter,
rms_residuals``), so validation, the dense solution and the fixed_alpha search are shared
by both solvers.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import kernels
from .solution import HermiteCubics

#: Nodes of the first mesh at tol 1e-6, and how the count scales with tol: the error falls
#: like h^4 (docs/bvp.md section 10), so n ~ tol^(-1/4); rounded to 4k + 1 nodes.
N_AT_1E6 = 241
N_EXPONENT = 0.25
#: At least this many: at 61 the three levels of the bound missed the base layer at l* =
#: 3e-3 alike, and alpha*'s bound fell to 0.06-0.9 of its error (tol 1e-3).
N_MIN = 121
N_MAX = 20001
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
#: node count allows it, every 4th otherwise); it lives with the solve's kernel,
#: :func:`granflow_cli.bvp.kernels.phi_collocation`, as the bound's divisor does.
COARSEST = kernels.COARSEST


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
    """What the package reads of a solve: solve_bvp's names (``p = [ln alpha*]``), and
    the solution's C1 cubics as ``cubics``, a :class:`HermiteCubics` (:func:`cubics`)."""

    x: np.ndarray
    y: np.ndarray
    p: np.ndarray
    cubics: HermiteCubics
    status: int
    message: str
    niter: int
    rms_residuals: np.ndarray
    refined: bool = False
    phi_error_bound: float = np.nan
    alpha_star_error_bound: float = np.nan
    #: the solve on every other node that the bounds compare with (x, y (3, n), p,
    #: cubics), None without one: the full velocity's bound solves on it too
    coarse_x: np.ndarray = None
    coarse_y: np.ndarray = None
    coarse_p: np.ndarray = None
    coarse_cubics: HermiteCubics = None

    @property
    def sol(self):
        """The cubics as a scipy PPoly (the callable of a solve_bvp result), made when asked:
        the fast path itself never imports scipy.interpolate (~0.25 s of start-up)."""
        from scipy.interpolate import PPoly

        return PPoly.construct_fast(self.cubics.coefficients(), self.cubics.t,
                                    extrapolate=True, axis=1)


def hermite_cubics(t, Y, fn):
    """The C1 cubic through the first three states of ``Y`` (n, 4) with slopes ``fn``
    (n, 4) at the nodes t, the interpolant solve_bvp returns (``create_spline``), as a
    :class:`~granflow_cli.bvp.solution.HermiteCubics`."""
    return HermiteCubics(t, np.ascontiguousarray(Y[:, :3]), np.ascontiguousarray(fn[:, :3]))


def cubics(res):
    """A solve's C1 cubics: the fast solver's own :class:`HermiteCubics`, or the arrays
    ``(c, x)`` of a solve_bvp result's PPoly."""
    own = getattr(res, "cubics", None)
    return own if own is not None else (res.sol.c, res.sol.x)


def solve(t, guess, q_guess, *, bc_kind, s0, phi_max, phi_bar, l_star, tol,
          ln_p=-np.inf):
    """One collocation solve on the mesh t from the states ``guess(t)`` and ``q_guess``,
    with its error bound: :func:`granflow_cli.bvp.kernels.phi_collocation`, which runs
    Newton from the guess on every COARSEST-th node up to all of t, bounds the error
    from the last levels (:func:`granflow_cli.bvp.kernels.phi_error_bound`) and, where
    the bound exceeds tol, halves every interval once and solves again from the first
    solution; where that fails too, the result is not resolved.  If the coarse levels
    fail, Newton runs on the whole mesh from the guess, then on its every other node.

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
    args = (float(tol), bc_kind, float(s0), float(phi_max), float(l_star), float(ln_p),
            math.log(phi_bar))
    first = COARSEST if (t.size - 1) % COARSEST == 0 else 4
    out = kernels.phi_collocation(t, _states(t[::first], guess, q_guess), first, *args)
    niter = out[2]
    if out[0] == kernels.LEVELS_FAILED:
        out = kernels.phi_collocation(t, _states(t, guess, q_guess), 1, *args)
        niter += out[2]
    (outcome, newton_status, _, refined, bound_phi, bound_q, t, Y, fn, tc, Yc, fnc,
     rms) = out
    if outcome == kernels.NEWTON_FAILED:
        message = KERNEL_MESSAGES[newton_status] + (" after one refinement" if refined
                                                    else "")
        return _failed(t, Y, message, niter)
    if outcome == kernels.OK:
        result_status = CONVERGED
        message = ("converged: error bounds phi {:.2g}, alpha* {:.2g} (relative) within tol "
                   "{:g}, {} nodes{}".format(bound_phi, bound_q, tol, t.size,
                                             ", after one refinement" if refined else ""))
    else:
        result_status = NOT_RESOLVED
        message = ("error bounds phi {:.2g}, alpha* {:.2g} (relative) exceed tol {:g} after "
                   "one refinement ({} nodes)".format(bound_phi, bound_q, tol, t.size))
    coarse_fields = {}
    if tc.size:
        coarse_fields = dict(coarse_x=tc, coarse_y=Yc[:, :3].T.copy(),
                             coarse_p=np.array([Yc[0, 3]]),
                             coarse_cubics=hermite_cubics(tc, Yc, fnc))
    return CollocationResult(x=t, y=Y[:, :3].T.copy(), p=np.array([Y[0, 3]]),
                             cubics=hermite_cubics(t, Y, fn), status=result_status,
                             message=message, niter=int(niter), rms_residuals=rms,
                             refined=bool(refined), phi_error_bound=float(bound_phi),
                             alpha_star_error_bound=float(bound_q), **coarse_fields)


def _states(t, guess, q_guess):
    """The Newton unknowns (n, 4) at the nodes t from the guess: xi, z, w and q."""
    Y = np.empty((t.size, 4))
    Y[:, :3] = np.asarray(guess(t)).T
    Y[:, 3] = q_guess
    return Y


def _failed(t, Y, message, niter):
    nan = np.full(t.size - 1, np.nan)
    return CollocationResult(x=t, y=Y[:, :3].T.copy(), p=np.array([Y[0, 3]]),
                             cubics=hermite_cubics(t, Y, np.zeros_like(Y)),
                             status=FAILED, message=message, niter=niter, rms_residuals=nan)
