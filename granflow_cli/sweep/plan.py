"""The plan of a sweep: which distinct solves it needs and how they are batched. Pure.

From a :class:`~granflow_cli.sweep.config.Config` and the registry of solve kinds
(:mod:`granflow_cli.sweep.kinds`):

* the *scene* of the analytic model is ``(theta|y_m, eta)``, or ``(theta,)`` with eta from
  [material] by (10b), or ``(theta[, l])`` with ``eta = "bvp"`` (eta from the alpha* the
  numerical phi solves for); the points are the scene times the ratios;
* each enabled kind gets an index (its dims) and flat ranges of it, its tasks: the
  numerical phi is one solve per distinct (theta, l*) with a compressible solution (never
  per grid point); C and u are chunks of a fixed size in bytes
  (:data:`~granflow_cli.sweep.kinds.chunks.TASK_BYTES`: the memory of a run does not grow
  with the sweep);
* only the variables in ``config.output.variables`` are planned.

Nothing here runs a solver or touches a file; :func:`make_plan` is cheap even for 1e8
points (ranges are index pairs, their inputs built on demand by the kinds).
"""

import math
from dataclasses import dataclass

import numpy as np

from granflow_cli.io.cache import cache_key
from granflow_cli.io.errors import UserError
from granflow_cli.io.schema import FileSchema
from granflow_cli.model import closures
from granflow_cli.model.status import Status
from granflow_cli.wording import plural

from . import kinds as registry
from .config import ConfigError
from .kinds.scene import scene
from .layout import build_schema
from .provenance import source_hash
from .variants import base_plans, varied_kinds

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
    l_values: np.ndarray        #: the l* of the numerical phi solves
    kinds: tuple                #: the enabled kinds, in run order
    spaces: dict                #: kind key -> (dims, shape) of its index
    ranges: dict                #: kind key -> ((start, stop), ...) of its tasks
    own: dict                   #: kind key -> indices into ranges[key] this run computes
    layouts: dict               #: kind key -> storage chunk shape over its index (or None)
    schema: FileSchema
    sweep_hash: str             #: hash of everything that changes the numbers
    shard: tuple | None = None  #: (K, N): this run does the K-th of N parts

    # -- the points (C and u of (12)) -------------------------------------------------------
    @property
    def point_dims(self):
        return self.spaces.get("points", ((), ()))[0]

    @property
    def point_shape(self):
        return self.spaces.get("points", ((), ()))[1]

    @property
    def chunks(self):
        return self.ranges.get("points", ())

    @property
    def chunk_size(self):
        chunks = self.chunks
        return chunks[0][1] - chunks[0][0] if chunks else 0

    @property
    def n_points(self):
        return math.prod(self.point_shape) if self.point_shape else 0

    @property
    def computes_points(self):
        return bool(self.point_dims)

    @property
    def computes_u(self):
        return any(self.config.wants(v) for v in ("u", "u_normalized"))

    @property
    def n_c_solves(self):
        if not self.n_points:
            return 0
        per_first = self.n_points // len(self.first.values)
        return int(np.count_nonzero(self.first.status == Status.VALID)) * per_first

    # -- per theta ------------------------------------------------------------------------
    @property
    def n_bvp_solves(self):
        return sum(stop - start for start, stop in self.ranges.get("phi_bvp", ()))

    @property
    def output_bytes(self):
        return self.schema.nbytes()

    # -- tasks ----------------------------------------------------------------------------
    def kind(self, key):
        """The enabled kind ``key`` as this plan runs it (over its variant axes, if any)."""
        return next(k for k in self.kinds if k.key == key)

    def task_kinds(self):
        """The kinds that run tasks of their own (not inside another's), in run order."""
        return tuple(k for k in self.kinds if k.key in self.ranges and k.inside is None)

    def task_counts(self, own=True):
        """``[(kind, n_tasks), ...]`` of the tasks (of this shard if ``own``)."""
        source = self.own if own else self.ranges
        return [(k, len(source[k.key])) for k in self.task_kinds()]

    def n_tasks(self, own=True):
        return sum(n for _, n in self.task_counts(own))

    def gil_share(self, kind):
        """Share of the time of ``kind``'s tasks that holds the GIL: the largest of its own
        ``gil_share_in`` and that of a kind running inside it."""
        config = self.config
        return max([kind.gil_share_in(config)] + [i.gil_share_in(config) for i in self.kinds
                                                  if i.inside == kind.key])

    def gil_seconds(self):
        """Estimated seconds of this shard's tasks that hold the GIL (their time times
        :meth:`gil_share`), by the kinds' cost models."""
        return self.seconds(self.gil_share)

    def seconds(self, weight=lambda kind: 1.0):
        """Estimated seconds of this shard's tasks, each kind's times ``weight(kind)``."""
        total = 0.0
        for k in self.task_kinds():
            share = weight(k)
            if share:
                ranges = self.ranges[k.key]
                total += share * sum(k.cost(self, *ranges[index]) for index in self.own[k.key])
        return total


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


