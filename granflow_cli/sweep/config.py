"""Sweep configuration: TOML text -> typed, frozen dataclasses, validated before any solve.

The TOML layout (the names are the interface users script against)::

    title = "..."                      # optional
    [sweep]   theta | y_m (exactly one), eta (or [material]), ratio
              a value is a number, a list, or {start, stop, num, spacing = "linear"|"log"}
    [grid]    n_y
    [closure] phi_max_slope, phi_max_intercept, phi_bar_slope, phi_bar_intercept
    [material] mu_s, l, alpha (dimensionless, (10b)); alpha_pa, rho_s, g (for the depth H)
    [velocity] gamma_s_prime | gamma_b
    [phi_bvp] mode, l, alpha, tol, method
    [compute] scheduler, address, workers, chunk_size, cores, memory, walltime, queue,
              account, jobs
    [output]  path, formats, variables

Every rejection is a :class:`ConfigError` naming the key, the value and what is allowed,
on one line.  Unknown keys are rejected with a "did you mean" suggestion.
"""

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granflow_cli import glossary
from granflow_cli.io.errors import NO_VALUE, UserError, show_value, toml_value
from granflow_cli.model.closures import PHI_BAR_FIT, PHI_MAX_FIT

#: Largest y grid accepted: beyond this a single profile row is ~8 MB and more nodes
#: only multiply the file size.
MAX_N_Y = 1_000_000


class ConfigError(UserError):
    """A config value that granflow refuses; the message names key, value and fix.

    The value is spelled as in TOML (``true``, ``"threads"``, ``[3.0, "7"]``): what the
    user typed, not Python's repr of what tomllib returned.
    """

    show = staticmethod(toml_value)


class ConfigFileError(ConfigError):
    """The config file named on the command line cannot be read.  Its name is a
    command-line value, spelled like the other commands' (``CONFIG = 'x.toml'``)."""

    show = staticmethod(show_value)


SCHEDULERS = ("threads", "processes", "synchronous", "distributed", "slurm", "pbs")
#: Local scheduler used when [compute] scheduler is absent.  Measured with
#: ``python -m granflow_cli.bench.sweep`` on the project's 2-core machine (loaded), two
#: workers: 1.2e5 analytic points (n_y = 201) 35.1 s with threads against 45.7 s with
#: processes; 40 numerical phi solves 3.8 s against 5.5 s; 160 solves 8.9 s against
#: 10.0 s.  The physics spends its time in numpy/scipy, which release the GIL, and
#: threads save the process start-up and the transfer of results.
DEFAULT_SCHEDULER = "threads"
FORMATS = ("netcdf", "hdf5")
BVP_MODES = ("regular", "fixed_alpha")
BVP_METHODS = ("logit", "paper")
SPACINGS = ("linear", "log")

#: Variables a sweep can write, by the part of the config that makes them available.
CLOSURE_VARIABLES = ("phi_max", "phi_bar", "y_m", "closure_status", "phi")
#: The per-theta results of the numerical phi, from the glossary (the one list of them).
BVP_VARIABLES = glossary.NUMERICAL_PHI_NAMES
POINT_VARIABLES = ("C", "C_sensitivity", "n_roots", "ratio_limit", "u", "u_normalized", "status")
#: Written whenever their group is: a value without its flag cannot be interpreted.
ALWAYS_WITH_GROUP = {"closure_status", "bvp_status", "status"}
VELOCITY_VARIABLES = ("u", "u_normalized")


