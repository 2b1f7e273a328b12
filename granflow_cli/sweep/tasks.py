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

from granflow_cli.model.status import MESSAGES, Status, flow_regime, is_usable


def solve_point_chunk(inputs):
    """C from (13) and, if asked, u(y) from (12) for one contiguous block of points, each
    with its error bound, held to ``rtol`` where the config gives one
    (:func:`granflow_cli.model.accuracy.resolve_points`: the entries above it redone in
    mpmath, and flagged not_resolved if they stay above).

    Parameters
    ----------
    inputs : dict -- from :func:`granflow_cli.sweep.plan.point_chunk_inputs`: per-point
        ``y_m``, ``eta``, ``ratio`` and pre-set ``status`` (points not VALID are not
        solved), the grid ``y``, the velocity scale ``gamma_s_prime`` or ``gamma_b``,
        ``computes_u``, ``computes_u_error_bound`` and ``rtol`` ([accuracy] rtol, or
        None).

    Returns
    -------
    dict with ``C``, ``C_error_bound``, ``C_sensitivity``, ``ratio_limit`` (float64, NaN
    where unsolved), ``n_roots``, ``status`` (int8), ``u`` (n_points, n_y) and
    ``u_error_bound`` (only if ``computes_u``), ``u_normalized`` (u / u(1), only if
    ``computes_u_normalized``: computed here, in the worker, not by the single writer),
    ``compute_time`` [s].
    """
    from granflow_cli.model.accuracy import resolve_points

    started = time.perf_counter()
    y_m, eta, ratio = inputs["y_m"], inputs["eta"], inputs["ratio"]
    status = np.array(inputs["status"], dtype=np.int8)
    n = len(ratio)
    y = inputs["y"]
    computes_u = inputs["computes_u"]
    C, bound = np.full(n, np.nan), np.full(n, np.nan)
    sensitivity = np.full(n, np.nan)
    ratio_limit = np.full(n, np.nan)
    n_roots = np.zeros(n, dtype=np.int8)
    u, u_bound = np.full((n, len(y)), np.nan), np.full(n, np.nan)
    solve = status == Status.VALID
    if solve.any():
        if inputs["gamma_b"] is not None:
            gamma_s_prime = inputs["gamma_b"] / ratio[solve]  # R = gamma_b / gamma_s'
        else:
            gamma_s_prime = inputs["gamma_s_prime"]
        # ratio goes to u: c1 from the base condition where the closed form of c1
        # cancels (velocity_coefficients' docstring).
        result = resolve_points(y, eta[solve], y_m[solve], ratio[solve], gamma_s_prime,
                                inputs.get("rtol"), computes_u,
                                inputs.get("computes_u_error_bound", True))
        solution = result["solution"]
        C[solve], bound[solve] = result["C"], result["C_error_bound"]
        sensitivity[solve] = solution.sensitivity
        ratio_limit[solve] = solution.ratio_limit
        n_roots[solve] = solution.n_roots
        status[solve] = result["status"]
        if computes_u:
            u[solve], u_bound[solve] = result["u"], result["u_error_bound"]
            # A usable C whose profile the quadrature cannot resolve (C above ~2e5, next
            # to eta L = pi) must not stay flagged valid with NaN profiles.
            unresolved = solve & is_usable(status) & ~np.isfinite(u).all(axis=1)
            status[unresolved] = Status.U_NOT_RESOLVED
    out = {"C": C, "C_error_bound": bound, "C_sensitivity": sensitivity,
           "ratio_limit": ratio_limit, "n_roots": n_roots, "status": status}
    if computes_u:
        out["u"], out["u_error_bound"] = u, u_bound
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
    encoded with the file's own HDF5 filters, written (and cached) as they are by the main
    process; the arrays themselves are then dropped (not sent twice).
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
    for name in chunks:
        del out[name]


