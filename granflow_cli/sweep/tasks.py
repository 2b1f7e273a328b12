"""The units of work a sweep sends to dask: plain functions, plain arrays in and out.

Each function takes the dict built by :mod:`granflow_cli.sweep.plan` and returns a dict
of numpy arrays (and a few numbers and strings), so a task can run in a thread, a local
process or a remote worker, and its result can be cached and written by the main
process.  A point that has no solution comes back as NaN with its status; a solver that
raises for one inclination flags that inclination only.  An exception escaping a whole
task is turned into ``task_error`` points by the executor.
"""

import math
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
    ``compute_time`` [s]; why points are not_resolved, compactly (a few among possibly
    millions): ``reason_index`` (int64, into the chunk) and ``reason_text`` (str, one per
    index).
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
    reasons = {}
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
        reasons = result["reasons"]
        if computes_u:
            u[solve], u_bound[solve] = result["u"], result["u_error_bound"]
            # A usable C whose profile the quadrature cannot resolve (C above ~2e5, next
            # to eta L = pi) must not stay flagged valid with NaN profiles.
            unresolved = solve & is_usable(status) & ~np.isfinite(u).all(axis=1)
            status[unresolved] = Status.U_NOT_RESOLVED
    out = {"C": C, "C_error_bound": bound, "C_sensitivity": sensitivity,
           "ratio_limit": ratio_limit, "n_roots": n_roots, "status": status}
    out.update(reason_arrays(np.flatnonzero(solve), reasons))
    if computes_u:
        out["u"], out["u_error_bound"] = u, u_bound
        if inputs.get("computes_u_normalized"):
            out["u_normalized"] = normalized_profiles(u)
    encode_result_chunks(inputs, out)
    out["compute_time"] = time.perf_counter() - started
    return out


#: A range kind's result: the entries with a reason for their flag (indices into the task's
#: range) and those reasons, one each (:func:`reason_arrays`).
REASON_INDEX, REASON_TEXT = "reason_index", "reason_text"


def reason_arrays(solved, reasons):
    """``{REASON_INDEX: int64, REASON_TEXT: str}`` of ``reasons`` ({index among the solved
    entries: text}), the solved entries being at ``solved`` in the task's range.  The texts
    are a str array, which the cache stores as it stores numbers (an object array of a
    result is a text output, a text per entry of the range)."""
    among = np.array(sorted(reasons), dtype=np.int64)
    return {REASON_INDEX: np.asarray(solved, dtype=np.int64)[among],
            REASON_TEXT: np.array([reasons[i] for i in among.tolist()], dtype=str)}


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
    stash = work.get("stash")
    if stash is not None:
        for (kind, _, _), key, result in zip(work["members"], stash["keys"], results):
            stash_arrays(stash["directory"], kind, key, result)
    return results


def stash_arrays(directory, kind, key, result):
    """Write the ``stashed`` arrays of a kind's ``result`` beside its cache entry
    ``(kind, key)`` in ``directory`` (:meth:`granflow_cli.io.cache.ChunkCache.stash`),
    here in the task; they leave the result, which names them in ``result["stashed"]``.
    Where the folder cannot be written they stay (and travel to the writer); a result
    with an error is not cached, so it keeps them too."""
    from granflow_cli.io.cache import ChunkCache

    from .kinds import BY_KEY

    names = [name for name in BY_KEY[kind].stashed if name in result]
    if not names or "error" in result:
        return
    cache = ChunkCache(directory)
    try:
        for name in names:
            cache.stash(kind, key, name, result[name])
    except OSError:
        return
    for name in names:
        del result[name]
    result["stashed"] = names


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
        for prefix, dense in ((DENSE, solution.dense), (DENSE_COARSE, solution.dense_coarse)):
            if dense is not None:
                for name, value in dense.to_arrays().items():
                    out[prefix + name] = np.asarray(value)
    out["compute_time"] = float(solution.wall_time)
    return out


#: Inputs of a block task that hold one value per entry (the rest are the block's).
PHI_ENTRY_INPUTS = ("theta", "phi_max", "phi_bar", "l_star")
VELOCITY_ENTRY_INPUTS = PHI_ENTRY_INPUTS + ("y_m",)
#: The arrays of a DensePhi (:meth:`~granflow_cli.bvp.DensePhi.to_arrays`), and the
#: prefixes of a result's names for the solution and for the coarse solve its bounds
#: compare with.
DENSE_NAMES = ("cubics", "t_nodes", "params")
DENSE, DENSE_COARSE = "dense_", "dense_coarse_"
_MAX_NDIM = 3


def entry_inputs(inputs, j, per_entry):
    """The inputs of entry ``j`` of a block, as a task of that one entry has them."""
    one = dict(inputs)
    for name in per_entry:
        one[name] = float(inputs[name][j])
    one["start"] = inputs["start"] + j
    one["stop"] = one["start"] + 1
    return one


