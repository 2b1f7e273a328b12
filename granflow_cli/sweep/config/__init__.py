"""Sweep configuration: TOML text -> typed, frozen dataclasses, validated before any solve.

The TOML layout (the names are the interface users script against)::

    title = "..."                      # optional
    [sweep]   theta | y_m (exactly one), eta (or [material], or "bvp"), ratio, l
              a value is a number, a list, or {start, stop, num, spacing = "linear"|"log"}
    [grid]    n_y, spacing = "uniform"|"surface"; or the nodes y = [...]
    [closure] phi_max_slope, phi_max_intercept, phi_bar_slope, phi_bar_intercept
    [material] mu_s, l, alpha (dimensionless, (10b)); alpha_pa, rho_s, g (for the depth H)
    [velocity] gamma_s_prime | gamma_b, model = "asymptotic"|"full"|"both"
    [phi_bvp] mode, l, alpha, tol, method
    [accuracy] rtol (the relative accuracy wanted; instead of phi_bvp.tol)
    [compute] scheduler, address, workers, chunk_size, cores, memory, walltime, queue,
              account, jobs
    [output]  path, formats, variables

Each key is stated once, in :mod:`.tables` (default, check, doc); the rules between keys
are named functions in :mod:`.rules`; :mod:`.variables` says which outputs a config makes
available.  The command-line options (``--output``, ``--format``, ``--scheduler``,
``--workers``, ``--address`` and ``--set KEY=VALUE``) are merged into the TOML table
before the one validation.  Every rejection is a :class:`ConfigError` naming the key, the
value and what is allowed, on one line; unknown keys get a "did you mean".
"""

import shlex
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from granflow_cli.io.errors import NO_VALUE, dump_toml

from .axes import SPACINGS, Axis, axis
from .overrides import apply_sets, merge_options
from .rules import RULES, SCENE_RULES
from .schema import ConfigError, ConfigFileError, OptionError, build, check_keys, suggest
from .tables import (BATCH_SCHEDULERS, BVP_METHODS, BVP_MODES, BVP_SOLVERS,
                     DEFAULT_SCHEDULER, FORMATS,
                     GRID_SPACINGS, MAX_N_Y, SCHEDULERS, SWEEP_KEYS, TABLES,
                     TOP_LEVEL_KEYS, VELOCITY_MODELS, Accuracy, Closure, Compute, Grid, Material,
                     Output, PhiBvp, Velocity)
from .variables import (ALWAYS_WITH_GROUP, BVP_VARIABLES, CLOSURE_VARIABLES, ETA_VARIABLES,
                        FULL_VELOCITY_BVP_VARIABLES, FULL_VELOCITY_VARIABLES, POINT_VARIABLES,
                        RENAMED, VELOCITY_VARIABLES, available_variables, resolve_variables,
                        variable_groups)


