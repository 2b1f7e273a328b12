r"""Regular mode: alpha* as the eigen-parameter of the well-posed problem.

For given ``(l*, alpha*)`` the paper's three conditions ``phi'(0) = 0``, ``phi(1) = 0``,
``int phi dy = phi_bar`` admit near the free surface a two-parameter family (surface slope
and surface pressure ``p_c(1)``): with ``p_c(1) > 0`` the slope is infinite
(``phi ~ s sqrt(2K ln(1/s))``), with ``p_c(1) < 0`` phi never reaches 0 (docs/bvp.md section 2,
"BVP notes").  ``y = 1`` is a singular point of (1b) (``Pi'(0) = 0``) and the solution that
is regular there has ``p_c(1) = 0``.  The well-posed problem therefore has four conditions
and one unknown parameter, ``q = ln alpha*``:

* base ``y = 0``: ``phi' = 0`` and ``p_c = phi_bar`` (``p_c(0) - p_c(1) = int_0^1 phi dy`` by
  (4a), so with ``p_c(1) = 0`` this *is* the mass condition ``mean phi = phi_bar``; the mass is
  then re-checked independently by quadrature of the returned profile);
* surface, at the truncation ``s0 = 1 - y``: the regular expansion
  ``phi = c1 s + c3 s^3``, ``p_c = c1 s^2/2 + c3 s^4/4`` (``p_c(1) = 0``, ``phi(1) = 0``),
  imposed on ``d xi/dt`` and on ``w``.

Physically ``alpha* = alpha / (rho_s g H cos theta)``: solving for it is solving for the
layer depth H that carries the given mean volume fraction (:func:`implied_depth`).
"""

import time
import warnings

import numpy as np

from granflow_cli.model.status import MESSAGES, Status

from . import collocation, kernels
from .equations import ln_pi_closure, phi_from_xi, rhs, rhs_jacobian, surface_expansion
from .guess import GuessError, blended_guess, guess_alpha, layer_thickness_estimate
from .solution import DensePhi, PhiSolution, empty_solution
from .validate import check_solution, half_value_depth, l2_relative_error, one_pass

#: Largest truncation distance s0 = 1 - y of the surface end (docs/bvp.md section 3: [ln 1e-9, 0]).
S0_MAX = 1e-9
#: s0 is also kept below this fraction of the estimated layer thickness: the neglected
#: terms of the surface expansion are O((s0/delta)^3) relative.
S0_LAYER_FRACTION = 1e-4
#: Fresh initial mesh per solve (reusing adaptive meshes made refinement run away).
N_SURFACE_NODES = 150
N_BULK_NODES = 150
#: Where the initial mesh switches from uniform-in-t (surface) to uniform-in-y (bulk).
S_SWITCH = 0.2


