"""The layout of a result file from a plan: dims, coordinates, variables, filters. Pure.

Each kind's outputs have its index dims, then their trailing dims (``y``); per-point
variables get the storage chunks the plan aligned with the tasks; y_m (and eta from
[material]) are CF auxiliary coordinates; each variable gets its filters
(``[output] compression`` or the measured defaults).
"""

from granflow_cli.io.schema import (DEFAULT_COMPRESSION, DEFAULT_PROFILE_COMPRESSION,
                                    FileSchema, VariableSpec, flag_attrs)
from granflow_cli.model.status import Status

def build_schema(config, draft, enabled, layouts):
    """The :class:`FileSchema` of the result: only the variables asked for.

    Each kind's outputs have its index dims, then their trailing dims (``y``); per-point
    variables get the storage chunks the plan aligned with the tasks.
    """
    from granflow_cli import glossary

    dims, coords = {}, {}

    def add_dim(name):
        if name in dims:
            return
        dims[name] = draft.sizes[name]
        if name == draft.first.name:
            coords[name] = draft.first.values
        elif name == "y":
            coords[name] = draft.y
        elif name == "l":
            coords[name] = draft.l_values
        elif name in draft.extra_coords:
            coords[name] = draft.extra_coords[name]
        else:
            coords[name] = getattr(config, name).array()

    add_dim(draft.first.name)
    by_name = {}
    for k in enabled:
        index_dims = draft.spaces[k.key][0]
        for name in k.wanted(config):
            row = glossary.entry(name)
            if row.dtype == "str":  # a flag variable's messages attribute (results.py)
                continue
            trailing = k.trailing.get(name, ())
            var_dims = index_dims + tuple(trailing)
            chunks = None
            storage = layouts.get(k.key)
            if storage is not None:
                chunks = tuple(storage) + tuple(draft.sizes[d] for d in trailing)
            by_name[name] = VariableSpec(name, var_dims, row.dtype,
                                         flags_of(row) if row.is_flag else {}, chunks,
                                         _compression(config, k, name))
    variables = tuple(by_name[name] for name in config.output.variables if name in by_name)
    variables = _with_auxiliary_coordinates(variables)
    variables = _with_ancillary_bounds(variables)
    for spec in variables:
        for d in spec.dims:
            if d != "y":
                add_dim(d)
    if any("y" in spec.dims for spec in variables):  # no profile asked for: no y axis
        add_dim("y")
    attrs = {}
    for k in enabled:
        attrs.update(k.attrs(config))
    return FileSchema(dims=dims, coords=coords, variables=variables, attrs=attrs)


#: Variables over theta that are coordinates of everything over theta (CF ``coordinates``):
#: xarray then carries them with ``ds.C``, and ``--sel`` can name them.
AUXILIARY_COORDINATES = ("y_m", "eta")


def _with_auxiliary_coordinates(variables):
    """Each variable with the CF ``coordinates`` attribute naming the auxiliary coordinates
    (:data:`AUXILIARY_COORDINATES`) written with it whose dims it has."""
    from dataclasses import replace

    auxiliary = [spec for spec in variables if spec.name in AUXILIARY_COORDINATES]
    out = []
    for spec in variables:
        names = [a.name for a in auxiliary if a is not spec and set(a.dims) <= set(spec.dims)]
        if names and spec.name not in AUXILIARY_COORDINATES:
            spec = replace(spec, attrs={**spec.attrs, "coordinates": " ".join(names)})
        out.append(spec)
    return tuple(out)


def _with_ancillary_bounds(variables):
    """Each variable whose glossary row names an error bound
    (:func:`granflow_cli.glossary.bound_of`) with the CF ``ancillary_variables`` attribute
    naming it, when the bound is written too."""
    from dataclasses import replace

    from granflow_cli import glossary

    written = {spec.name for spec in variables}
    out = []
    for spec in variables:
        bound = glossary.bound_of(spec.name)
        if bound in written:
            spec = replace(spec, attrs={**spec.attrs, "ancillary_variables": bound})
        out.append(spec)
    return tuple(out)


def _compression(config, kind, name):
    """The filters of ``name``: ``[output] compression`` if it names them, else none for the
    profiles of a range kind (the points' u: most bytes, most time) and shuffle + zlib 1
    for the rest."""
    given = config.output.compression
    if name in given:
        return given[name]
    if "default" in given:
        return given["default"]
    if not kind.small and kind.trailing.get(name):
        return DEFAULT_PROFILE_COMPRESSION
    return DEFAULT_COMPRESSION


def flags_of(row):
    """The CF flag attributes of the flag variable of glossary ``row``: the meanings it
    can take (:attr:`~granflow_cli.glossary.Entry.meanings`), with their Status codes."""
    if not row.meanings:  # a new flag must say what it can hold (CONTRACTS.md)
        raise ValueError(f"the glossary row of the flag {row.name!r} declares no meanings")
    return flag_attrs([int(Status[m.upper()]) for m in row.meanings], row.meanings)