@dataclass(frozen=True)
class Config:
    """A validated sweep configuration."""

    first: Axis                     #: theta or y_m
    eta: Axis | None                #: the eta axis; None: from [material], "bvp" or unused
    ratio: Axis | None              #: None when no point variable is requested
    output: Output
    grid: Grid = field(default_factory=Grid)
    l: Axis | None = None           #: sweep.l: l* as an axis of the numerical phi  # noqa: E741
    title: str = ""
    closure: Closure = field(default_factory=Closure)
    material: Material | None = None
    velocity: Velocity = field(default_factory=Velocity)
    phi_bvp: PhiBvp | None = None
    #: [accuracy]; always a table, its rtol None when the config has none
    accuracy: Accuracy = field(default_factory=Accuracy)
    compute: Compute = field(default_factory=Compute)
    #: where eta comes from: "axis", "material" ((10b) with [material]), "bvp" ((10b) with
    #: the solved alpha*), or None (no variable on eta is written)
    eta_from: str | None = None
    text: str = ""                  #: the TOML text, copied to the file
    source: str = "config.toml"     #: where the text came from (messages, history)
    #: the arguments of :func:`parse_config` that made it (for :func:`with_overrides`)
    origin: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_y(self):
        return self.grid.n_y

    @property
    def has_theta(self):
        return self.first.name == "theta"

    @property
    def eta_from_material(self):
        return self.eta_from == "material"

    @property
    def eta_bvp(self):
        """``sweep.eta = "bvp"``: eta by (10b) with the alpha* of each (theta, l*) solve."""
        return self.eta_from == "bvp"

    @property
    def has_l_axis(self):
        return self.l is not None

    @property
    def l_values(self):
        """The l* the numerical phi is solved at: sweep.l, or (phi_bvp.l,); () without it."""
        if self.l is not None:
            return self.l.values
        return (self.phi_bvp.l,) if self.phi_bvp is not None else ()

    @property
    def variants(self):
        """The scalar keys given as axes (PARAMETER_AXES): ``((table, key, Axis), ...)``."""
        out = []
        for table, name in PARAMETER_AXES:
            value = getattr(getattr(self, table), name, None) if getattr(self, table) else None
            if isinstance(value, Axis):
                out.append((table, name, value))
        return tuple(out)

    def at(self, values):
        """This config with each variant key at one of its values: ``values`` maps
        ``(table, key)`` to a number (a config of scalars, as the solve kinds read)."""
        from dataclasses import replace as _replace

        config = self
        for (table, name), value in values.items():
            config = _replace(config, **{table: _replace(getattr(config, table),
                                                         **{name: float(value)})})
        return config

    def wants(self, name):
        return name in self.output.variables


#: Scalar keys that may be given as an axis (a list or a range table): (table, key).  The
#: outputs whose numbers depend on one get its dimension (``mu_s``, ``alpha``, ``tol``).
PARAMETER_AXES = (("material", "mu_s"), ("material", "alpha"), ("phi_bvp", "alpha"),
                  ("phi_bvp", "tol"))


# ---------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------
def parse_config(text, *, source="config.toml", stem=None, output_path=None, formats=None,
                 scheduler=None, workers=None, address=None, sets=()):
    """Parse and validate the TOML ``text`` of a sweep.

    Parameters
    ----------
    text : str -- the TOML document
    source : str -- its file name, prefixed to every error message
    stem : str -- names the default output ``outputs/<stem>.nc``; default from ``source``
    output_path, formats, scheduler, workers, address -- the command-line options that
        override ``[output] path``, ``formats`` and ``[compute] scheduler, workers, address``
    sets : sequence of "KEY=VALUE" -- ``--set`` overrides: the VALUE is a TOML value (else a
        bare string) put at the dotted KEY; the config text records them

    Returns
    -------
    Config

    Raises
    ------
    ConfigError -- one line naming the key, the value and what is allowed.
    """
    origin = dict(text=text, source=source, stem=stem, output_path=output_path,
                  formats=formats, scheduler=scheduler, workers=workers, address=address,
                  sets=tuple(sets))
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError("TOML", NO_VALUE, f"not valid TOML: {error}",
                          source=source) from None
    doc, set_keys = apply_sets(doc, origin["sets"])
    if set_keys:  # the config attribute reproduces the run: the merged table, and how
        words = " ".join(f"--set {shlex.quote(s)}" for s in origin["sets"])
        text = f"# {source} with {words}".replace("\n", " ") + "\n" + dump_toml(doc)
    doc, path_from = merge_options(doc, output_path, formats, scheduler, workers, address)
    try:
        return _validate(doc, text=text, source=source, path_from=path_from, origin=origin,
                         stem=stem or Path(source).stem)
    except ConfigError as error:
        key = next((k for k in set_keys if error.key == k or error.key.startswith(k + ".")),
                   None)
        if key is not None:  # a value given by --set: say so, not the file's name
            raise type(error)(f"--set {error.key}", error.value, error.allowed) from None
        raise error.with_source(source) from None


