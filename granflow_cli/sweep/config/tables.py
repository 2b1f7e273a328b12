"""The tables of a sweep config, each key stated once: its default, its check, its doc.

A table is a frozen dataclass whose :func:`~.schema.key` fields are its TOML keys;
:func:`~.schema.build` makes it from the TOML table.  Rules between keys (one key only
with another, a key that needs another table) are named functions in :mod:`.rules`.
"""

import re
from dataclasses import dataclass
from pathlib import Path

from .axes import axis
from .schema import ConfigError, choice, derived, integer, is_number, key, matching, names_from
from .schema import number, string

# -- the one list of each choice in the code base ------------------------------------------
SCHEDULERS = ("threads", "processes", "synchronous", "distributed", "slurm", "pbs")
#: Local scheduler used when [compute] scheduler is absent, for numpy work (the analytic
#: points: 1.2e5 at n_y = 201 in 4.07 s on threads, 5.31 s on processes, 2 cores;
#: docs/report.md, benchmark row `analytic 120000 pts`): numpy
#: releases the GIL, and threads save the process start-up and the transfer of results.
#: Solves that hold the GIL move to processes or to this process
#: (:func:`granflow_cli.sweep.executors.scheduler_for`).
DEFAULT_SCHEDULER = "threads"
#: Schedulers that submit batch jobs (the only ones with the job keys of [compute]).
BATCH_SCHEDULERS = ("slurm", "pbs")
FORMATS = ("netcdf", "hdf5")
BVP_MODES = ("regular", "fixed_alpha")
BVP_METHODS = ("logit", "paper")
BVP_SOLVERS = ("fast", "scipy")
#: ``[grid] spacing``; a grid given as ``[grid] y`` has the spacing "explicit".
GRID_SPACINGS = ("uniform", "surface")
VELOCITY_MODELS = ("asymptotic", "full", "both")
#: ``[output] cache``: what happens to the cache of finished tasks after a clean run.
CACHE_POLICIES = ("clear", "keep")
#: Largest y grid accepted: beyond this a single profile row is ~8 MB and more nodes
#: only multiply the file size.
MAX_N_Y = 1_000_000

_MEMORY = re.compile(r"^\s*\d+(\.\d+)?\s*([KMGT]i?B|[KMGT])\s*$", re.IGNORECASE)
_WALLTIME = re.compile(r"^(\d+-)?\d{1,3}(:\d{2}){0,2}$")
_ADDRESS = re.compile(r"^([a-z0-9+]+://)?[\w.\-\[\]:]+:\d+$", re.IGNORECASE)
_POSITIVE = number(positive=True)
#: A network interface's name as Linux spells it (at most 15 characters: IFNAMSIZ - 1).
_INTERFACE = re.compile(r"^[A-Za-z0-9_.:@-]{1,15}$")
#: What starts a directive line of each batch system (dask-jobqueue writes it).
_DIRECTIVE_PREFIXES = ("#SBATCH", "#PBS")


def _lines(example, *, directives=False):
    """A list of one-line, non-empty strings (a single string is a list of one):
    ``[compute] job_extra_directives`` (the options alone: dask-jobqueue writes the
    ``#SBATCH`` / ``#PBS`` before each) and ``job_script_prologue`` (shell lines)."""
    def check(name, value):
        values = [value] if isinstance(value, str) else value
        if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
            raise ConfigError(name, value, f"must be a list of strings, e.g. {example}")
        for line in values:
            if not line.strip() or "\n" in line or "\r" in line:
                raise ConfigError(name, value, f"every entry must be one non-empty line, e.g. "
                                  f"{example}")
            if directives and line.lstrip().upper().startswith(_DIRECTIVE_PREFIXES):
                raise ConfigError(name, value, f"give each option without its #SBATCH or #PBS "
                                  f"(dask-jobqueue writes it), e.g. {example}")
        return tuple(line.strip() for line in values)
    return check


def _or_axis(dim, scalar):
    """The check of a scalar key that may also be an axis of the sweep (a list or a range
    table, as in [sweep]), the dimension ``dim`` of the outputs that depend on it: a float,
    or an :class:`Axis` of two or more values."""
    def check(name, value):
        if isinstance(value, (list, dict)):
            values = axis(dim, value, key=name)
            for item in values.values:
                scalar(name, item)
            return values if len(values) > 1 else values.values[0]
        return scalar(name, value)
    return check
