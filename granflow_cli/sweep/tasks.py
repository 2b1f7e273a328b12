"""The units of work a sweep sends to dask: plain functions, plain arrays in and out.

Each function takes the dict built by :mod:`granflow_cli.sweep.plan` and returns a dict
of numpy arrays (and a few numbers and strings), so a task can run in a thread, a local
process or a remote worker, and its result can be cached and written by the main
process.  A point that has no solution comes back as NaN with its status; a solver that
raises for one inclination flags that inclination only.  An exception escaping a whole
task is turned into ``task_error`` points by the executor.
"""

import time
import traceback

import numpy as np

from granflow_cli.glossary import NUMERICAL_PHI_NAMES
from granflow_cli.model.status import MESSAGES, Status, is_usable


def solve_point_chunk(inputs):
    """C from (13) and, if asked, u(y) from (12) for one contiguous block of points.

    Parameters
    ----------
    inputs : dict -- from :func:`granflow_cli.sweep.plan.point_chunk_inputs`: per-point
        ``y_m``, ``eta``, ``ratio`` and pre-set ``status`` (points not VALID are not
        solved), the grid ``y``, the velocity scale ``gamma_s_prime`` or ``gamma_b``, and
        ``computes_u``.

    Returns
    -------
    dict with ``C``, ``C_sensitivity``, ``ratio_limit`` (float64, NaN where unsolved),
    ``n_roots``, ``status`` (int8), ``u`` (n_points, n_y; only if ``computes_u``),
    ``u_normalized`` (u / u(1), only if ``computes_u_normalized``: computed here, in the
    worker, not by the single writer), ``compute_time`` [s].
    """
    from granflow_cli.model.ratio import solve_c

    started = time.perf_counter()
    y_m, eta, ratio = inputs["y_m"], inputs["eta"], inputs["ratio"]
    status = np.array(inputs["status"], dtype=np.int8)
    n = len(ratio)
    C = np.full(n, np.nan)
    sensitivity = np.full(n, np.nan)
    ratio_limit = np.full(n, np.nan)
    n_roots = np.zeros(n, dtype=np.int8)
    solve = status == Status.VALID
    if solve.any():
        solution = solve_c(eta[solve], y_m[solve], ratio[solve])
        C[solve] = solution.C
        sensitivity[solve] = solution.sensitivity
        ratio_limit[solve] = solution.ratio_limit
        n_roots[solve] = solution.n_roots
        status[solve] = solution.status
    out = {"C": C, "C_sensitivity": sensitivity, "ratio_limit": ratio_limit,
           "n_roots": n_roots, "status": status}
    if inputs["computes_u"]:
        from granflow_cli.model.velocity import u_profile

        y = inputs["y"]
        u = np.full((n, len(y)), np.nan)
        usable = is_usable(status)
        if usable.any():
            if inputs["gamma_b"] is not None:
                gamma_s_prime = inputs["gamma_b"] / ratio[usable]  # R = gamma_b / gamma_s'
            else:
                gamma_s_prime = inputs["gamma_s_prime"]
            # ratio: u_profile then takes c1 from the base condition where the closed
            # form of c1 cancels (velocity_coefficients' docstring).
            with np.errstate(invalid="ignore", over="ignore"):
                u[usable] = u_profile(y, C[usable], eta[usable], y_m[usable],
                                      gamma_s_prime=gamma_s_prime, ratio=ratio[usable])
            # A usable C whose profile the quadrature cannot resolve (C above ~2e5, next to
            # eta L = pi) must not stay flagged valid with NaN profiles.
            unresolved = usable & ~np.isfinite(u).all(axis=1)
            status[unresolved] = Status.U_NOT_RESOLVED
        out["u"] = u
        if inputs.get("computes_u_normalized"):
            out["u_normalized"] = normalized_profiles(u)
    encode_result_chunks(inputs, out)
    out["compute_time"] = time.perf_counter() - started
    return out


def encode_result_chunks(inputs, out):
    """Compress the result's storage chunks here, in the worker, not in the single writer.

    ``inputs["direct_chunks"]`` (from the writer's
    :meth:`~granflow_cli.io.writer.ResultWriter.direct_chunk_specs`): for each variable
    named there, ``out["chunks"][name]`` is the list of ``(offset, bytes)`` of its chunks,
    encoded with the file's own HDF5 filters, written as they are by the main process.
    ``u_normalized`` is then dropped (it is not cached); ``u`` stays for the cache.
    """
    specs = inputs.get("direct_chunks") or {}
    if not specs:
        return
    from granflow_cli.io.writer import encode_chunks

    chunks = {}
    for name, spec in specs.items():
        if name in out:
            chunks[name] = encode_chunks(name, spec, inputs["start"], inputs["stop"], out[name])
    out["chunks"] = chunks
    out.pop("u_normalized", None)


