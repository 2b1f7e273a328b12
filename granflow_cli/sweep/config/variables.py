"""The variables a sweep can write: which a config makes available, and ``output.variables``.

:func:`variable_groups` (one rule per solve kind) says when a group of outputs is
available (and why not); everything else (the default list, the refusals, the status flag that
comes with a group) derives from it.  The names come from the glossary; each solve kind
(:mod:`granflow_cli.sweep.kinds`) declares its outputs with one of these rules.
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


#: Written only when ``output.variables`` names them: a reader derives them for free
#: (u_normalized is u / u(1)), and per point they double the bytes to write.
ON_REQUEST = ("u_normalized",)


# -- the availability rules, one per solve kind (the kinds' ``groups`` return these) -------
def closure_groups(config):
    """The closures' outputs: per theta, eta from [material], the depth H."""
    material = config.material
    theta = None if config.has_theta else "needs sweep.theta"
    eta = None if (config.has_theta and material is not None and material.gives_eta
                   and not config.eta_bvp) else \
        "is a variable only when eta comes from [material]; otherwise it is an axis"
    depth = None if config.has_theta and material is not None and material.gives_depth \
        else "needs material.alpha_pa and material.rho_s with sweep.theta"
    if depth is None and config.phi_bvp is not None:
        depth = "comes from the numerical phi's alpha*"  # the phi_bvp kind's output then
    return [(CLOSURE_VARIABLES, theta), (("eta",), eta), (("depth",), depth)]


def phi_bvp_groups(config):
    """The numerical phi's outputs, and the depth H from its alpha*."""
    bvp = "needs a [phi_bvp] table" if config.phi_bvp is None else \
        None if config.has_theta else "needs sweep.theta"
    material = config.material
    depth = bvp or (None if material is not None and material.gives_depth else
                    "needs material.alpha_pa and material.rho_s with sweep.theta")
    return [(BVP_VARIABLES, bvp), (("depth",), depth)]


def point_groups(config):
    """C and u of (12) per point: always available (an eta is checked by the scene rules)."""
    return [(POINT_VARIABLES, None)]


def full_velocity_groups(config):
    """The full model (4b) on phi (7), per scene entry."""
    why = ('needs velocity.model = "full" or "both"' if not config.velocity.full else
           None if config.eta_from else
           'needs an eta: sweep.eta, [material] mu_s, l and alpha, or sweep.eta = "bvp"')
    return [(FULL_VELOCITY_VARIABLES, why)]


def full_velocity_bvp_groups(config):
    """The full model (4b) on the numerical phi, per (theta, l*)."""
    material = config.material
    why = ("needs a [phi_bvp] table" if config.phi_bvp is None else
           "needs sweep.theta" if not config.has_theta else
           "needs material.mu_s" if material is None or material.mu_s is None else
           None if config.velocity.full or config.eta_bvp else
           'needs velocity.model = "full" or "both", or sweep.eta = "bvp"')
    return [(FULL_VELOCITY_BVP_VARIABLES, why)]


#: The rules in file order (the order of the solve kinds, granflow_cli.sweep.kinds.KINDS).
GROUP_RULES = (closure_groups, phi_bvp_groups, point_groups, full_velocity_groups,
               full_velocity_bvp_groups)


def variable_groups(config):
    """``[(names, why_not), ...]`` in output order: ``why_not`` is None when ``config`` (a
    :class:`~granflow_cli.sweep.config.Config`, possibly a draft without its variables)
    makes the group available, else why not, in words.  The solve kinds declare their
    outputs with these rules (:meth:`granflow_cli.sweep.kinds.base.Kind.groups`), so the
    config knows which variables exist without knowing the kinds."""
    return [group for rule in GROUP_RULES for group in rule(config)]


def available_variables(config):
    """Every variable ``config`` makes available, in output order."""
    return tuple(n for names, why in variable_groups(config) if why is None for n in names)


def resolve_variables(config, requested, points_by_default=True):
    """``output.variables``: those ``requested`` (with the status flag of each group), or
    all available but those written on request only (u_normalized), and without the
    per-ratio points unless ``points_by_default``."""
    available = available_variables(config)
    if requested is None:
        skip = set(ON_REQUEST) | (set() if points_by_default else set(POINT_VARIABLES))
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