def output_grid(config):
    """The y grid of the profiles: uniform, clustered toward the surface, or given.

    ``surface``: half the nodes uniform on [0, 1], half geometric in the distance to the
    surface ``1 - y`` from 1e-9 (the numerical phi's own truncation) to 0.5, so that a
    surface layer of any thickness above :data:`SURFACE_LAYER_MIN` holds at least
    :data:`SURFACE_NODES` nodes (11.5 per decade at n_y = 201) without knowing it before
    the solve -- from n_y = 156 on; below it :func:`surface_grid_warning` says so.
    """
    grid = config.grid
    if grid.y is not None:
        return np.asarray(grid.y, dtype=np.float64)
    n_y = config.n_y
    if grid.spacing == "uniform":
        return np.linspace(0.0, 1.0, n_y)
    n_uniform = (n_y + 1) // 2
    uniform = np.linspace(0.0, 1.0, n_uniform)
    near = 1.0 - np.geomspace(0.5, 1e-9, n_y - n_uniform + 2)[1:-1]
    y = np.unique(np.concatenate([uniform, near]))
    while y.size < n_y:  # a node of the geometric part fell on the uniform one
        extra = 0.5 * (y[:-1] + y[1:])[np.argmax(np.diff(y))]
        y = np.unique(np.append(y, extra))
    return y


#: The thinnest surface layer the surface grid resolves, and with how many nodes at least.
SURFACE_LAYER_MIN = 1e-8
SURFACE_NODES = 10


def surface_nodes(y, depth=SURFACE_LAYER_MIN):
    """Nodes of the grid ``y`` within ``depth`` of the surface (``1 - y <= depth``)."""
    return int(np.count_nonzero(1.0 - np.asarray(y) <= depth * (1.0 + 1e-12)))


def surface_grid_warning(config):
    """One line when a ``surface`` grid is too coarse to keep its promise (every surface
    layer thicker than :data:`SURFACE_LAYER_MIN` holds :data:`SURFACE_NODES` nodes), with
    the n_y that keeps it; None otherwise."""
    grid = config.grid
    if grid.y is not None or grid.spacing != "surface":
        return None
    held = surface_nodes(output_grid(config))
    if held >= SURFACE_NODES:
        return None
    need = config.n_y
    while surface_nodes(output_grid(_with_n_y(config, need))) < SURFACE_NODES:
        need += 1
    return (f'grid.n_y = {config.n_y} is too small for spacing = "surface" to put '
            f"{SURFACE_NODES} nodes in every surface layer: one {SURFACE_LAYER_MIN:g} thick "
            f"holds {held}; n_y >= {need} holds {SURFACE_NODES}")


def _with_n_y(config, n_y):
    from dataclasses import replace

    return replace(config, grid=replace(config.grid, n_y=n_y))


def dim_sizes(config, first, y, ls):
    sizes = {first.name: len(first.values), "y": len(y), "l": len(ls)}
    if config.eta is not None:
        sizes["eta"] = len(config.eta)
    if config.ratio is not None:
        sizes["ratio"] = len(config.ratio)
    return sizes


def parse_shard(text):
    """``"2/8"`` -> ``(2, 8)``; ValueError with the rule otherwise."""
    try:
        k, n = (int(part) for part in str(text).split("/"))
    except ValueError:
        raise ValueError("must be K/N with integers 1 <= K <= N, e.g. 3/8") from None
    if not 1 <= k <= n:
        raise ValueError("must be K/N with integers 1 <= K <= N, e.g. 3/8")
    return k, n


class _Draft:
    """What the kinds see while the plan is built (the finished :class:`Plan` after)."""

    def __init__(self, config, y, first, ls):
        self.config, self.y, self.first, self.l_values = config, y, first, ls
        self.sizes = dim_sizes(config, first, y, ls)
        self.spaces = {}
        self.ranges = {}
        self.extra_coords = {}  #: the values of the variant axes' dims


def make_plan(config, shard=None):
    """The :class:`Plan` of ``config``; ``shard=(K, N)`` keeps the K-th of N disjoint parts."""
    if config.variants:
        return _varied_plan(config, shard)
    y = output_grid(config)
    first = first_axis(config)
    draft = _Draft(config, y, first, np.asarray(config.l_values, dtype=np.float64))
    enabled = tuple(k for k in registry.KINDS if k.enabled(config))
    return _planned(config, draft, enabled, shard)


def _planned(config, draft, enabled, shard):
    """The :class:`Plan` of the ``enabled`` kinds: their index spaces, ranges, shard, file."""
    layouts = {}
    for k in enabled:
        dims = k.dims(draft)
        draft.spaces[k.key] = (dims, tuple(draft.sizes[d] for d in dims))
    for k in enabled:
        ranges, storage = k.ranges(draft)
        if ranges is not None:
            draft.ranges[k.key] = tuple(ranges)
        layouts[k.key] = storage
    own = {key: tuple(range(len(r))) for key, r in draft.ranges.items()}
    if shard is not None:
        own = _shard(draft, enabled, shard)
    schema = build_schema(config, draft, enabled, layouts)
    return Plan(config=config, y=draft.y, first=draft.first, l_values=draft.l_values,
                kinds=enabled, spaces=draft.spaces, ranges=draft.ranges, own=own,
                layouts=layouts, schema=schema,
                sweep_hash=_sweep_hash(config, draft, enabled), shard=shard)


