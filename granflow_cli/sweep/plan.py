"""The plan of a sweep: which distinct solves it needs and how they are batched. Pure.

From a :class:`~granflow_cli.sweep.config.Config`:

* the per-inclination quantities (closures (8a), (8b), (7a), eta by (10b), the asymptotic
  phi (7)) are evaluated once per distinct theta, here, because they are closed formulas;
* the numerical phi is one solve per distinct theta with a compressible solution (never
  per grid point), batched in small groups;
* C and u are one solve per (y_m, eta, ratio) point with a valid y_m and eta, batched in
  chunks: contiguous blocks of the C-order flattened point space ``(theta|y_m, eta,
  ratio)``, of a fixed size in bytes (:data:`TASK_BYTES`: the memory of a run does not grow
  with the sweep), large enough that dask's per-task cost is a few percent of the task;
* only the variables in ``config.output.variables`` are planned.

Nothing here runs a solver or touches a file; :func:`make_plan` is cheap even for 1e6
points (chunks are stored as index ranges, their inputs built on demand by
:func:`point_chunk_inputs`).
"""

import math
from dataclasses import dataclass

import numpy as np

from granflow_cli import __version__
from granflow_cli.io.cache import cache_key
from granflow_cli.io.schema import (FileSchema, VariableSpec, aligned_point_chunks,
                                    flag_attrs)
from granflow_cli.model import closures
from granflow_cli.model.phi import phi_asymptotic
from granflow_cli.model.status import FLAG_MEANINGS, FLAG_VALUES, Status
from granflow_cli.wording import plural

from .config import BVP_VARIABLES, CLOSURE_VARIABLES, POINT_VARIABLES, VELOCITY_VARIABLES

#: Automatic chunk size: a fixed amount of results per task [bytes], whatever the size of
#: the sweep, so that what is in flight (a bounded window of tasks) and the size of every
#: allocation are the same at 1e4 and at 1e8 points: peak memory does not grow with the
#: sweep (issue 5).  8 MiB is ~2500 points of C + u + u_normalized at n_y = 201 (under a
#: second of work on one core, against dask's ~1 ms per task).
TASK_BYTES = 8 << 20
#: Bounds of the automatic chunk size [points]: at least a few hundred points per task
#: (dask's per-task cost), at most 4096 (sweeps without profiles, ~64 bytes per point).
MIN_CHUNK_POINTS = 256
MAX_CHUNK_POINTS = 4096
#: Largest result of one task [bytes] when choosing the chunk size automatically (wins
#: over MIN_CHUNK_POINTS for very long profiles).
MAX_CHUNK_BYTES = 16 << 20
#: Numerical-phi solves per task: a solve is ~30 ms, so a few per task keep dask's
#: overhead small without serialising short sweeps.
MAX_BVP_GROUP = 4
#: Largest storage (compression) chunk of a variable [bytes].
STORAGE_CHUNK_BYTES = 1 << 20


@dataclass(frozen=True, eq=False)
class FirstAxis:
    """Per-value quantities of the first axis (theta or y_m); arrays of its length."""

    name: str
    values: np.ndarray
    y_m: np.ndarray
    status: np.ndarray                 #: int8 Status: VALID or why no point can be solved
    phi_max: np.ndarray | None = None  #: theta axis only
    phi_bar: np.ndarray | None = None
    eta: np.ndarray | None = None      #: eta(theta) by (10b), with [material] only


