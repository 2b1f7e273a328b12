"""The variables a sweep can write: which a config makes available, and ``output.variables``.

:func:`variable_groups` (the solve kinds' own rules) says when a group of outputs is
available (and why not); everything else (the default list, the refusals, the status flag that
comes with a group) derives from it.  The names come from the glossary, the rules from the solve kinds.
"""

from granflow_cli import glossary

from .schema import ConfigError, suggest

#: Variables a sweep can write, by the part of the config that makes them available.
CLOSURE_VARIABLES = ("phi_max", "phi_bar", "y_m", "closure_status", "phi")
#: The per-(theta, l*) results of the numerical phi, from the glossary (the one list of them).
BVP_VARIABLES = glossary.NUMERICAL_PHI_NAMES
POINT_VARIABLES = tuple(e.name for e in glossary.POINTS)
VELOCITY_VARIABLES = ("u", "u_normalized")
#: The full model (4b) on the asymptotic phi, per (theta|y_m, eta), and on the numerical
#: phi, per (theta, l*).
FULL_VELOCITY_VARIABLES = glossary.FULL_VELOCITY_NAMES
FULL_VELOCITY_BVP_VARIABLES = glossary.FULL_VELOCITY_BVP_NAMES
#: Names of files written before the phi-solve diagnostics took the phi_bvp_ prefix.
RENAMED = glossary.RENAMED
#: Variables on an eta dim: asking for one needs an eta (an axis, [material], or "bvp").
ETA_VARIABLES = POINT_VARIABLES + FULL_VELOCITY_VARIABLES


#: Written whenever their group is: a value without its flag cannot be interpreted.
ALWAYS_WITH_GROUP = {row.name for row in glossary.GLOSSARY if row.is_flag}


def _flags(names):
    """The flag variables among ``names`` (the glossary marks them)."""
    return [n for n in names if glossary.entry(n).is_flag]


def variable_groups(config):
    """``[(names, why_not), ...]`` in output order: ``why_not`` is None when ``config`` (a
    :class:`~granflow_cli.sweep.config.Config`, possibly a draft without its variables)
    makes the group available, else why not, in words.  Each solve kind states its own
    (:meth:`granflow_cli.sweep.kinds.base.Kind.groups`); imported here when a config is
    parsed, so that ``--help`` does not load the physics."""
    from granflow_cli.sweep.kinds import variable_groups as groups_of_the_kinds

    return groups_of_the_kinds(config)


def available_variables(config):
    """Every variable ``config`` makes available, in output order."""
    return tuple(n for names, why in variable_groups(config) if why is None for n in names)


def resolve_variables(config, requested, points_by_default=True):
    """``output.variables``: those ``requested`` (with the status flag of each group), or
    all available but those written on request only (u_normalized), and without the
    per-ratio points unless ``points_by_default``."""
    from granflow_cli.sweep.kinds import on_request

    available = available_variables(config)
    if requested is None:
        skip = on_request() | (set() if points_by_default else set(POINT_VARIABLES))
        return tuple(v for v in available if v not in skip)
    if not isinstance(requested, list) or not requested or not all(
            isinstance(v, str) for v in requested):
        raise ConfigError("output.variables", requested,
                          f"must be a non-empty list of names from: {', '.join(available)}")
    groups = variable_groups(config)
    for name in requested:
        if name in available:
            continue
        why = next((why for names, why in groups if name in names), None)
        if why is not None:
            raise ConfigError("output.variables", requested,
                              f'"{name}" {why}; available: {", ".join(available)}')
        if name in RENAMED:
            raise ConfigError("output.variables", requested,
                              f'"{name}" was renamed; did you mean "{RENAMED[name]}"? '
                              f'available: {", ".join(available)}')
        raise ConfigError("output.variables", requested,
                          f'unknown variable "{name}"; {suggest(name, available)}available: '
                          + ", ".join(available))
    if len(set(requested)) != len(requested):
        raise ConfigError("output.variables", requested, "lists a variable twice")
    # A value is useless without its flag: add the status variable of each group asked for.
    chosen = set(requested)
    for names, _ in groups:
        if chosen & set(names) and (status := _flags(names)):
            chosen.update(status)
    return tuple(v for v in available if v in chosen)