def normalized_profiles(u):
    """u / u(1) of profiles ``u`` (n_points, n_y); NaN where u is NaN or u(1) = 0."""
    from granflow_cli.model.velocity import u_normalized

    with np.errstate(divide="ignore", invalid="ignore"):
        return u_normalized(u)


def failed_point_chunk(inputs, message):
    """The result of a point chunk whose task raised: every point ``task_error``."""
    n = inputs["stop"] - inputs["start"]
    out = {"C": np.full(n, np.nan), "C_sensitivity": np.full(n, np.nan),
           "ratio_limit": np.full(n, np.nan), "n_roots": np.zeros(n, dtype=np.int8),
           "status": np.full(n, Status.TASK_ERROR, dtype=np.int8), "compute_time": 0.0}
    if inputs["computes_u"]:
        out["u"] = np.full((n, len(inputs["y"])), np.nan)
        if inputs.get("computes_u_normalized"):
            out["u_normalized"] = out["u"].copy()
    out["error"] = message
    return out


#: Per-theta results of a numerical-phi solve that are not scalars (the profile) or not
#: numbers (the flag and the message).
BVP_NON_SCALARS = ("phi_bvp", "bvp_status", "bvp_message")
#: Scalar fields of a numerical-phi result, with their value when there is no solution:
#: NaN, but 0 nodes and 0 s where no solve ran.  The names come from the glossary's
#: numerical-phi section (plus the implied depth), the one list of them.
BVP_SCALARS = {name: {"bvp_n_nodes": 0, "bvp_wall_time": 0.0}.get(name, np.nan)
               for name in NUMERICAL_PHI_NAMES + ("depth",) if name not in BVP_NON_SCALARS}
#: Results read from the :class:`~granflow_cli.bvp.PhiSolution` where its status is usable
#: (NaN otherwise): result name -> solution field.
_FROM_SOLUTION = {"phi_l2_error": "l2_error", "bvp_mass_error": "mass_error",
                  "bvp_max_residual": "max_residual", "p_c_surface": "p_c_surface",
                  "p_c_surface_condition": "p_c_surface_condition",
                  "surface_layer": "surface_layer"}


def solve_bvp_group(group):
    """The numerical phi at each inclination of ``group`` (a list of bvp_inputs dicts).

    Returns a list of dicts: ``theta_index``, ``phi_bvp`` (n_y), the scalars of
    :data:`BVP_SCALARS`, ``bvp_status`` (int), ``bvp_message`` (str).  A solver exception at
    one inclination flags that inclination ``task_error`` with the error text; the others
    are still solved.
    """
    from granflow_cli.bvp import implied_depth, solve_phi

    results = []
    for inputs in group:
        out = {"theta_index": inputs["theta_index"],
               "phi_bvp": np.full(len(inputs["y"]), np.nan), **BVP_SCALARS}
        try:
            solution = solve_phi(inputs["phi_max"], inputs["phi_bar"], inputs["l_star"],
                                 y=inputs["y"], mode=inputs["mode"],
                                 alpha_star=inputs["alpha_star"], tol=inputs["tol"],
                                 method=inputs["method"])
        except Exception as error:  # one bad inclination must not sink the sweep
            out["bvp_status"] = int(Status.TASK_ERROR)
            out["bvp_message"] = _error_text(error)
            out["error"] = out["bvp_message"]
            results.append(out)
            continue
        status = int(solution.status)
        out["bvp_status"] = status
        message = solution.message or MESSAGES[Status(status)]
        if solution.warnings:
            message += "; warnings: " + "; ".join(str(w) for w in solution.warnings)
        out["bvp_message"] = message
        out["bvp_n_nodes"] = int(solution.n_nodes)
        out["bvp_wall_time"] = float(solution.wall_time)
        out["alpha_star"] = _float(solution.alpha_star)
        if is_usable(status):
            out["phi_bvp"] = np.asarray(solution.phi, dtype=np.float64)
            for name, field in _FROM_SOLUTION.items():
                out[name] = _float(getattr(solution, field))
            if inputs["depth"] is not None:
                d = inputs["depth"]
                out["depth"] = float(implied_depth(solution.alpha_star, d["alpha"], d["rho_s"],
                                                   d["g"], inputs["theta"]))
        results.append(out)
    return results


def failed_bvp_group(group, message):
    """The results of a numerical-phi task that raised as a whole."""
    return [{"theta_index": inputs["theta_index"],
             "phi_bvp": np.full(len(inputs["y"]), np.nan), **BVP_SCALARS,
             "bvp_status": int(Status.TASK_ERROR), "bvp_message": message, "error": message}
            for inputs in group]


def _float(value):
    """A diagnostic as a float; None (not available) becomes NaN."""
    return np.nan if value is None else float(value)


def _error_text(error):
    """One line: the exception type, its message and where it was raised."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno})" if frames else ""
    return " ".join(f"{type(error).__name__}: {error}{where}".split())