@dataclass(frozen=True, eq=False)
class Plan:
    """What a sweep computes and how it is batched (see the module docstring)."""

    config: object
    y: np.ndarray
    first: FirstAxis
    point_dims: tuple
    point_shape: tuple
    chunk_size: int
    chunks: tuple              #: ((start, stop), ...) over the flattened point space
    bvp_indices: tuple         #: theta indices whose numerical phi is solved
    bvp_groups: tuple          #: bvp_indices batched into tasks
    n_c_solves: int
    schema: FileSchema
    sweep_hash: str            #: hash of everything that changes the numbers
    shard: tuple | None = None  #: (K, N): this run does the K-th of N parts
    own_chunks: tuple = ()     #: chunk indices this run (shard) computes
    own_bvp_groups: tuple = ()

    @property
    def n_points(self):
        return math.prod(self.point_shape) if self.point_shape else 0

    @property
    def computes_points(self):
        return bool(self.point_dims)

    @property
    def computes_u(self):
        return any(self.config.wants(v) for v in VELOCITY_VARIABLES)

    @property
    def n_bvp_solves(self):
        return len(self.bvp_indices)

    @property
    def n_theta_closures(self):
        return len(self.first.values) if self.first.name == "theta" else 0

    @property
    def output_bytes(self):
        return self.schema.nbytes()


# ---------------------------------------------------------------------------------------
def first_axis(config):
    """Closures per value of the first axis: (8a), (8b), (7a), regime, eta by (10b)."""
    values = config.first.array()
    if config.first.name == "y_m":
        return FirstAxis("y_m", values, y_m=values,
                         status=np.full(values.shape, Status.VALID, dtype=np.int8))
    fit = config.closure
    phi_max = closures.phi_max(values, fit.phi_max_slope, fit.phi_max_intercept)
    phi_bar = closures.phi_bar(values, fit.phi_bar_slope, fit.phi_bar_intercept)
    y_m = closures.matching_point(phi_max, phi_bar)
    status = closures.phi_regime(phi_max, phi_bar).astype(np.int8)
    eta = None
    if config.eta_from_material:
        material = config.material
        eta, eta_status = closures.eta_from_material(values, material.mu_s, material.l,
                                                     material.alpha, phi_max, phi_bar)
        # The regime explains more than eta_undefined does: keep it where both fail.
        status = np.where(status == Status.VALID, eta_status, status).astype(np.int8)
    return FirstAxis("theta", values, y_m=y_m, status=status, phi_max=phi_max,
                     phi_bar=phi_bar, eta=eta)