def _varied_plan(config, shard):
    """The plan of a sweep with scalar keys as axes (:mod:`.variants`)."""
    _refuse_unsupported_variants(config)
    plans = base_plans(config, make_plan)
    base = plans[tuple(0 for _ in config.variants)]
    enabled = varied_kinds(config, plans, base.kinds)
    draft = _Draft(config, base.y, base.first, base.l_values)
    for _, _, axis in config.variants:
        draft.sizes[axis.name] = len(axis)
        draft.extra_coords[axis.name] = axis.array()
    return _planned(config, draft, enabled, shard)


def _refuse_unsupported_variants(config):
    names = [axis.name for _, _, axis in config.variants]
    if names.count("alpha") > 1:
        raise ConfigError("phi_bvp.alpha", list(config.phi_bvp.alpha.values),
                          "and material.alpha are both axes: give one of them as a list")


def _shard(draft, enabled, shard):
    """The tasks of shard K of N: each kind's ranges dealt to the shards in turn."""
    k, n = shard
    hosts = [kind for kind in enabled if kind.key in draft.ranges and kind.inside is None]
    for kind in hosts:
        if kind.needs and any(need in draft.ranges for need in kind.needs):
            raise UserError("--shard", f"{k}/{n}",
                            f"this sweep's {kind.noun}s need the results of other tasks "
                            "(eta = \"bvp\"): run it without --shard")
    own = {key: tuple(i for i in range(len(r)) if i % n == k - 1)
           for key, r in draft.ranges.items()}
    if not any(own[kind.key] for kind in hosts):
        _refuse_empty_shard(k, n, [(kind, len(draft.ranges[kind.key])) for kind in hosts])
    return own


def _refuse_empty_shard(k, n, counts):
    """A shard with no task would write a file of not_computed values only: refuse it.

    Tasks are dealt to the shards in turn (each kind's), so only the first
    ``max(counts)`` shards get work.
    """
    useful = max((c for _, c in counts), default=0)
    if not useful:
        raise UserError("--shard", f"{k}/{n}", "this sweep has no task to share (its variables "
                        "are closed formulas, computed in the plan): run it without --shard")
    tasks = " and ".join(plural(c, kind.noun, kind.noun_plural) for kind, c in counts if c)
    raise UserError("--shard", f"{k}/{n}",
                    f"shard {k} would compute nothing: this sweep has {tasks}, dealt to the "
                    f"shards in turn, so only shards 1 to {useful} get work; use N <= {useful}"
                    if useful > 1 else
                    f"shard {k} would compute nothing: this sweep's work ({tasks}) all goes to "
                    "shard 1; run it without --shard")


def _sweep_hash(config, draft, enabled):
    """Hash of what changes the numbers or their layout (not paths, schedulers, workers)."""
    settings = {
        "code": source_hash(tuple(m for k in enabled for m in k.code) or ("granflow_cli",)),
        "first": config.first.name, "scene": scene(config)[1],
        "closure": vars(config.closure),
        "material": vars(config.material) if config.material else None,
        "velocity": vars(config.velocity),
        "phi_bvp": vars(config.phi_bvp) if config.phi_bvp else None,
        "variables": list(config.output.variables),
        "ranges": {key: [len(r), r[0] if r else None] for key, r in draft.ranges.items()},
    }
    arrays = {axis.name: axis.array() for axis in (config.first, config.eta, config.ratio)
              if axis is not None}
    arrays["l"] = draft.l_values
    arrays["y"] = draft.y
    return cache_key("sweep", settings, arrays)


def unit_key(kind, inputs):
    """Cache key of a task's inputs for ``kind``: its numbers' code, settings and arrays."""
    settings = {"code": source_hash(tuple(kind.code))}
    arrays = {}
    if inputs.get("direct_chunks"):  # results cached as chunks in the file's layout
        settings["layout"] = {name: [spec["chunk"], spec["shuffle"], spec["level"],
                                     spec["dtype"]]
                              for name, spec in sorted(inputs["direct_chunks"].items())}
    for name, value in inputs.items():
        if name in ("start", "stop", "direct_chunks"):
            continue  # where it goes, not what it is
        if isinstance(value, np.ndarray):
            arrays[name] = value
        else:
            settings[name] = value
    return cache_key(kind.key, settings, arrays)


def unit_inputs(plan, key, index, upstream=None):
    """The inputs of the ``index``-th task of kind ``key`` (built on demand, as the run
    loop builds them); a kind that runs inside another takes its host's ranges."""
    kind = registry.BY_KEY[key]
    start, stop = plan.ranges[kind.inside or key][index]
    return kind.inputs(plan, start, stop, upstream or {})