def run_chain(work):
    """The task function: each kind of ``work["members"]`` (``[(kind key, function,
    inputs), ...]``, a host kind first, then the kinds that run inside it) solved in turn,
    each given the host's result (``work["host"]`` when the host's result came from the
    cache): a host's function takes its inputs, an inside kind's ``(inputs, host_result)``.

    The functions travel with the task (resolved where it was planned), so a worker runs
    the code the run loop chose.  Returns the results, in the order of the members (a kind
    inside may come several times: once per value of an axis its host does not have).
    """
    results = []
    host = work.get("host")
    for _, solve, inputs in work["members"]:
        result = solve(inputs) if host is None else solve(inputs, host)
        results.append(result)
        if host is None:
            host = result
    return results


def run_batch(items):
    """Several short tasks sent as one (``[(function, arg), ...]``): ``[(result,
    error_text or None), ...]``, each task's exception caught on its own, as a dask task
    alone would."""
    out = []
    for function, arg in items:
        try:
            out.append((function(arg), None))
        except Exception as error:
            out.append((None, task_error_text(error)))
    return out


def derive(name, source):
    """An output derived from another by the writer: ``*_normalized`` = profile / its
    value at the surface."""
    if name.endswith("normalized"):
        return normalized_profiles(source)
    raise KeyError(name)


def normalized_profiles(u):
    """u / u(1) of profiles ``u`` (n_points, n_y); NaN where u is NaN or u(1) = 0."""
    from granflow_cli.model.velocity import u_normalized

    with np.errstate(divide="ignore", invalid="ignore"):
        return u_normalized(u)


def failed_result(kind, inputs, message, n_y):
    """The result of a task that raised: every entry ``task_error`` with the error as its
    message (the kind's text outputs), the rest fill values."""
    from granflow_cli import glossary

    from .kinds.base import fill_arrays

    n = inputs["stop"] - inputs["start"]
    out = fill_arrays(kind.outputs, n, n_y, kind.trailing)
    out[kind.status][...] = Status.TASK_ERROR
    for name in kind.outputs:
        if glossary.entry(name).dtype == "str":
            out[name][...] = message
    out["compute_time"] = 0.0
    out["error"] = message
    return out


#: Results read from the :class:`~granflow_cli.bvp.PhiSolution` where its status is usable
#: (NaN otherwise): result name -> solution field.
_FROM_SOLUTION = {"phi_l2_error": "l2_error", "phi_bvp_mass_error": "mass_error",
                  "phi_bvp_max_residual": "max_residual", "p_c_surface": "p_c_surface",
                  "phi_bvp_error_bound": "phi_error_bound",
                  "alpha_star_error_bound": "alpha_star_error_bound",
                  "p_c_surface_condition": "p_c_surface_condition",
                  "surface_layer": "surface_layer"}