def auto_chunk_size(n_y, computes_u):
    """Points per task when [compute] chunk_size is not given: :data:`TASK_BYTES` of results.

    Depends on the grid and the variables only: never on the number of points (memory in
    flight independent of the sweep's size) nor on the number of workers (a rerun with
    other workers finds the same chunks in the cache).
    """
    per_point = 64 + (2 * 8 * n_y if computes_u else 0)  # bytes of results per point
    by_memory = max(1, MAX_CHUNK_BYTES // per_point)
    target = max(MIN_CHUNK_POINTS, TASK_BYTES // per_point)
    return int(min(by_memory, MAX_CHUNK_POINTS, target))


def point_layout(point_shape, n_y, computes_u, chunk_size=None):
    """Points per task and the storage chunks of per-point variables, aligned.

    Returns ``(chunk_size, storage)``: ``storage`` is the storage chunk shape over the
    point dims from :func:`~granflow_cli.io.schema.aligned_point_chunks` (None: no aligned
    layout, the writer's default chunks), and every task covers whole storage chunks
    (``chunk_size`` a multiple of their flat size), so that no compressed chunk is
    written by two tasks (read back, decompressed, recompressed).  A ``chunk_size`` given
    in [compute] is kept; the storage chunks are then chosen to divide it if they can.
    """
    n_points = math.prod(point_shape)
    per_point = 8 * n_y if computes_u else 8  # bytes of the largest variable per point
    if chunk_size:
        storage, _ = aligned_point_chunks(point_shape, per_point, divides=chunk_size)
        return int(chunk_size), storage
    target = min(auto_chunk_size(n_y, computes_u), n_points)
    # Storage chunks no larger than a task, so that a task can hold whole chunks.
    storage, block = aligned_point_chunks(point_shape, per_point,
                                          target_bytes=min(STORAGE_CHUNK_BYTES,
                                                           target * per_point))
    if storage is None:
        return target, None
    return max(1, target // block) * block, storage


def parse_shard(text):
    """``"2/8"`` -> ``(2, 8)``; ValueError with the rule otherwise."""
    try:
        k, n = (int(part) for part in str(text).split("/"))
    except ValueError:
        raise ValueError("must be K/N with integers 1 <= K <= N, e.g. 3/8") from None
    if not 1 <= k <= n:
        raise ValueError("must be K/N with integers 1 <= K <= N, e.g. 3/8")
    return k, n


def make_plan(config, shard=None):
    """The :class:`Plan` of ``config``; ``shard=(K, N)`` keeps the K-th of N disjoint parts."""
    y = np.linspace(0.0, 1.0, config.n_y)
    first = first_axis(config)
    point_dims = tuple(axis.name for axis in config.point_axes)
    point_shape = tuple(len(axis) for axis in config.point_axes)
    n_points = math.prod(point_shape) if point_shape else 0
    computes_u = any(config.wants(v) for v in VELOCITY_VARIABLES)

    if n_points:
        chunk_size, storage = point_layout(point_shape, config.n_y, computes_u,
                                           config.compute.chunk_size)
        chunks = tuple((start, min(start + chunk_size, n_points))
                       for start in range(0, n_points, chunk_size))
        per_first = n_points // len(first.values)
        n_c_solves = int(np.count_nonzero(first.status == Status.VALID)) * per_first
    else:
        chunk_size, chunks, n_c_solves, storage = 0, (), 0, None

    wants_bvp = config.phi_bvp is not None and any(config.wants(v) for v in BVP_VARIABLES)
    if wants_bvp:
        # eta_undefined concerns the velocity only: the numerical phi exists there.
        regime = closures.phi_regime(first.phi_max, first.phi_bar)
        bvp_indices = tuple(int(i) for i in np.flatnonzero(regime == Status.VALID))
    else:
        bvp_indices = ()
    group = max(1, min(MAX_BVP_GROUP, len(bvp_indices) // 8))
    bvp_groups = tuple(bvp_indices[i:i + group] for i in range(0, len(bvp_indices), group))

    if shard is None:
        own_chunks, own_bvp = tuple(range(len(chunks))), bvp_groups
    else:
        k, n = shard
        own_chunks = tuple(i for i in range(len(chunks)) if i % n == k - 1)
        own_bvp = tuple(g for i, g in enumerate(bvp_groups) if i % n == k - 1)
        if not own_chunks and not own_bvp:
            _refuse_empty_shard(k, n, len(chunks), len(bvp_groups))

    sweep_hash = _sweep_hash(config, chunk_size)
    schema = build_schema(config, y, first, point_dims, point_shape, storage)
    return Plan(config=config, y=y, first=first, point_dims=point_dims, point_shape=point_shape,
                chunk_size=chunk_size, chunks=chunks, bvp_indices=bvp_indices,
                bvp_groups=bvp_groups, n_c_solves=n_c_solves, schema=schema,
                sweep_hash=sweep_hash, shard=shard, own_chunks=own_chunks,
                own_bvp_groups=own_bvp)


def _refuse_empty_shard(k, n, n_chunks, n_groups):
    """A shard with no task would write a file of not_computed values only: refuse it.

    Tasks are dealt to the shards in turn (point chunks and numerical-phi groups each), so
    only the first ``max(n_chunks, n_groups)`` shards get work.
    """
    from granflow_cli.io.errors import UserError

    useful = max(n_chunks, n_groups)
    if not useful:
        raise UserError("--shard", f"{k}/{n}", "this sweep has no task to share (its variables "
                        "are closed formulas, computed in the plan): run it without --shard")
    tasks = " and ".join(
        [plural(n_chunks, "point chunk")] * bool(n_chunks)
        + [plural(n_groups, "group") + " of numerical phi solves"] * bool(n_groups))
    raise UserError("--shard", f"{k}/{n}",
                    f"shard {k} would compute nothing: this sweep has {tasks}, dealt to the "
                    f"shards in turn, so only shards 1 to {useful} get work; use N <= {useful}"
                    if useful > 1 else
                    f"shard {k} would compute nothing: this sweep's work ({tasks}) all goes to "
                    "shard 1; run it without --shard")


def _sweep_hash(config, chunk_size):
    """Hash of what changes the numbers or their layout (not paths, schedulers, workers)."""
    settings = {
        "version": __version__,
        "first": config.first.name, "eta_from_material": config.eta_from_material,
        "n_y": config.n_y, "closure": vars(config.closure),
        "material": vars(config.material) if config.material else None,
        "velocity": vars(config.velocity),
        "phi_bvp": vars(config.phi_bvp) if config.phi_bvp else None,
        "variables": list(config.output.variables), "chunk_size": chunk_size,
    }
    arrays = {axis.name: axis.array() for axis in (config.first, config.eta, config.ratio)
              if axis is not None}
    return cache_key("sweep", settings, arrays)


# ---------------------------------------------------------------------------------------
# Inputs of the tasks, built on demand (and their cache keys)
# ---------------------------------------------------------------------------------------
def point_chunk_inputs(plan, chunk_index):
    """The inputs of one point chunk: per-point y_m, eta, ratio and the pre-set status.

    Returns a dict of plain numpy arrays and numbers (picklable, small), the argument of
    :func:`granflow_cli.sweep.tasks.solve_point_chunk`.
    """
    config = plan.config
    start, stop = plan.chunks[chunk_index]
    index = np.unravel_index(np.arange(start, stop), plan.point_shape)
    i_first = index[0]
    ratio = config.ratio.array()[index[-1]]
    if config.eta is None:
        eta = plan.first.eta[i_first]
    else:
        eta = config.eta.array()[index[1]]
    velocity = config.velocity
    return {
        "start": start, "stop": stop,
        "y_m": np.ascontiguousarray(plan.first.y_m[i_first], dtype=np.float64),
        "eta": np.ascontiguousarray(eta, dtype=np.float64),
        "ratio": np.ascontiguousarray(ratio, dtype=np.float64),
        "status": np.ascontiguousarray(plan.first.status[i_first], dtype=np.int8),
        "y": plan.y,
        "gamma_s_prime": velocity.gamma_s_prime,
        "gamma_b": velocity.gamma_b,
        "computes_u": plan.computes_u,
        "computes_u_normalized": config.wants("u_normalized"),
    }


def point_chunk_key(inputs):
    """Cache key of a point chunk: a hash of its inputs (not of its position)."""
    settings = {"version": __version__, "gamma_s_prime": inputs["gamma_s_prime"],
                "gamma_b": inputs["gamma_b"], "computes_u": inputs["computes_u"]}
    arrays = {k: inputs[k] for k in ("y_m", "eta", "ratio", "status", "y")}
    return cache_key("points", settings, arrays)


def bvp_inputs(plan, theta_index):
    """The inputs of the numerical phi solve at one inclination."""
    config = plan.config
    settings = config.phi_bvp
    material = config.material
    return {
        "theta_index": int(theta_index),
        "theta": float(plan.first.values[theta_index]),
        "phi_max": float(plan.first.phi_max[theta_index]),
        "phi_bar": float(plan.first.phi_bar[theta_index]),
        "l_star": settings.l, "mode": settings.mode, "alpha_star": settings.alpha,
        "tol": settings.tol, "method": settings.method, "y": plan.y,
        "depth": ({"alpha": material.alpha_pa, "rho_s": material.rho_s, "g": material.g}
                  if material is not None and material.gives_depth else None),
    }


def bvp_key(inputs):
    """Cache key of one numerical phi solve."""
    settings = {k: inputs[k] for k in ("theta", "phi_max", "phi_bar", "l_star", "mode",
                                       "alpha_star", "tol", "method", "depth")}
    settings["version"] = __version__
    return cache_key("bvp", settings, {"y": inputs["y"]})


def first_axis_values(plan):
    """The per-theta variables computed here (closures and the asymptotic phi)."""
    first = plan.first
    if first.name != "theta":
        return {}
    values = {"phi_max": first.phi_max, "phi_bar": first.phi_bar, "y_m": first.y_m,
              "closure_status": first.status,
              "phi": phi_asymptotic(plan.y, first.phi_max, first.phi_bar)}
    if first.eta is not None:
        values["eta"] = first.eta
    return {k: v for k, v in values.items() if plan.config.wants(k)}


# ---------------------------------------------------------------------------------------
# The file layout
# ---------------------------------------------------------------------------------------
def build_schema(config, y, first, point_dims, point_shape, storage=None):
    """The :class:`FileSchema` of the result: only the variables asked for.

    ``storage``: the storage chunk shape over the point dims of the per-point variables
    (from :func:`point_layout`; None: the writer's default).
    """
    dims = {first.name: len(first.values)}
    coords = {first.name: first.values}
    for name, size in zip(point_dims, point_shape):
        dims[name] = size
        if name not in coords:
            coords[name] = getattr(config, name).array()
    flags = flag_attrs(FLAG_VALUES, FLAG_MEANINGS)
    first_dim = (first.name,)
    layout = {
        "phi_max": first_dim, "phi_bar": first_dim, "y_m": first_dim,
        "closure_status": first_dim, "phi": first_dim + ("y",), "eta": first_dim,
        **{name: first_dim for name in BVP_VARIABLES}, "phi_bvp": first_dim + ("y",),
        "depth": first_dim,
        "C": point_dims, "C_sensitivity": point_dims, "n_roots": point_dims,
        "ratio_limit": point_dims, "u": point_dims + ("y",),
        "u_normalized": point_dims + ("y",), "status": point_dims,
    }
    dtypes = {"closure_status": "i1", "bvp_status": "i1", "status": "i1", "n_roots": "i1",
              "bvp_n_nodes": "i4", "bvp_message": "str"}
    variables = []
    for name in config.output.variables:
        extra = flags if name in ("closure_status", "bvp_status", "status") else {}
        chunks = None
        if storage is not None and layout[name][:len(point_dims)] == point_dims:
            chunks = tuple(storage) + tuple(len(y) for d in layout[name][len(point_dims):])
        variables.append(VariableSpec(name, layout[name], dtypes.get(name, "f8"), extra,
                                      chunks))
    if any("y" in spec.dims for spec in variables):  # no profile asked for: no y axis
        dims["y"] = len(y)
        coords["y"] = y
    return FileSchema(dims=dims, coords=coords, variables=tuple(variables),
                      attrs=solver_attrs(config))


def solver_attrs(config):
    """Global attributes recording the solver settings (the config text is there too)."""
    attrs = {}
    if config.has_theta:
        fit = config.closure
        attrs["closure_fits"] = (
            f"phi_max = {fit.phi_max_slope!r} tan(theta) + {fit.phi_max_intercept!r} (8a); "
            f"phi_bar = {fit.phi_bar_slope!r} tan(theta) + {fit.phi_bar_intercept!r} (8b)")
    if config.eta_from_material:
        m = config.material
        attrs["eta_from"] = f"(10b) with mu_s = {m.mu_s!r}, l* = {m.l!r}, alpha* = {m.alpha!r}"
    if config.ratio is not None:
        v = config.velocity
        attrs["velocity_scale"] = (f"gamma_s' = {v.gamma_s_prime!r}" if v.gamma_b is None
                                   else f"gamma_b = {v.gamma_b!r} (gamma_s' = gamma_b / ratio)")
        attrs["C_solver"] = "granflow_cli.model.ratio.solve_c (13)"
        attrs["velocity_solver"] = ("granflow_cli.model.velocity.u_profile (12), as corrected "
                                    "in docs/model.md")
    if config.phi_bvp is not None:
        b = config.phi_bvp
        attrs["phi_bvp_solver"] = (
            f"granflow_cli.bvp.solve_phi mode = {b.mode}, l* = {b.l!r}, "
            + (f"alpha* = {b.alpha!r}, " if b.alpha is not None else "")
            + f"tol = {b.tol!r}, method = {b.method}")
    return attrs