_COUNT = integer(1)


def _fit(name, index):
    """The default coefficient of the fits of granflow_cli.model.closures (imported when a
    config is parsed, not when the CLI starts: the model imports scipy)."""
    def default():
        from granflow_cli.model import closures

        return getattr(closures, name)[index]
    return default


@dataclass(frozen=True)
class Closure:
    """[closure]: coefficients of the linear fits (8a), (8b) in tan(theta)."""

    phi_max_slope: float = key(check=number(), doc="slope a of (8a)",
                               factory=_fit("PHI_MAX_FIT", 0))
    phi_max_intercept: float = key(check=number(), doc="intercept b of (8a)",
                                   factory=_fit("PHI_MAX_FIT", 1))
    phi_bar_slope: float = key(check=number(), doc="slope a of (8b)",
                               factory=_fit("PHI_BAR_FIT", 0))
    phi_bar_intercept: float = key(check=number(), doc="intercept b of (8b)",
                                   factory=_fit("PHI_BAR_FIT", 1))


@dataclass(frozen=True)
class Material:
    """[material]: dimensionless mu_s, l* and alpha* of (10b); dimensional data for H."""

    mu_s: float | None = key(None, _or_axis("mu_s", _POSITIVE),
                             "friction coefficient mu_s of (10b); a list or range: an axis")
    l: float | None = key(None, _POSITIVE, "l*, the nonlocal length / H")  # noqa: E741
    alpha: float | None = key(None, _or_axis("alpha", _POSITIVE),
                              "alpha* of (10b); a list or range: an axis")
    alpha_pa: float | None = key(None, _POSITIVE, "dimensional pressure scale alpha [Pa]")
    rho_s: float | None = key(None, _POSITIVE, "grain density [kg m-3]")
    g: float = key(9.81, _POSITIVE, "gravity [m s-2]")

    @property
    def gives_eta(self):
        """True when mu_s, l and alpha are all given, so that eta(theta) follows from (10b)."""
        return None not in (self.mu_s, self.l, self.alpha)

    @property
    def gives_depth(self):
        """True when the dimensional data for the implied depth H are given."""
        return self.alpha_pa is not None and self.rho_s is not None


@dataclass(frozen=True)
class Velocity:
    """[velocity]: the scale (gamma_s' = u''(1) or gamma_b = u'(0) fixed) and the model."""

    gamma_s_prime: float | None = key(-1.0, number(negative=True), "u''(1); None with gamma_b")
    gamma_b: float | None = key(None, _POSITIVE, "u'(0), instead of gamma_s_prime")
    model: str = key("asymptotic", choice(VELOCITY_MODELS),
                     '"asymptotic": (12) only; "full": the full model (4b) on every phi of '
                     'the sweep; "both": both')

    @property
    def full(self):
        """True when the full model (4b) is solved."""
        return self.model in ("full", "both")


@dataclass(frozen=True)
class PhiBvp:
    """[phi_bvp]: settings of the numerical phi solve (its presence requests it)."""

    mode: str = key("regular", choice(BVP_MODES), "regular: alpha* solved for; fixed_alpha")
    #: l*; defaults to material.l, else 0.01; None when l* is the axis sweep.l (then the
    #: solves are at config.l_values)
    l: float | None = key(0.01, _POSITIVE, "l* of the solve (one value; sweep.l for an axis)")  # noqa: E741
    alpha: float | None = key(None, _or_axis("alpha", _POSITIVE),
                              "alpha*, fixed_alpha mode only; a list or range: an axis")
    tol: float = key(1e-6, _or_axis("tol", number(positive=True, below=(
        1, "must be in (0, 1), e.g. 1e-6"))), "relative tolerance of solve_phi; or an axis")
    method: str = key("logit", choice(BVP_METHODS), "formulation of the solve (docs/bvp.md)")
    solver: str = key("fast", choice(BVP_SOLVERS), "fast: compiled collocation with an error "
                      "bound (docs/bvp.md section 10); scipy: solve_bvp")