def solve_phi_entry(inputs):
    """The numerical phi at one (theta, l*): the kind ``phi_bvp``'s task.

    Returns one-entry arrays of the glossary's numerical-phi outputs (``phi_bvp`` (1, n_y),
    the scalars, ``phi_bvp_status``, ``phi_bvp_message``), ``depth``, and the dense
    solution as ``dense_*`` arrays (:meth:`~granflow_cli.bvp.DensePhi.to_arrays`; empty
    without a usable solve) for the kinds that run on this phi.  A solver exception flags
    this entry ``task_error`` with the error text.
    """
    from granflow_cli import glossary
    from granflow_cli.bvp import implied_depth, solve_phi

    from .kinds.base import fill_arrays

    started = time.perf_counter()
    names = glossary.NUMERICAL_PHI_NAMES + ("depth",)
    out = fill_arrays(names, 1, len(inputs["y"]), {"phi_bvp": ("y",)})
    try:
        solution = solve_phi(inputs["phi_max"], inputs["phi_bar"], inputs["l_star"],
                             y=inputs["y"], mode=inputs["mode"],
                             alpha_star=inputs["alpha_star"], tol=inputs["tol"],
                             method=inputs["method"], solver=inputs["solver"])
    except Exception as error:  # one bad inclination must not sink the sweep
        out["phi_bvp_status"][0] = Status.TASK_ERROR
        out["phi_bvp_message"][0] = out["error"] = located_error_text(error)
        out["compute_time"] = time.perf_counter() - started
        return out
    status = int(solution.status)
    out["phi_bvp_status"][0] = status
    message = solution.message or MESSAGES[Status(status)]
    if solution.warnings:
        message += "; warnings: " + "; ".join(str(w) for w in solution.warnings)
    out["phi_bvp_message"][0] = message
    out["phi_bvp_n_nodes"][0] = int(solution.n_nodes)
    out["phi_bvp_wall_time"][0] = float(solution.wall_time)
    out["alpha_star"][0] = _float(solution.alpha_star)
    if is_usable(status):
        out["phi_bvp"][0] = np.asarray(solution.phi, dtype=np.float64)
        for name, field in _FROM_SOLUTION.items():
            out[name][0] = _float(getattr(solution, field))
        if inputs["depth"] is not None:
            d = inputs["depth"]
            out["depth"][0] = float(implied_depth(solution.alpha_star, d["alpha"], d["rho_s"],
                                                  d["g"], inputs["theta"]))
        if solution.dense is not None:
            for name, value in solution.dense.to_arrays().items():
                out["dense_" + name] = np.asarray(value)
    out["compute_time"] = float(solution.wall_time)
    return out


def solve_full_velocity_chunk(inputs):
    """The full model's velocity on phi (7) for a chunk of scene entries (kind
    ``full_velocity``): :func:`granflow_cli.model.full_velocity.full_velocity_asymptotic`,
    and (12) at the ratio it implies where ``compares``; ratio_full's error bound, and with
    ``rtol`` the entries above it redone in mpmath
    (:func:`granflow_cli.model.accuracy.resolve_ratio_full`)."""
    from granflow_cli.model.accuracy import resolve_ratio_full
    from granflow_cli.model.full_velocity import full_velocity_asymptotic

    from .kinds import BY_KEY
    from .kinds.base import fill_arrays

    started = time.perf_counter()
    kind = BY_KEY["full_velocity"]
    n, y = len(inputs["eta"]), inputs["y"]
    out = fill_arrays(kind.outputs, n, len(y), kind.trailing)
    status = np.array(inputs["status"], dtype=np.int8)
    solve = status == Status.VALID
    if solve.any():
        with np.errstate(all="ignore"):
            result = full_velocity_asymptotic(y, inputs["eta"][solve], inputs["y_m"][solve],
                                              inputs["gamma_s_prime"],
                                              compare=inputs["compares"])
        for name, field in (("ratio_full", "ratio_full"), ("u_full", "u_full"),
                            ("u_l2_error", "u_l2_error"), ("C_at_ratio_full", "C_at_ratio_full"),
                            ("full_first_zero", "first_zero")):
            out[name][solve] = getattr(result, field)
        ratio, bound = result.ratio_full.copy(), result.ratio_full_error_bound.copy()
        resolve_ratio_full(inputs["eta"][solve], inputs["y_m"][solve], ratio, bound,
                           inputs.get("rtol"))
        out["ratio_full"][solve], out["ratio_full_error_bound"][solve] = ratio, bound
        status[solve] = result.status
        # the full model's own outcome, before (12)'s comparison flags its status
        out["flow_regime"][solve] = flow_regime(
            np.where(result.monotone, Status.VALID, result.status), result.ratio_full)
    out["velocity_status"] = status
    out["u_full"] = rescaled(out["u_full"], out["ratio_full"], inputs)
    out["u_full_normalized"] = derive("u_full_normalized", out["u_full"])
    encode_result_chunks(inputs, out)
    out["compute_time"] = time.perf_counter() - started
    return out