def stacked(results):
    """One result of a block from the results of its entries: every per-entry array
    joined along the entries, the dense solutions packed (:func:`packed_dense`, where an
    entry has one), the compute times summed and the error texts joined with the entry
    they belong to."""
    out = {}
    for name, value in results[0].items():
        if isinstance(value, np.ndarray) and not name.startswith(DENSE):
            out[name] = np.concatenate([r[name] for r in results])
    for prefix in (DENSE, DENSE_COARSE):
        if any(prefix + DENSE_NAMES[0] in r for r in results):
            out.update(packed_dense(results, prefix))
    out["compute_time"] = float(sum(r["compute_time"] for r in results))
    errors = [f"entry {j}: {r['error']}" for j, r in enumerate(results) if "error" in r]
    if errors:
        out["error"] = "; ".join(errors)
    return out


def packed_dense(results, prefix=DENSE):
    """The ``<prefix>*`` arrays of several entries' results as two arrays (each one more
    to cache and to send costs the single writer ~0.1 ms): ``<prefix>values``, every
    entry's arrays flattened one after the other, and ``<prefix>shapes`` (n,
    len(DENSE_NAMES), 4): each array's ndim and shape, ndim -1 where the entry has no
    such solution."""
    shapes = np.full((len(results), len(DENSE_NAMES), _MAX_NDIM + 1), -1, dtype=np.int64)
    parts = []
    for j, result in enumerate(results):
        if prefix + DENSE_NAMES[0] not in result:
            continue
        for k, name in enumerate(DENSE_NAMES):
            array = np.asarray(result[prefix + name])
            shapes[j, k, 0] = array.ndim
            shapes[j, k, 1:1 + array.ndim] = array.shape
            parts.append(array.ravel().astype(np.float64))
    return {prefix + "values": np.concatenate(parts) if parts else np.empty(0),
            prefix + "shapes": shapes}


def unpacked_dense(result, n, prefix=DENSE):
    """The ``<prefix>*`` arrays of each of the ``n`` entries of a block's result (the
    inverse of :func:`packed_dense`): a list of dicts, {} where an entry has none."""
    out = [{} for _ in range(n)]
    if prefix + "values" not in result:
        return out
    flat = np.asarray(result[prefix + "values"])
    offset = 0
    for j, rows in enumerate(np.asarray(result[prefix + "shapes"]).tolist()):
        for name, row in zip(DENSE_NAMES, rows):
            if row[0] < 0:
                break
            shape = tuple(row[1:1 + row[0]])
            size = math.prod(shape)
            out[j][prefix + name] = flat[offset:offset + size].reshape(shape)
            offset += size
    return out


def solve_phi_block(inputs):
    """The numerical phi on each entry of a block of (theta, l*): the kind ``phi_bvp``'s
    task, :func:`solve_phi_entry` entry by entry (each entry's bits do not depend on
    the block it is solved in)."""
    return stacked([solve_phi_entry(entry_inputs(inputs, j, PHI_ENTRY_INPUTS))
                    for j in range(inputs["stop"] - inputs["start"])])


def solve_full_velocity_block(inputs, host):
    """The full velocity on each numerical phi of a block (``host``: the block's
    ``phi_bvp`` result): :func:`solve_full_velocity_entry` entry by entry."""
    out = []
    n = inputs["stop"] - inputs["start"]
    for j, (dense, coarse) in enumerate(zip(unpacked_dense(host, n),
                                            unpacked_dense(host, n, DENSE_COARSE))):
        one_host = {name: np.asarray(host[name])[j:j + 1]
                    for name in ("phi_bvp_status", "alpha_star", "phi_bvp_message",
                                 "alpha_star_error_bound")
                    if name in host}
        one_host.update(dense)
        one_host.update(coarse)
        out.append(solve_full_velocity_entry(entry_inputs(inputs, j, VELOCITY_ENTRY_INPUTS),
                                             one_host))
    return stacked(out)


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

    from granflow_cli.bvp.velocity import (COLLOCATION_KH, COLLOCATION_SUBSTEPS, VelocityBounds,
                                           compare_bvp, eta_bvp, solve_full_velocity,
                                           velocity_bounds)

    from .kinds import BY_KEY
    from .kinds.base import fill_arrays

    started = time.perf_counter()
    kind = BY_KEY["full_velocity_bvp"]
    out = fill_arrays(kind.outputs, 1, len(inputs["y"]), kind.trailing)
    phi_status = int(np.asarray(host["phi_bvp_status"]).ravel()[0])
    # what solve_full_velocity reads of a PhiSolution, rebuilt from the (cached) result
    solution = SimpleNamespace(status=phi_status, dense=dense_phi(host),
                               dense_coarse=dense_phi(host, DENSE_COARSE),
                               alpha_star=float(np.asarray(host["alpha_star"]).ravel()[0]),
                               message=str(np.asarray(host["phi_bvp_message"]).ravel()[0]))
    steps = dict(kh_max=inputs.get("kh_max", COLLOCATION_KH),
                 min_substeps=inputs.get("min_substeps", COLLOCATION_SUBSTEPS))
    try:
        theta, mu_s = inputs["theta"], inputs["mu_s"]
        out["eta_bvp"][0] = eta = eta_bvp(theta, mu_s, solution, inputs["phi_bar"])[0]
        if np.isfinite(eta):
            # eta ~ alpha*^(-1/2): half alpha*'s relative error, and its own rounding
            alpha_bound = float(np.asarray(host.get("alpha_star_error_bound", np.nan)).ravel()[0])
            out["eta_bvp_error_bound"][0] = 0.5 * alpha_bound + 4.0 * np.finfo(float).eps
        full = solve_full_velocity(solution, theta, mu_s, y=inputs["y"],
                                   gamma_s_prime=inputs["gamma_s_prime"],
                                   method=inputs["velocity_method"], **steps)
        bounds = (velocity_bounds(solution, full, theta, mu_s, y=inputs["y"],
                                  gamma_s_prime=inputs["gamma_s_prime"], **steps)
                  if inputs.get("bounds", True) else VelocityBounds())
        rtol = inputs.get("rtol")
        unresolved = None
        if rtol is not None and _exceeds(bounds, rtol, inputs):
            solution, full, bounds = _escalated(inputs, solution, full, bounds, steps)
            if _exceeds(bounds, rtol, inputs):
                unresolved = (f"{MESSAGES[Status.NOT_RESOLVED]}: error bounds ratio "
                              f"{bounds.ratio:.2g}, u {_u_bound(bounds, inputs):.2g} exceed "
                              f"accuracy.rtol = {rtol:g} after one refinement (phi tol "
                              f"{inputs['tol'] / ESCALATION_TOL_FACTOR:g}, steps halved)")
        status = int(full.status)
        out["ratio_full_bvp_error_bound"][0] = bounds.ratio
        out["u_full_bvp_error_bound"][0] = _u_bound(bounds, inputs)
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
        if unresolved is not None:
            status = int(Status.NOT_RESOLVED)
        out["velocity_status_bvp"][0] = status
        out["velocity_message_bvp"][0] = unresolved or full.message
    except Exception as error:  # one bad solve must not sink the sweep
        out["velocity_status_bvp"][0] = Status.TASK_ERROR
        out["velocity_message_bvp"][0] = out["error"] = located_error_text(error)
    out["compute_time"] = time.perf_counter() - started
    return out