#: The range of ``[accuracy] rtol``: below 1e-13 float64 cannot hold a bound (C and u are
#: good to a few eps at best), above 1e-1 a number has no digit left.
RTOL_RANGE = (1e-13, 1e-1)


def _rtol(name, value):
    """``[accuracy] rtol``: a float in :data:`RTOL_RANGE` (an int is never in it)."""
    low, high = RTOL_RANGE
    if not is_number(value) or not low <= float(value) <= high:
        raise ConfigError(name, value, f"must be a float in [{low:g}, {high:g}], e.g. 1e-6")
    return float(value)


@dataclass(frozen=True)
class Accuracy:
    """[accuracy]: the relative accuracy wanted for every output (absent: each solver's
    own settings, the values of a run without the table)."""

    rtol: float | None = key(None, _rtol, "relative error wanted, in [1e-13, 1e-1]; each "
                             "solve kind chooses its settings from it and flags the "
                             "entries it cannot bring below it not_resolved")


@dataclass(frozen=True)
class Compute:
    """[compute]: where and how the solves run."""

    scheduler: str = key(DEFAULT_SCHEDULER, choice(SCHEDULERS), "where the tasks run")
    address: str | None = key(None, matching(_ADDRESS, 'must be a scheduler address like '
                                             '"tcp://10.0.0.5:8786"', nonempty=True),
                              'dask scheduler, with scheduler = "distributed"')
    workers: int | None = key(None, _COUNT, "workers (None: one per core)")
    chunk_size: int | None = key(None, _COUNT, "points per task (None: from the sweep)")
    cores: int | None = key(None, _COUNT, "cores per batch job")
    memory: str | None = key(None, matching(_MEMORY, 'must be a size like "4GB" or "16GiB"',
                                            strip=True), "memory per batch job")
    walltime: str | None = key(None, matching(_WALLTIME, 'must be a duration like "01:30:00"'),
                               "walltime of a batch job")
    queue: str | None = key(None, string, "batch queue")
    account: str | None = key(None, string, "batch account")
    jobs: int = key(1, _COUNT, "batch jobs")
    # dask-jobqueue's own names for the options below
    log_directory: str | None = key(None, string, "folder of the worker jobs' logs (default: "
                                    "<output>.logs, beside the output)")
    job_extra_directives: tuple = key((), _lines('["--qos=short"]', directives=True),
                                      "more directives of each worker job, e.g. "
                                      '["--qos=short"] (without #SBATCH)')
    job_script_prologue: tuple = key((), _lines('["module load python/3.11"]'),
                                     "shell lines run before each worker starts, e.g. "
                                     '["module load python/3.11", "source venv/bin/activate"]')
    interface: str | None = key(None, matching(_INTERFACE, 'must be a network interface\'s '
                                               'name, like "ib0" or "eth0"', nonempty=True),
                                "network interface of the dask scheduler and workers")
    #: False when the scheduler is the default: a run with a single task then runs in
    #: this process (starting a cluster would cost more than the task).
    scheduler_given: bool = derived(False)


def _grid_y(name, value):
    """An explicit y grid: at least 3 numbers, strictly increasing, within [0, 1]."""
    if not isinstance(value, list) or len(value) < 3 or not all(is_number(v) for v in value):
        raise ConfigError(name, value, "must be a list of at least 3 numbers")
    y = [float(v) for v in value]
    if not all(0.0 <= v <= 1.0 for v in y):
        raise ConfigError(name, value, "every value must be in [0, 1] (0 at the base, 1 at "
                          "the free surface)")
    if any(b <= a for a, b in zip(y, y[1:])):
        raise ConfigError(name, value, "must be strictly increasing")
    if y[-1] != 1.0:
        raise ConfigError(name, value, "must end at 1 (the free surface): profiles are "
                          "normalised by their value there")
    if len(y) > MAX_N_Y:
        raise ConfigError(name, value, f"must hold at most {MAX_N_Y} values")
    return tuple(y)