def solve_full_velocity_entry(inputs, host):
    """The full model's velocity on the numerical phi of ``host`` (a ``phi_bvp`` result),
    and (12) at ``eta_bvp`` and the ratio it implies: kind ``full_velocity_bvp``."""
    from types import SimpleNamespace

    from granflow_cli.bvp.velocity import compare_bvp, eta_bvp, solve_full_velocity

    from .kinds import BY_KEY
    from .kinds.base import fill_arrays

    started = time.perf_counter()
    kind = BY_KEY["full_velocity_bvp"]
    out = fill_arrays(kind.outputs, 1, len(inputs["y"]), kind.trailing)
    phi_status = int(np.asarray(host["phi_bvp_status"]).ravel()[0])
    # what solve_full_velocity reads of a PhiSolution, rebuilt from the (cached) result
    solution = SimpleNamespace(status=phi_status, dense=dense_phi(host),
                               alpha_star=float(np.asarray(host["alpha_star"]).ravel()[0]),
                               message=str(np.asarray(host["phi_bvp_message"]).ravel()[0]))
    try:
        theta, mu_s = inputs["theta"], inputs["mu_s"]
        out["eta_bvp"][0] = eta_bvp(theta, mu_s, solution, inputs["phi_bar"])[0]
        full = solve_full_velocity(solution, theta, mu_s, y=inputs["y"],
                                   gamma_s_prime=inputs["gamma_s_prime"],
                                   method=inputs["velocity_method"])
        status = int(full.status)
        out["flow_regime_bvp"][0] = flow_regime(status, full.ratio)
        out["ratio_full_bvp"][0] = full.ratio
        out["u_full_bvp"][0] = rescaled(full.u[None, :], np.array([full.ratio]), inputs)[0]
        out["u_full_bvp_normalized"][0] = full.u_normalized
        out["full_first_zero_bvp"][0] = full.first_zero
        out["surface_traction_bvp"][0] = full.surface_traction
        if inputs["compares"] and status == Status.VALID:
            comparison = compare_bvp(full, theta, mu_s, solution, inputs["phi_bar"])
            out["u_l2_error_bvp"][0] = comparison.u_l2_error
            out["C_at_ratio_full_bvp"][0] = comparison.C
            status = int(comparison.status)
        out["velocity_status_bvp"][0] = status
    except Exception as error:  # one bad solve must not sink the sweep
        out["velocity_status_bvp"][0] = Status.TASK_ERROR
        out["error"] = located_error_text(error)
    out["compute_time"] = time.perf_counter() - started
    return out


def rescaled(u, ratio, inputs):
    """Profiles ``u`` (n, n_y), solved at ``gamma_s_prime``, at the velocity scale the config
    fixes: unchanged, or with ``u'(0) = gamma_b`` where ``[velocity] gamma_b`` is given
    (u'(0) = ratio * gamma_s'; NaN where the ratio is: a reversing flow has no such scale)."""
    if inputs.get("gamma_b") is None:
        return u
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = inputs["gamma_b"] / (np.asarray(ratio) * inputs["gamma_s_prime"])
    return u * factor[:, None]


def dense_phi(result):
    """The :class:`~granflow_cli.bvp.DensePhi` a ``phi_bvp`` result carries, or None."""
    from granflow_cli.bvp import DensePhi

    arrays = {k[len("dense_"):]: v for k, v in result.items() if k.startswith("dense_")}
    return DensePhi.from_arrays(arrays) if arrays else None


def _float(value):
    """A diagnostic as a float; None (not available) becomes NaN."""
    return np.nan if value is None else float(value)


def task_error_text(error):
    """One line: the exception type and message of a task that raised on a dask worker
    (where it was raised is in the worker's log)."""
    return " ".join(f"{type(error).__name__}: {error}".split())


def located_error_text(error):
    """One line: the exception type, its message and where it was raised."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno})" if frames else ""
    return " ".join(f"{type(error).__name__}: {error}{where}".split())