def initial_mesh(s0, l_star, n_surface=N_SURFACE_NODES, n_bulk=N_BULK_NODES,
                 s_switch=S_SWITCH):
    """Initial mesh in t = ln(1 - y): uniform in t near the surface, uniform in y in the bulk.

    Uniform t alone puts 10% of the nodes on 80% of the depth, where the base curvature
    then forced refinement; at small l* the base has a boundary layer of width ~l*
    (phi'(0) = 0 against the explicit profile's finite slope), so a third of the bulk
    nodes go to y in [0, 10 l*].
    """
    t_surface = np.linspace(np.log(s0), np.log(s_switch), n_surface, endpoint=False)
    y_bulk = np.linspace(1.0 - s_switch, 0.0, n_bulk)
    if 10.0 * l_star < 0.5 * (1.0 - s_switch):
        y_bulk = np.unique(np.concatenate((
            np.linspace(1.0 - s_switch, 0.0, n_bulk - n_bulk // 3),
            np.linspace(0.0, 10.0 * l_star, n_bulk // 3))))[::-1]
    return np.concatenate((t_surface, np.log1p(-y_bulk)))


def max_nodes(tol):
    # tol 1e-9 at l* = 1e-3 needs a few thousand nodes; 1e-10 at l* = 1e-3 runs away to
    # 2e5+ (the residual is near its rounding floor): cap it so a solve fails in seconds.
    return 20000 if tol >= 1e-8 else 100000


def solve_regular(phi_max, phi_bar, l_star, tol, alpha_guess=None, layer_scale=1.0,
                  solver="fast"):
    """Solve the regular problem (inputs already validated).

    ``solver``: "fast" (collocation on a mesh placed in advance,
    :mod:`granflow_cli.bvp.collocation`) or "scipy" (solve_bvp with its adaptive mesh).

    ``alpha_guess`` and ``layer_scale`` (width of the guessed surface layer relative to
    the estimate) override the first guess; they exist to test that perturbed first
    guesses land on the same alpha*.

    Returns
    -------
    res : scipy BVP result or :class:`~granflow_cli.bvp.collocation.CollocationResult`
    (``.p[0] = ln alpha*``), s0 : float, recorded : list of warnings
    """
    alpha0 = guess_alpha(phi_max, phi_bar, l_star) if alpha_guess is None else alpha_guess
    q0 = np.log(alpha0)
    delta = layer_thickness_estimate(alpha0, l_star, phi_max)
    s0 = min(S0_MAX, S0_LAYER_FRACTION * delta)
    if solver == "fast":
        t = collocation.initial_nodes(s0, delta, l_star, collocation.node_count(tol))
        def guess(t):
            return kernels.blended_guess(t, alpha0, phi_max, layer_scale * delta)

        with np.errstate(all="ignore"):
            res = collocation.solve(t, guess, q0, bc_kind=kernels.BC_REGULAR, s0=s0,
                                    phi_max=phi_max, phi_bar=phi_bar, l_star=l_star, tol=tol)
        return res, s0, []
    # imported here: the fast path needs no scipy.integrate (start-up time)
    from scipy.integrate import solve_bvp

    t = initial_mesh(s0, l_star)
    y0 = blended_guess(t, alpha0, phi_max, l_star, layer_scale=layer_scale)
    ln_phi_bar = np.log(phi_bar)

    def fun(t, Y, p):
        return rhs(t, Y, p[0], phi_max, l_star)

    def fun_jac(t, Y, p):
        return rhs_jacobian(t, Y, p[0], phi_max, l_star)

    def bc(ya, yb, p):
        q = p[0]
        # ya: surface end (t0 = ln s0); yb: base (t = 0).
        phi0, _, ln_phi0, ln_e0 = phi_from_xi(ya[0], phi_max)
        z0, p0, _, _ = surface_expansion(phi0, s0, q, phi_max, l_star)
        _, _, ln_phib, ln_eb = phi_from_xi(yb[0], phi_max)
        return np.array([
            ya[1] - z0,                                                  # phi regular, phi(1) = 0
            ya[2] - (np.log(max(p0, 1e-300)) - ln_pi_closure(ln_phi0, ln_e0, q)),  # p_c(1) = 0
            yb[1],                                                       # phi'(0) = 0
            yb[2] - (ln_phi_bar - ln_pi_closure(ln_phib, ln_eb, q)),     # p_c(0) = phi_bar
        ])

    with warnings.catch_warnings(record=True) as recorded:
        warnings.simplefilter("always")
        with np.errstate(all="ignore"):
            res = solve_bvp(fun, bc, t, y0, p=[q0], fun_jac=fun_jac, tol=tol,
                            max_nodes=max_nodes(tol))
    return res, s0, [str(w.message) for w in recorded]


def coarse_dense(res, phi_max, s0, l_star):
    """The :class:`DensePhi` of the fast solver's solve on every other node (the one its
    bounds compare with), or None (solve_bvp's results have none)."""
    if getattr(res, "coarse_cubics", None) is None:
        return None
    q = float(res.coarse_p[0])
    phi0 = float(phi_from_xi(res.coarse_y[0, 0], phi_max)[0])
    _, _, c1, c3 = surface_expansion(phi0, s0, q, phi_max, l_star)
    return DensePhi(res.coarse_cubics, res.coarse_x, phi_max, float(np.exp(q)), l_star, s0,
                    c1, c3)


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


def solve_regular_mode(phi_max, phi_bar, l_star, y, tol, start, solver="fast"):
    """The regular mode of :func:`granflow_cli.bvp.solve_phi` (inputs validated): the solve,
    its dense solution, the checks of docs/bvp.md section 4 and the diagnostics, as a
    :class:`~granflow_cli.bvp.solution.PhiSolution`."""
    try:
        res, s0, recorded = solve_regular(phi_max, phi_bar, l_star, tol, solver=solver)
    except GuessError as error:
        # Very dilute layers (theta above ~59 deg with the fits): reported, never raised.
        return empty_solution(y, Status.BVP_NOT_CONVERGED,
                              f"{MESSAGES[Status.BVP_NOT_CONVERGED]}: {error}", start,
                              mode="regular", method="logit", tol=tol)
    q = float(res.p[0])
    alpha = float(np.exp(q))
    phi0 = float(phi_from_xi(res.y[0, 0], phi_max)[0])
    _, p0, c1, c3 = surface_expansion(phi0, s0, q, phi_max, l_star)
    dense = DensePhi(collocation.cubics(res), res.x, phi_max, alpha, l_star, s0, c1, c3)
    phi_last = dense(y)
    dense_coarse = coarse_dense(res, phi_max, s0, l_star)
    # p_c(1) = p_c(s0) - (mass above s0): the residual of the surface condition.
    p_c_surface = float(dense.states_t(np.array([np.log(s0)]))[2][0] - p0)
    max_res = float(np.max(res.rms_residuals)) if res.rms_residuals is not None else np.nan
    common = dict(alpha_star=alpha, n_nodes=int(res.x.size), max_residual=max_res,
                  warnings=tuple(recorded), niter=int(res.niter), mode="regular",
                  method="logit", tol=tol, s_truncation=s0, phi_last_iterate=phi_last,
                  **solver_fields(res, solver))
    if res.status != 0:
        return empty_solution(y, *unsolved(res, solver), start, **common)
    quadrature = one_pass(dense, phi_max, phi_bar)
    mass_error, reasons = check_solution(dense, phi_max, phi_bar, tol,
                                         residual_limit(res, solver), quadrature)
    if reasons:
        return empty_solution(y, Status.BVP_INVALID,
                              f"{MESSAGES[Status.BVP_INVALID]}: " + "; ".join(reasons), start,
                              mass_error=mass_error, **common)
    l2 = l2_relative_error(dense, phi_max, phi_bar, quadrature)
    message = f"valid: {res.message}"
    if not np.isfinite(l2):
        message += "; l2_error undefined: the asymptotic profile (7) needs 0 < y_m < 1"
    return PhiSolution(phi=phi_last, p_c_surface=p_c_surface,
                       surface_layer=half_value_depth(dense), surface_slope=c1,
                       l2_error=l2, status=int(Status.VALID), message=message,
                       wall_time=time.perf_counter() - start, mass_error=mass_error,
                       dense=dense, dense_coarse=dense_coarse, **common)
