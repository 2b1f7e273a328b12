"""Reading result files back: the Dataset, and the summary ``granflow info`` prints.

Only the file is consulted (its CF attributes, not granflow's tables), so a file written
by another version is described by what it says about itself.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from granflow_cli.glossary import NUMERIC_ATTRS, REGIME_FLAGS, RENAMED
from granflow_cli.wording import plural

from .errors import UserError
from .messages import coords_of, entry_lines, text_of

def _flag_variables(ds):
    """The CF flag variables of a file (any version's names), in file order."""
    return [name for name, var in ds.data_vars.items()
            if "flag_values" in var.attrs and "flag_meanings" in var.attrs]


@dataclass(frozen=True)
class Flags:
    """What a health check reads of a result: the counts of its CF flag variables
    (``{name: {meaning: count}}``, in file order), its theta axis (None without one) and
    its ``config`` attribute."""

    counts: dict
    theta: np.ndarray | None = None
    config: str = ""
    #: the numeric attributes of :data:`granflow_cli.glossary.NUMERIC_ATTRS` it has
    numbers: dict = field(default_factory=dict)

    @classmethod
    def of_dataset(cls, ds):
        theta = np.asarray(ds["theta"].values) if "theta" in ds.coords else None
        return cls({name: flag_counts(ds[name]) for name in _flag_variables(ds)}, theta,
                   str(ds.attrs.get("config", "")), _numbers(ds.attrs))


@dataclass
class _Variable:
    """A flag variable of a file open with netCDF4: its attributes and the variable (read
    slab by slab)."""

    attrs: dict
    data: object = field(repr=False)  #: sliced along its first dimension

    @property
    def shape(self):
        return tuple(self.data.shape)

    def __getitem__(self, index):
        return self.data[index]


#: Elements of a flag variable read at a time to count them.  Read whole, the status of
#: 3e6 points (int8, 3 MB in 6000 chunks) cost 45 MB of HDF5's per-chunk selections, the
#: peak of that sweep's memory (memray).
FLAG_BLOCK_ELEMENTS = 1 << 20


def read_flags(path):
    """:class:`Flags` of the result file at ``path``, read with netCDF4 alone: every
    ``granflow sweep`` ends with this, and importing xarray would cost it 0.3-0.5 s.
    The flag variables are small (int8), so they are read whole."""
    import netCDF4

    with netCDF4.Dataset(path, "r") as nc:
        nc.set_auto_mask(False)
        counts = {}
        for name, var in nc.variables.items():
            attrs = {key: var.getncattr(key) for key in var.ncattrs()}
            if "flag_values" in attrs and "flag_meanings" in attrs:
                if var.chunking() != "contiguous":  # read once, in order: no chunk cache
                    var.set_var_chunk_cache(size=0)
                counts[RENAMED.get(name, name)] = flag_counts(_Variable(attrs, var))
        theta = np.asarray(nc.variables["theta"][...]) if "theta" in nc.dimensions and \
            "theta" in nc.variables else None
        attrs = {key: nc.getncattr(key) for key in nc.ncattrs()}
    return Flags(counts, theta, str(attrs.get("config", "")), _numbers(attrs))


def _numbers(attrs):
    return {name: float(np.asarray(attrs[name]).ravel()[0]) for name in NUMERIC_ATTRS
            if name in attrs}


def normalized(ds, name="u"):
    """The profile ``name`` of a result normalised by its surface value, ``u / u(y = 1)``:
    the file's ``<name>_normalized`` when it holds one, else computed as the sweep does
    (NaN where u(1) is 0 or NaN).  A sweep writes ``u_normalized`` only when
    ``output.variables`` names it: per point it is as many bytes as u itself."""
    stored = f"{name}_normalized"
    if stored in ds.variables:
        return ds[stored]
    profile = ds[name]
    surface = profile.sel(y=1.0)  # every output grid ends at y = 1
    ratio = profile / surface.where(surface != 0)
    ratio.attrs = {"long_name": f"{profile.attrs.get('long_name', name)} normalized by its "
                                f"value at y = 1", "units": "1"}
    return ratio.rename(stored)


def global_attrs(path):
    """The global attributes of a result file, without reading its variables."""
    import netCDF4

    with netCDF4.Dataset(path) as ds:
        return {name: ds.getncattr(name) for name in ds.ncattrs()}


def open_result(path):
    """The result file at ``path`` as an :class:`xarray.Dataset` (lazy), by its own format,
    with today's names (``bvp_status`` of older files reads as ``phi_bvp_status``)."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise UserError("FILE", str(path), "no such file")
    engine = "h5netcdf" if path.suffix.lower() in (".h5", ".hdf5") else "netcdf4"
    try:
        ds = xr.open_dataset(path, engine=engine)
    except Exception as error:
        raise UserError("FILE", str(path), f"cannot be read as NetCDF/HDF5: "
                        f"{type(error).__name__}: {error}") from None
    # files written before the phi-solve diagnostics took the phi_bvp_ prefix
    old = {name: new for name, new in RENAMED.items() if name in ds.variables}
    return ds.rename(old) if old else ds


def flag_counts(variable):
    """``{meaning: count}`` of a CF flag variable, in flag_values order (zero counts kept)."""
    values = np.asarray(variable.attrs["flag_values"]).astype(np.int64)
    meanings = str(variable.attrs["flag_meanings"]).split()
    found, size = {}, 0
    for block in _blocks(variable):
        # in the file's own (int8) type: a copy as int64 was 24 MB at 3e6 points
        codes, numbers = np.unique(block, return_counts=True)
        for code, number in zip(codes.astype(np.int64).tolist(), numbers.tolist()):
            found[code] = found.get(code, 0) + number
        size += block.size
    counts = {meaning: int(found.get(int(value), 0)) for value, meaning in zip(values, meanings)}
    other = size - sum(counts.values())
    if other:
        counts["(not a flag value)"] = other
    return counts


def _blocks(variable):
    """The values of ``variable`` (anything sliced along its first dimension: an
    xarray.DataArray, a :class:`_Variable`) as flat arrays of at most about
    :data:`FLAG_BLOCK_ELEMENTS`, read one after the other."""
    shape = tuple(variable.shape)
    if not shape:
        yield np.asarray(variable[...]).ravel()
        return
    row = max(1, int(np.prod(shape[1:])))
    step = max(1, FLAG_BLOCK_ELEMENTS // row)
    for start in range(0, shape[0], step):
        yield np.asarray(variable[start:min(start + step, shape[0])]).ravel()


def summarize(path):
    """A dict describing the file: axes, variables, flag counts, run timings, errors."""
    with open_result(path) as ds:
        axes = []
        for name in ds.dims:
            entry = {"name": name, "size": int(ds.sizes[name])}
            if name in ds.coords:
                values = np.asarray(ds[name].values)
                entry.update(min=float(np.nanmin(values)), max=float(np.nanmax(values)),
                             units=ds[name].attrs.get("units", ""))
            axes.append(entry)
        variables = [{"name": name, "dims": tuple(var.dims), "dtype": str(var.dtype),
                      "units": var.attrs.get("units", ""),
                      "long_name": var.attrs.get("long_name", "")}
                     for name, var in ds.data_vars.items()]
        flags = Flags.of_dataset(ds).counts
        errors = [row[4] for row in task_errors(ds)]
        run = {k: v for k, v in ds.attrs.items() if k.startswith("run_")}
        return {"path": str(path), "title": ds.attrs.get("title", ""),
                "source": ds.attrs.get("source", ""), "history": ds.attrs.get("history", ""),
                "shard": ds.attrs.get("shard", ""), "axes": axes, "variables": variables,
                "flags": flags, "run": run, "errors": errors}


def format_summary(summary):
    """The text ``granflow info`` prints."""
    lines = [f"{summary['path']}: {summary['title']}", f"  source:  {summary['source']}",
             f"  history: {summary['history']}"]
    if summary["shard"]:
        lines.append(f"  shard:   {summary['shard']}")
    lines.append("axes:")
    for axis in summary["axes"]:
        if "min" in axis:
            units = "" if axis["units"] in ("", "1") else f" {axis['units']}"
            lines.append(f"  {axis['name']:<10} {axis['size']:>7}   {axis['min']:.6g} .. "
                         f"{axis['max']:.6g}{units}")
        else:
            lines.append(f"  {axis['name']:<10} {axis['size']:>7}")
    lines.append("variables:")
    for var in summary["variables"]:
        dims = ", ".join(var["dims"])
        units = f" [{var['units']}]" if var["units"] else ""
        lines.append(f"  {var['name']:<18} ({dims}){units}  {var['long_name']}")
    for name, counts in summary["flags"].items():
        total = sum(counts.values())
        what = "" if name not in REGIME_FLAGS else (
            f"; the full model's flow regime: monotone at {counts.get('monotone', 0)}")
        lines.append(f"flags of {name} ({plural(total, 'value')}{what}):")
        for meaning, count in counts.items():
            if count:
                lines.append(f"  {meaning:<28} {count:>9}  {100.0 * count / total:6.2f} %")
    run = dict(summary["run"])
    if run:
        lines.append("run:")
        units = run.pop("run_time_units", "")
        for key, value in run.items():
            suffix = f" {units}" if units and "_time" in key else ""
            text = str(value).replace("\n", "\n" + " " * 27)  # run_shards: one line per shard
            lines.append(f"  {key[4:]:<22} {text}{suffix}")
    if summary["errors"]:
        lines.append(f"task errors ({len(summary['errors'])}):")
        lines.extend(f"  {message}" for message in summary["errors"])
    return "\n".join(lines)


def task_errors(ds):
    """``[(kind, first point, last point, theta, message), ...]``: the table of failed
    tasks of a result, whichever layout wrote it (the messages attribute of
    ``task_error_kind``, or the string variables of older files)."""
    if "task_error_kind" not in ds:
        return []
    n = ds.sizes["task_error"]
    kind = ds["task_error_kind"]
    if "flag_meanings" in kind.attrs:
        meanings = str(kind.attrs["flag_meanings"]).split()
        values = list(np.asarray(kind.attrs["flag_values"]).astype(int))
        kinds = [meanings[values.index(int(c))] for c in np.asarray(kind.values)]
        texts = list(messages(ds, "task_error_kind"))
    else:  # written before text became attributes: string variables
        kinds = [str(k) for k in np.asarray(kind.values)]
        texts = [str(m) for m in np.asarray(ds["task_error_message"].values)]

    def column(name, fill):
        return (np.asarray(ds[name].values) if name in ds else np.full(n, fill)).tolist()

    return list(zip(kinds, column("task_error_first_point", -1),
                    column("task_error_last_point", -1), column("task_error_theta", np.nan),
                    texts))


def messages(ds, flag):
    """The per-entry messages of the flag variable ``flag`` (its ``messages`` attribute:
    a line per entry, or per entry that has one, :mod:`granflow_cli.io.messages`) as a
    string array of its shape, "" for an entry without one; None without the attribute."""
    text = ds[flag].attrs.get("messages")
    if text is None:
        return None
    variable = ds[flag]
    coords = coords_of(ds, variable.dims)
    out = np.full(int(np.prod(variable.shape)), "", dtype=object)
    for flat, line in entry_lines(text, variable.dims, coords):
        out[flat] = text_of(line)
    return out.reshape(variable.shape)