def load_config(path, **options):
    """Read and validate the config file at ``path`` (see :func:`parse_config` for the
    ``options``)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigFileError("CONFIG", str(path), "no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigFileError("CONFIG", str(path), f"cannot be read: {error}") from None
    return parse_config(text, source=str(path), stem=path.stem, **options)


def with_overrides(config, **options):
    """``config`` parsed again with more command-line options (those of
    :func:`parse_config`; None keeps the earlier value, ``sets`` are added)."""
    origin = dict(config.origin)
    sets = origin.pop("sets", ()) + tuple(options.pop("sets", ()))
    origin.update({k: v for k, v in options.items() if v is not None})
    return parse_config(**origin, sets=sets)


def phi_tolerance(config):
    """The tolerance of the numerical phi solves of ``config``: ``[accuracy] rtol`` when
    given (then ``[phi_bvp] tol`` is refused, rule ``one_phi_tolerance``), else
    ``phi_bvp.tol`` (a number or an :class:`Axis`); None without ``[phi_bvp]``."""
    if config.phi_bvp is None:
        return None
    return config.accuracy.rtol if config.accuracy.rtol is not None else config.phi_bvp.tol


def recorded_text(config):
    """The config text a result file records (its ``config`` attribute): ``config.text``,
    with the output this run wrote as ``[output] path`` (and ``formats``) when the text
    does not name it (``--output``, ``--format``, or the default path), so that the text
    run again writes where this run did."""
    origin = config.origin or {}
    if config.output.path_from == "output.path" and origin.get("formats") is None:
        return config.text
    doc = tomllib.loads(config.text)
    output = doc.setdefault("output", {})
    output["path"] = str(config.output.path)
    output["formats"] = list(config.output.formats)
    first = config.text.split("\n", 1)[0]
    given = f"# {config.source} with "
    args = [first[len(given):]] if first.startswith(given) else []  # --set, recorded so
    if config.output.path_from == "--output":
        args.append(f"--output {shlex.quote(str(config.output.path))}")
    if origin.get("formats") is not None:
        args += [f"--format {f}" for f in config.output.formats]
    head = f"# {config.source}" + (f" with {' '.join(args)}" if args else "")
    if config.output.path_from == "default":
        head += f", to its default output {config.output.path}"
    return head.replace("\n", " ") + "\n" + dump_toml(doc)


# ---------------------------------------------------------------------------------------
# The one validation
# ---------------------------------------------------------------------------------------
def _validate(doc, *, text, source, path_from, origin, stem):
    check_keys("", doc, TOP_LEVEL_KEYS)
    title = doc.get("title", "")
    if not isinstance(title, str):
        raise ConfigError("title", title, "must be a string")
    raw = {}
    for name in TABLES:
        value = doc.get(name)
        if value is None:
            continue
        if not isinstance(value, dict):
            raise ConfigError(name, value, f"must be a table [{name}], not a single value")
        raw[name] = value
    if "sweep" not in raw:
        raise ConfigError("sweep", NO_VALUE, "missing: a [sweep] table with theta or y_m is required")
    sweep = raw["sweep"]
    check_keys("sweep", sweep, SWEEP_KEYS)
    if ("theta" in sweep) == ("y_m" in sweep):
        raise ConfigError("sweep.theta", sweep.get("theta", NO_VALUE),
                          "give exactly one of sweep.theta (degrees) and sweep.y_m")
    first = axis("theta" if "theta" in sweep else "y_m", sweep.get("theta", sweep.get("y_m")))

    material = build(Material, raw["material"], "material") if "material" in raw else None
    velocity_table = raw.get("velocity", {})
    velocity = build(Velocity, velocity_table, "velocity",
                     defaults={"gamma_s_prime": None} if "gamma_b" in velocity_table else None)
    phi_bvp = None
    if "phi_bvp" in raw:
        l_star = None if "l" in sweep else (
            material.l if material is not None and material.l is not None else PhiBvp.l)
        phi_bvp = build(PhiBvp, raw["phi_bvp"], "phi_bvp", defaults={"l": l_star})
    compute = build(Compute, raw.get("compute", {}), "compute",
                    extra={"scheduler_given": "scheduler" in raw.get("compute", {})})
    grid = build(Grid, raw.get("grid", {}), "grid")
    if grid.y is not None:
        grid = replace(grid, n_y=len(grid.y), spacing="explicit")
    eta, eta_from = _eta(sweep, material)
    ratio = axis("ratio", sweep["ratio"]) if "ratio" in sweep else None
    l_axis = axis("l", sweep["l"]) if "l" in sweep else None
    output_table = raw.get("output", {})
    output = build(Output, output_table, "output", defaults={
        "path": Path("outputs") / f"{stem}.nc", "variables": ()}, extra={"path_from": path_from})

    config = Config(first=first, eta=eta, ratio=ratio, output=output, grid=grid, l=l_axis,
                    title=title, closure=build(Closure, raw.get("closure", {}), "closure"),
                    material=material, velocity=velocity, phi_bvp=phi_bvp,
                    accuracy=build(Accuracy, raw.get("accuracy", {}), "accuracy"),
                    compute=compute,
                    eta_from=eta_from, text=text, source=source, origin=origin)
    for rule in RULES:
        rule(config, raw)
    # Points (C, u of (12) per ratio) are written by default unless there is no ratio and
    # the sweep is over theta alone (the volume fraction), or the model is the full one.
    points_by_default = ratio is not None or not (
        velocity.model == "full" or ("eta" not in sweep and first.name == "theta"))
    variables = resolve_variables(config, output_table.get("variables"), points_by_default)
    config = replace(config, output=replace(output, variables=variables))
    for rule in SCENE_RULES:
        rule(config, raw)
    wants_eta = any(config.wants(v) for v in ETA_VARIABLES)
    return replace(config,
                   ratio=ratio if any(config.wants(v) for v in POINT_VARIABLES) else None,
                   eta=eta if wants_eta else None,
                   eta_from=eta_from if wants_eta or eta_from == "bvp" else None)


def _eta(sweep, material):
    """The eta axis (or None) and where eta comes from (see :attr:`Config.eta_from`)."""
    value = sweep.get("eta")
    if isinstance(value, str):
        if value != "bvp":
            raise ConfigError("sweep.eta", value,
                              f'{suggest(value, ["bvp"])}must be a number, a list of numbers, a '
                              'table {start, stop, num, spacing}, or "bvp"')
        return None, "bvp"
    if value is not None:
        return axis("eta", value), "axis"
    return None, ("material" if material is not None and material.gives_eta else None)


__all__ = [
    "ALWAYS_WITH_GROUP", "Accuracy", "Axis", "BATCH_SCHEDULERS", "BVP_METHODS", "BVP_MODES", "BVP_SOLVERS",
    "BVP_VARIABLES", "CLOSURE_VARIABLES", "Closure", "Compute", "Config", "ConfigError",
    "ConfigFileError", "DEFAULT_SCHEDULER", "OptionError", "ETA_VARIABLES", "FORMATS",
    "FULL_VELOCITY_BVP_VARIABLES", "FULL_VELOCITY_VARIABLES", "GRID_SPACINGS", "Grid",
    "MAX_N_Y", "Material", "Output", "POINT_VARIABLES", "PhiBvp", "RENAMED", "SCHEDULERS",
    "SPACINGS", "VELOCITY_MODELS", "VELOCITY_VARIABLES", "Velocity", "apply_sets",
    "available_variables", "load_config", "phi_tolerance", "merge_options", "parse_config",
    "recorded_text", "resolve_variables", "variable_groups", "with_overrides",
]