# ---------------------------------------------------------------------------------------
# The typed configuration
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One sweep axis: its name and its values, in the order the user gave them."""

    name: str
    values: tuple
    given_as: str = "list"  #: "number", "list", "linear range" or "log range" (for `plan`)

    def __len__(self):
        return len(self.values)

    def array(self):
        """The values as a float64 array."""
        return np.asarray(self.values, dtype=np.float64)


@dataclass(frozen=True)
class Closure:
    """Coefficients of the linear fits (8a), (8b) in tan(theta)."""

    phi_max_slope: float = PHI_MAX_FIT[0]
    phi_max_intercept: float = PHI_MAX_FIT[1]
    phi_bar_slope: float = PHI_BAR_FIT[0]
    phi_bar_intercept: float = PHI_BAR_FIT[1]


@dataclass(frozen=True)
class Material:
    """Material data: dimensionless mu_s, l* and alpha* of (10b); dimensional data for H."""

    mu_s: float | None = None
    l: float | None = None          # noqa: E741 -- the paper's l* (nonlocal length / H)
    alpha: float | None = None      #: alpha* of (10b)
    alpha_pa: float | None = None   #: dimensional pressure scale alpha [Pa]
    rho_s: float | None = None      #: grain density [kg m-3]
    g: float = 9.81                 #: gravity [m s-2]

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
    """Scale of the velocity: either gamma_s' = u''(1) or gamma_b = u'(0) is fixed."""

    gamma_s_prime: float | None = -1.0
    gamma_b: float | None = None


@dataclass(frozen=True)
class PhiBvp:
    """Settings of the numerical phi solve (its presence in the config requests it)."""

    mode: str = "regular"
    l: float = 0.01                 # noqa: E741 -- l*
    alpha: float | None = None      #: alpha*, fixed_alpha mode only
    tol: float = 1e-6
    method: str = "logit"


@dataclass(frozen=True)
class Compute:
    """Where and how the solves run."""

    scheduler: str = DEFAULT_SCHEDULER
    #: False when the scheduler is the default: a run with a single task then runs in
    #: this process (starting a cluster would cost more than the task).
    scheduler_given: bool = False
    address: str | None = None
    workers: int | None = None      #: None: one per core
    chunk_size: int | None = None   #: points per task; None: chosen from the sweep size
    cores: int | None = None
    memory: str | None = None
    walltime: str | None = None
    queue: str | None = None
    account: str | None = None
    jobs: int = 1


@dataclass(frozen=True)
class Output:
    """Where the result goes and what it holds."""

    path: Path
    formats: tuple = ("netcdf",)
    variables: tuple = ()           #: the variables written (resolved: never empty)
    #: where the path came from: "default", "output.path" or "--output" (for messages)
    path_from: str = "default"

    @property
    def netcdf_path(self):
        return self.path

    @property
    def hdf5_path(self):
        return self.path.with_suffix(".h5")

    def paths(self):
        """The files this output writes, in ``formats`` order."""
        return tuple(self.netcdf_path if f == "netcdf" else self.hdf5_path for f in self.formats)


@dataclass(frozen=True)
class Config:
    """A validated sweep configuration."""

    first: Axis                     #: theta or y_m
    eta: Axis | None                #: None: eta(theta) from [material]
    ratio: Axis | None              #: None when no point variable is requested
    n_y: int
    output: Output
    title: str = ""
    closure: Closure = field(default_factory=Closure)
    material: Material | None = None
    velocity: Velocity = field(default_factory=Velocity)
    phi_bvp: PhiBvp | None = None
    compute: Compute = field(default_factory=Compute)
    text: str = ""                  #: the TOML text, copied to the file
    source: str = "config.toml"     #: where the text came from (messages, history)

    @property
    def has_theta(self):
        return self.first.name == "theta"

    @property
    def eta_from_material(self):
        return self.eta is None and self.ratio is not None

    @property
    def point_axes(self):
        """The axes of the sweep points, outermost first (empty: no point variables)."""
        if self.ratio is None:
            return ()
        if self.eta is None:
            return (self.first, self.ratio)
        return (self.first, self.eta, self.ratio)

    def wants(self, name):
        return name in self.output.variables


# ---------------------------------------------------------------------------------------
# Parsing helpers
# ---------------------------------------------------------------------------------------
_SCHEMA = {
    "": ("title", "sweep", "grid", "closure", "material", "velocity", "phi_bvp", "compute",
         "output"),
    "sweep": ("theta", "y_m", "eta", "ratio"),
    "grid": ("n_y",),
    "closure": ("phi_max_slope", "phi_max_intercept", "phi_bar_slope", "phi_bar_intercept"),
    "material": ("mu_s", "l", "alpha", "alpha_pa", "rho_s", "g"),
    "velocity": ("gamma_s_prime", "gamma_b"),
    "phi_bvp": ("mode", "l", "alpha", "tol", "method"),
    "compute": ("scheduler", "address", "workers", "chunk_size", "cores", "memory", "walltime",
                "queue", "account", "jobs"),
    "output": ("path", "formats", "variables"),
}
_RANGE_KEYS = ("start", "stop", "num", "spacing")
_TABLES = tuple(k for k in _SCHEMA[""] if k != "title")


def _dotted(table, key):
    return f"{table}.{key}" if table else key


def _suggest(word, choices):
    """'did you mean "x"? ' for the closest of ``choices`` (case-insensitive), or ''."""
    word = str(word)
    lowered = {c.lower(): c for c in choices}
    if word.lower() in lowered:
        return f'did you mean "{lowered[word.lower()]}"? '
    close = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
    return f'did you mean "{lowered[close[0]]}"? ' if close else ""


def _check_keys(table, mapping, allowed, what=None):
    """Refuse keys not in ``allowed``, suggesting the closest allowed one."""
    for key, value in mapping.items():
        if key in allowed:
            continue
        hint = _suggest(key, allowed)
        where = what or (f"[{table}]" if table else "the top level")
        raise ConfigError(_dotted(table, key), value,
                          f"unknown key in {where}; {hint}allowed: {', '.join(allowed)}")


def _table(doc, name):
    value = doc.get(name, None)
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ConfigError(name, value, f"must be a table [{name}], not a single value")
    _check_keys(name, value, _SCHEMA[name])
    return value


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(table, key, value, *, positive=False, negative=False, open01=False, finite=True):
    """A float from a TOML number, with the range checks named in the message (which shows
    the value as given: ``-1``, not ``-1.0``)."""
    dotted = _dotted(table, key)
    if not _is_number(value):
        raise ConfigError(dotted, value, "must be a number")
    number = float(value)
    if finite and not math.isfinite(number):
        raise ConfigError(dotted, value, "must be a finite number (no nan or inf)")
    if positive and not number > 0:
        raise ConfigError(dotted, value, "must be > 0")
    if negative and not number < 0:
        raise ConfigError(dotted, value, "must be < 0")
    if open01 and not 0 < number < 1:
        raise ConfigError(dotted, value, "must be in the open interval (0, 1)")
    return number


def _integer(table, key, value, minimum):
    dotted = _dotted(table, key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(dotted, value, f"must be an integer >= {minimum}")
    if value < minimum:
        raise ConfigError(dotted, value, f"must be an integer >= {minimum}")
    return value


def _choice(table, key, value, choices):
    dotted = _dotted(table, key)
    if not isinstance(value, str) or value not in choices:
        hint = _suggest(value, choices)
        raise ConfigError(dotted, value, f"{hint}allowed: {', '.join(choices)}")
    return value


def _string(table, key, value):
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(_dotted(table, key), value, "must be a non-empty string")
    return value


#: Axis rules: (check, message) applied to every value.
_AXIS_RULES = {
    "theta": (lambda v: 0.0 < v < 90.0, "every value must be an inclination in (0, 90) degrees"),
    "y_m": (lambda v: 0.0 < v < 1.0, "every value must be a matching point in (0, 1)"),
    "eta": (lambda v: v > 0.0, "every value must be > 0"),
    "ratio": (lambda v: v < 0.0,
              "every value must be < 0: the model needs gamma_b / gamma_s' < 0 (a base shear "
              "rate and a surface slope of opposite signs)"),
}


def _axis(key, value):
    """An :class:`Axis` from a number, a list of numbers or a range table."""
    dotted = f"sweep.{key}"
    if _is_number(value):
        values, given_as = [float(value)], "number"
    elif isinstance(value, list):
        if not value:
            raise ConfigError(dotted, value, "empty axis: give at least one value")
        for item in value:
            if not _is_number(item):
                raise ConfigError(dotted, value, "a list must hold numbers only")
        values, given_as = [float(v) for v in value], "list"
    elif isinstance(value, dict):
        values, given_as = _range(dotted, value)
    else:
        raise ConfigError(dotted, value, "must be a number, a list of numbers, or a table "
                          "{start, stop, num, spacing}")
    for v in values:
        if not math.isfinite(v):
            raise ConfigError(dotted, value, "every value must be finite (no nan or inf)")
    check, rule = _AXIS_RULES[key]
    bad = [v for v in values if not check(v)]
    if bad and given_as == "number":  # one value: "must be > 0", not "every value must be"
        raise ConfigError(dotted, value, rule.replace("every value must", "must", 1))
    if bad:
        raise ConfigError(dotted, value, f"{rule}; {toml_value(bad[0])} is not")
    seen = set()
    for v in values:
        if v in seen:
            raise ConfigError(dotted, value, f"duplicate value {toml_value(v)}: every value must be distinct")
        seen.add(v)
    return Axis(key, tuple(values), given_as)


def _range(dotted, table):
    """Values of a {start, stop, num, spacing} table (both ends included)."""
    _check_keys(dotted, table, _RANGE_KEYS, what=f"the range table {dotted}")
    for key in ("start", "stop", "num"):
        if key not in table:
            raise ConfigError(f"{dotted}.{key}", NO_VALUE,
                              "missing: a range needs start, stop and num (spacing is optional)")
    start = _number(dotted, "start", table["start"])
    stop = _number(dotted, "stop", table["stop"])
    num = _integer(dotted, "num", table["num"], 1)
    spacing = _choice(dotted, "spacing", table.get("spacing", "linear"), SPACINGS)
    if num > 1 and start == stop:
        raise ConfigError(f"{dotted}.stop", stop,
                          f"equals start with num = {num}: the values would repeat; "
                          "use num = 1 or a different stop")
    if spacing == "log":
        if start == 0 or stop == 0 or (start > 0) != (stop > 0):
            raise ConfigError(f"{dotted}.spacing", "log",
                              f"needs start and stop of the same sign and nonzero "
                              f"(got start = {toml_value(start)}, stop = {toml_value(stop)}); "
                              'use spacing = "linear"')
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    return [float(v) for v in values], f"{spacing} range"


# ---------------------------------------------------------------------------------------
# The parser
# ---------------------------------------------------------------------------------------
def parse_config(text, *, source="config.toml", stem=None, output_path=None):
    """Parse and validate the TOML ``text`` of a sweep.

    Parameters
    ----------
    text : str -- the TOML document
    source : str -- its file name, prefixed to every error message
    stem : str -- names the default output ``outputs/<stem>.nc``; default from ``source``
    output_path : str or Path, optional -- overrides ``[output] path`` (the CLI's ``-o``)

    Returns
    -------
    Config

    Raises
    ------
    ConfigError -- one line naming the key, the value and what is allowed.
    """
    try:
        return _parse(text, source=source, stem=stem, output_path=output_path)
    except ConfigError as error:
        raise error.with_source(source) from None


def load_config(path, *, output_path=None):
    """Read and validate the config file at ``path`` (see :func:`parse_config`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigFileError("CONFIG", str(path), "no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigFileError("CONFIG", str(path), f"cannot be read: {error}") from None
    return parse_config(text, source=str(path), stem=path.stem, output_path=output_path)


def _parse(text, *, source, stem, output_path):
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError("TOML", NO_VALUE, f"not valid TOML: {error}") from None
    _check_keys("", doc, _SCHEMA[""])
    title = doc.get("title", "")
    if not isinstance(title, str):
        raise ConfigError("title", title, "must be a string")

    sweep = _table(doc, "sweep")
    if sweep is None:
        raise ConfigError("sweep", NO_VALUE,
                          "missing: a [sweep] table with theta or y_m is required")
    tables = {name: _table(doc, name) for name in _TABLES if name != "sweep"}

    # -- axes ------------------------------------------------------------------------
    if ("theta" in sweep) == ("y_m" in sweep):
        raise ConfigError("sweep.theta", sweep.get("theta", NO_VALUE),
                          "give exactly one of sweep.theta (degrees) and sweep.y_m")
    first_key = "theta" if "theta" in sweep else "y_m"
    first = _axis(first_key, sweep[first_key])

    material = _material(tables["material"])
    closure = _closure(tables["closure"])
    velocity = _velocity(tables["velocity"])
    phi_bvp = _phi_bvp(tables["phi_bvp"], material)
    compute = _compute(tables["compute"])
    grid = tables["grid"] or {}
    n_y = _integer("grid", "n_y", grid.get("n_y", 201), 3)
    if n_y > MAX_N_Y:
        raise ConfigError("grid.n_y", n_y, f"must be at most {MAX_N_Y} (a uniform grid that "
                          "fine resolves nothing more of the profiles)")

    if first_key == "y_m":
        if phi_bvp is not None:
            raise ConfigError("phi_bvp", NO_VALUE,
                              "needs sweep.theta: the numerical phi is solved per inclination "
                              "(a y_m axis has no phi_max, phi_bar)")
        if tables["closure"] is not None:
            raise ConfigError("closure", tables["closure"],
                              "has no effect with sweep.y_m: remove it or sweep theta instead")
        if material is not None and material.gives_eta:
            raise ConfigError("material", tables["material"],
                              "eta from (10b) needs sweep.theta; with sweep.y_m give sweep.eta")

    output_table = tables["output"] or {}
    # A [sweep] without ratio (and eta) is a volume-fraction sweep: by default it writes
    # the per-theta variables only.
    phi_only = "ratio" not in sweep and "eta" not in sweep and first_key == "theta"
    variables = _variables(output_table, first_key, phi_bvp, material, phi_only)
    wants_points = any(v in POINT_VARIABLES for v in variables)

    eta = ratio = None
    if wants_points:
        if "ratio" not in sweep:
            raise ConfigError("sweep.ratio", NO_VALUE,
                              "missing: the ratios gamma_b / gamma_s' to sweep (or ask only for "
                              "phi variables in output.variables)")
        ratio = _axis("ratio", sweep["ratio"])
        if "eta" in sweep:
            if material is not None and material.gives_eta:
                raise ConfigError("sweep.eta", sweep["eta"],
                                  "given together with material.mu_s, l, alpha, which set eta by "
                                  "(10b); remove one of them")
            eta = _axis("eta", sweep["eta"])
        elif material is None or not material.gives_eta:
            missing = "material" if material is None else next(
                f"material.{k}" for k in ("mu_s", "l", "alpha") if getattr(material, k) is None)
            raise ConfigError("sweep.eta", NO_VALUE,
                              f"missing: give sweep.eta, or [material] mu_s, l and alpha for eta "
                              f"by (10b) ({missing} is absent)")
    else:
        for key in ("eta", "ratio"):
            if key in sweep:
                _axis(key, sweep[key])  # still validated: a typo there is still a typo

    if material is not None and material.gives_depth and phi_bvp is None and material.alpha is None:
        raise ConfigError("material.alpha_pa", material.alpha_pa,
                          "the depth H needs alpha*: give material.alpha or a [phi_bvp] table")


    output = _output(output_table, stem or Path(source).stem, output_path, variables)
    return Config(first=first, eta=eta, ratio=ratio, n_y=n_y, output=output, title=title,
                  closure=closure, material=material, velocity=velocity, phi_bvp=phi_bvp,
                  compute=compute, text=text, source=source)


def _closure(table):
    if table is None:
        return Closure()
    return Closure(**{k: _number("closure", k, v) for k, v in table.items()})


def _material(table):
    if table is None:
        return None
    values = {k: _number("material", k, v, positive=True) for k, v in table.items()}
    material = Material(**values)
    if (material.alpha_pa is None) != (material.rho_s is None):
        missing = "rho_s" if material.rho_s is None else "alpha_pa"
        given = "alpha_pa" if missing == "rho_s" else "rho_s"
        raise ConfigError(f"material.{missing}", NO_VALUE,
                          f"missing: the depth H needs both alpha_pa and rho_s (material.{given} "
                          "is given)")
    return material


def _velocity(table):
    if table is None:
        return Velocity()
    if "gamma_s_prime" in table and "gamma_b" in table:
        raise ConfigError("velocity.gamma_b", table["gamma_b"],
                          "give only one of velocity.gamma_s_prime and velocity.gamma_b "
                          "(the ratio fixes the other)")
    if "gamma_b" in table:
        return Velocity(gamma_s_prime=None,
                        gamma_b=_number("velocity", "gamma_b", table["gamma_b"], positive=True))
    if "gamma_s_prime" in table:
        return Velocity(gamma_s_prime=_number("velocity", "gamma_s_prime", table["gamma_s_prime"],
                                              negative=True))
    return Velocity()


def _phi_bvp(table, material):
    if table is None:
        return None
    mode = _choice("phi_bvp", "mode", table.get("mode", "regular"), BVP_MODES)
    method = _choice("phi_bvp", "method", table.get("method", "logit"), BVP_METHODS)
    if "l" in table:
        l_star = _number("phi_bvp", "l", table["l"], positive=True)
    elif material is not None and material.l is not None:
        l_star = material.l  # one l* for (10b) and the numerical phi
    else:
        l_star = PhiBvp.l
    tol = _number("phi_bvp", "tol", table.get("tol", PhiBvp.tol), positive=True)
    if not tol < 1:
        raise ConfigError("phi_bvp.tol", tol, "must be in (0, 1), e.g. 1e-6")
    alpha = None
    if mode == "fixed_alpha":
        if "alpha" not in table:
            raise ConfigError("phi_bvp.alpha", NO_VALUE,
                              'missing: mode = "fixed_alpha" needs alpha (alpha* > 0, e.g. 1e-9)')
        alpha = _number("phi_bvp", "alpha", table["alpha"], positive=True)
    elif "alpha" in table:
        raise ConfigError("phi_bvp.alpha", table["alpha"],
                          'only with mode = "fixed_alpha": in regular mode alpha* is solved for')
    return PhiBvp(mode=mode, l=l_star, alpha=alpha, tol=tol, method=method)


_MEMORY = re.compile(r"^\s*\d+(\.\d+)?\s*([KMGT]i?B|[KMGT])\s*$", re.IGNORECASE)
_WALLTIME = re.compile(r"^(\d+-)?\d{1,3}(:\d{2}){0,2}$")
_ADDRESS = re.compile(r"^([a-z0-9+]+://)?[\w.\-\[\]:]+:\d+$", re.IGNORECASE)
_JOBQUEUE_KEYS = ("cores", "memory", "walltime", "queue", "account")


def _compute(table):
    if table is None:
        return Compute()
    scheduler = _choice("compute", "scheduler", table.get("scheduler", DEFAULT_SCHEDULER),
                        SCHEDULERS)
    values = {"scheduler": scheduler, "scheduler_given": "scheduler" in table}
    if "address" in table:
        if scheduler != "distributed":
            raise ConfigError("compute.address", table["address"],
                              'only with scheduler = "distributed"')
        address = _string("compute", "address", table["address"])
        if not _ADDRESS.match(address):
            raise ConfigError("compute.address", address,
                              'must be a scheduler address like "tcp://10.0.0.5:8786"')
        values["address"] = address
    elif scheduler == "distributed":
        raise ConfigError("compute.address", NO_VALUE,
                          'missing: scheduler = "distributed" needs the address of a running '
                          'dask scheduler, e.g. "tcp://10.0.0.5:8786"')
    for key in ("workers", "chunk_size", "jobs", "cores"):
        if key in table:
            values[key] = _integer("compute", key, table[key], 1)
    if "workers" in values and scheduler == "synchronous":
        raise ConfigError("compute.workers", values["workers"],
                          'has no effect with scheduler = "synchronous" (one process, one thread)')
    batch = scheduler in ("slurm", "pbs")
    for key in _JOBQUEUE_KEYS + ("jobs",):
        if key in table and not batch:
            raise ConfigError(f"compute.{key}", table[key],
                              'only with scheduler = "slurm" or "pbs" (a batch-job option)')
    for key in ("queue", "account"):
        if key in table:
            values[key] = _string("compute", key, table[key])
    if "memory" in table:
        memory = table["memory"]
        if not isinstance(memory, str) or not _MEMORY.match(memory):
            raise ConfigError("compute.memory", memory, 'must be a size like "4GB" or "16GiB"')
        values["memory"] = memory.strip()
    if "walltime" in table:
        walltime = table["walltime"]
        if not isinstance(walltime, str) or not _WALLTIME.match(walltime):
            raise ConfigError("compute.walltime", walltime, 'must be a duration like "01:30:00"')
        values["walltime"] = walltime
    return Compute(**values)


def _variables(table, first_key, phi_bvp, material, phi_only=False):
    """The variables to write: those asked for, or all that the config makes available."""
    available = list(POINT_VARIABLES)
    if first_key == "theta":
        available = list(CLOSURE_VARIABLES) + available
        if material is not None and material.gives_eta:
            available.append("eta")
        if phi_bvp is not None:
            available[len(CLOSURE_VARIABLES):len(CLOSURE_VARIABLES)] = list(BVP_VARIABLES)
        if material is not None and material.gives_depth:
            available.append("depth")
    requested = table.get("variables")
    if requested is None:
        if phi_only:
            return tuple(v for v in available if v not in POINT_VARIABLES)
        return tuple(available)
    if not isinstance(requested, list) or not requested or not all(
            isinstance(v, str) for v in requested):
        raise ConfigError("output.variables", requested,
                          f"must be a non-empty list of names from: {', '.join(available)}")
    every = CLOSURE_VARIABLES + BVP_VARIABLES + POINT_VARIABLES + ("eta", "depth")
    for name in requested:
        if name in available:
            continue
        if name in every:
            why = "needs sweep.theta"
            if name in BVP_VARIABLES and phi_bvp is None:
                why = "needs a [phi_bvp] table"
            elif name == "depth":
                why = "needs material.alpha_pa and material.rho_s with sweep.theta"
            elif name == "eta":
                why = "is a variable only when eta comes from [material]; otherwise it is an axis"
            raise ConfigError("output.variables", requested,
                              f'"{name}" {why}; available: '
                              f"{', '.join(available)}")
        hint = _suggest(name, available)
        raise ConfigError("output.variables", requested,
                          f'unknown variable "{name}"; {hint}available: ' + ", ".join(available))
    if len(set(requested)) != len(requested):
        raise ConfigError("output.variables", requested, "lists a variable twice")
    # A value is useless without its flag: add the status variable of each group asked for.
    chosen = set(requested)
    if chosen & set(CLOSURE_VARIABLES):
        chosen.add("closure_status")
    if chosen & set(BVP_VARIABLES):
        chosen.add("bvp_status")
    if chosen & set(POINT_VARIABLES):
        chosen.add("status")
    return tuple(v for v in available if v in chosen)


def _output(table, stem, output_path, variables):
    if output_path is not None:
        path, path_from = Path(output_path), "--output"
    elif "path" in table:
        path, path_from = Path(_string("output", "path", table["path"])), "output.path"
    else:
        path, path_from = Path("outputs") / f"{stem}.nc", "default"
    formats = table.get("formats", ["netcdf"])
    if isinstance(formats, str):
        formats = [formats]
    if not isinstance(formats, list) or not formats:
        raise ConfigError("output.formats", formats,
                          f"must be a non-empty list from: {', '.join(FORMATS)}")
    for name in formats:
        _choice("output", "formats", name, FORMATS)
    if len(set(formats)) != len(formats):
        raise ConfigError("output.formats", formats, "lists a format twice")
    return Output(path=path, formats=tuple(formats), variables=variables, path_from=path_from)


def with_overrides(config, *, output_path=None, formats=None, scheduler=None, workers=None,
                   address=None):
    """The config with command-line overrides applied and checked like the TOML keys."""
    from dataclasses import replace

    output = config.output
    if output_path is not None:
        output = replace(output, path=Path(output_path), path_from="--output")
    if formats is not None:
        output = replace(output, formats=tuple(formats))
    if "netcdf" in output.formats and "hdf5" in output.formats and \
            output.netcdf_path.suffix.lower() == ".h5":
        raise ConfigError("output.path", str(output.path),
                          "ends in .h5, which is where the hdf5 copy goes; use a .nc name")
    compute = config.compute
    if scheduler is not None or workers is not None or address is not None:
        table = {k: v for k, v in vars(compute).items()
                 if v is not None and k != "scheduler_given"}
        if not compute.scheduler_given:
            table.pop("scheduler")
        table = {k: v for k, v in table.items()
                 if k not in ("jobs",) or compute.scheduler in ("slurm", "pbs")}
        if scheduler is not None:
            table["scheduler"] = scheduler
            if scheduler not in ("slurm", "pbs"):
                for key in _JOBQUEUE_KEYS + ("jobs",):
                    table.pop(key, None)
            if scheduler != "distributed":
                table.pop("address", None)
            if scheduler == "synchronous":
                table.pop("workers", None)
        if workers is not None:
            table["workers"] = workers
        if address is not None:
            table["address"] = address
        try:
            compute = _compute(table)
        except ConfigError as error:
            raise error.with_source(config.source) from None
    return replace(config, output=output, compute=compute)