#: An entry whose velocity bound exceeds ``[accuracy] rtol`` is solved once more with the
#: phi at tol / ESCALATION_TOL_FACTOR (twice the nodes: the phi's error, which dominates
#: the velocity's, falls ~16 times) and the march's steps halved.
ESCALATION_TOL_FACTOR = 16.0


def _u_bound(bounds, inputs):
    # u'(0) = gamma_b fixes the scale by the ratio: its error is u's too
    return bounds.u + (bounds.ratio if inputs.get("gamma_b") is not None else 0.0)


def _exceeds(bounds, rtol, inputs):
    """Whether a velocity's bounds exceed rtol (NaN: no bound to hold, as a reversing
    flow's ratio)."""
    return any(b > rtol for b in (bounds.ratio, _u_bound(bounds, inputs)) if not np.isnan(b))


def _escalated(inputs, solution, full, bounds, steps):
    """The entry solved again, phi and velocity, one step finer (ESCALATION_TOL_FACTOR);
    the first solve's where the finer one fails."""
    from granflow_cli.bvp import solve_phi
    from granflow_cli.bvp.velocity import solve_full_velocity, velocity_bounds

    finer = solve_phi(inputs["phi_max"], inputs["phi_bar"], inputs["l_star"], y=inputs["y"],
                      tol=inputs["tol"] / ESCALATION_TOL_FACTOR)
    if finer.status != Status.VALID:
        return solution, full, bounds
    half = dict(kh_max=0.5 * steps["kh_max"], min_substeps=steps["min_substeps"])
    again = solve_full_velocity(finer, inputs["theta"], inputs["mu_s"], y=inputs["y"],
                                gamma_s_prime=inputs["gamma_s_prime"],
                                method=inputs["velocity_method"], **half)
    if again.status not in (Status.VALID, Status.FLOW_REVERSAL):
        return solution, full, bounds
    return finer, again, velocity_bounds(finer, again, inputs["theta"], inputs["mu_s"],
                                         y=inputs["y"], gamma_s_prime=inputs["gamma_s_prime"],
                                         **half)


def rescaled(u, ratio, inputs):
    """Profiles ``u`` (n, n_y), solved at ``gamma_s_prime``, at the velocity scale the config
    fixes: unchanged, or with ``u'(0) = gamma_b`` where ``[velocity] gamma_b`` is given
    (u'(0) = ratio * gamma_s'; NaN where the ratio is: a reversing flow has no such scale)."""
    if inputs.get("gamma_b") is None:
        return u
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = inputs["gamma_b"] / (np.asarray(ratio) * inputs["gamma_s_prime"])
    return u * factor[:, None]


def dense_phi(result, prefix=DENSE):
    """The :class:`~granflow_cli.bvp.DensePhi` a ``phi_bvp`` result carries (``prefix``
    DENSE_COARSE: its coarse solve), or None."""
    from granflow_cli.bvp import DensePhi

    arrays = {name: result[prefix + name] for name in DENSE_NAMES if prefix + name in result}
    return DensePhi.from_arrays(arrays) if len(arrays) == len(DENSE_NAMES) else None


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