@dataclass(frozen=True)
class Grid:
    """[grid]: the y grid of the profiles."""

    n_y: int = key(201, integer(3, maximum=(MAX_N_Y, f"must be at most {MAX_N_Y} (a uniform "
                                            "grid that fine resolves nothing more of the "
                                            "profiles)")), "number of y nodes")
    spacing: str = key("uniform", choice(GRID_SPACINGS),
                       '"surface" clusters the nodes toward y = 1 (thin surface layers); '
                       '"explicit" when y is given')
    y: tuple | None = key(None, _grid_y, "the nodes themselves (instead of n_y and spacing)")

    def __len__(self):
        return self.n_y


@dataclass(frozen=True)
class Output:
    """[output]: where the result goes and what it holds."""

    path: Path = key(None, lambda name, value: Path(string(name, value)),
                     "the NetCDF file (default outputs/<config stem>.nc)")
    formats: tuple = key(("netcdf",), names_from(FORMATS, "format"), "netcdf and/or hdf5")
    #: the variables written (resolved by .variables: never empty)
    variables: tuple = key((), None, "names to write (default: all available)")
    compression: dict = key(check=lambda name, value: _compression(name, value), factory=dict,
                            doc='filters: a name of io.schema.COMPRESSIONS for every variable, '
                                'or a table {u = "shuffle+zlib1", default = "none"}')
    cache: str = key("clear", choice(CACHE_POLICIES),
                     '"clear": the cache of finished tasks is removed after a clean run; '
                     '"keep": kept, so that a changed config recomputes only what it changes')
    cache_limit: int = key(1 << 30, lambda name, value: _size(name, value),
                           'largest cache kept with cache = "keep" (oldest entries go first), '
                           'e.g. "2GiB"')
    #: where the path came from: "default", "output.path" or "--output" (for messages)
    path_from: str = derived("default")

    @property
    def netcdf_path(self):
        return self.path

    @property
    def hdf5_path(self):
        return self.path.with_suffix(".h5")

    def paths(self):
        """The files this output writes, in ``formats`` order."""
        return tuple(self.netcdf_path if f == "netcdf" else self.hdf5_path for f in self.formats)


_SIZE = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([KMGT]i?)?B?\s*$", re.IGNORECASE)
_SIZE_UNITS = {"": 1, "k": 10**3, "m": 10**6, "g": 10**9, "t": 10**12,
               "ki": 2**10, "mi": 2**20, "gi": 2**30, "ti": 2**40}


def _size(name, value):
    """A size in bytes: a positive integer, or a string like "500MB" or "2GiB"."""
    if isinstance(value, int) and not isinstance(value, bool) and value > 0:
        return value
    match = _SIZE.match(value) if isinstance(value, str) else None
    if match is None or not float(match.group(1)) > 0:
        raise ConfigError(name, value, 'must be a size like "500MB" or "2GiB"')
    return int(float(match.group(1)) * _SIZE_UNITS[(match.group(2) or "").lower()])


def _compression(name, value):
    """``[output] compression``: a filter name for all variables, or a table of them by
    variable name (``default`` for the others); names from the glossary."""
    from granflow_cli import glossary
    from granflow_cli.io.schema import COMPRESSIONS

    from .schema import suggest

    table = {"default": value} if isinstance(value, str) else value
    if not isinstance(table, dict) or not table:
        raise ConfigError(name, value, f"must be one of {', '.join(COMPRESSIONS)}, or a table "
                          'of them by variable, e.g. {u = "shuffle+zlib1", default = "none"}')
    known = ("default",) + glossary.names()
    for variable, filters in table.items():
        if variable not in known:
            raise ConfigError(f"{name}.{variable}", filters, f"unknown variable; "
                              f"{suggest(variable, known)}give a variable name or default")
        choice(tuple(COMPRESSIONS))(f"{name}.{variable}", filters)
    return dict(table)


#: The keys of [sweep] (its values are axes, parsed by .axes).
SWEEP_KEYS = ("theta", "y_m", "eta", "ratio", "l")
#: The tables of a config, in the order the top-level "allowed" list names them.
TABLES = {"sweep": None, "grid": Grid, "closure": Closure, "material": Material,
          "velocity": Velocity, "phi_bvp": PhiBvp, "accuracy": Accuracy, "compute": Compute,
          "output": Output}
TOP_LEVEL_KEYS = ("title",) + tuple(TABLES)
