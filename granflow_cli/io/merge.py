"""Join the shards of one sweep (``granflow sweep --shard K/N``) into the file a single run
would have written.

Each shard file has the full layout, with its own points filled and the others flagged
``not_computed``; the merge takes every value from the shard that computed it.  Parts of
different sweeps (another ``sweep_hash``), repeated or missing parts are refused.  The
merge streams block by block, so memory does not grow with the sweep.

The attributes that describe a run are those of all the shards: ``history`` holds each
shard's line, in shard order, then the merge's; the ``run_*`` numbers are the sums over the
shards (times in seconds of all shards together, not the elapsed time of a job array),
``run_scheduler`` their schedulers, and ``run_shards`` lists each shard's own values.
"""

import tomllib
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from granflow_cli.glossary import RENAMED, status_of
from granflow_cli.wording import plural

from .errors import UserError, dump_toml
from .schema import COMPRESSIONS, FileSchema, VariableSpec
from .messages import coords_of, entry_lines
from .slabs import flat_slabs
from .reader import task_errors
from .writer import ResultWriter

#: The value of the status flags that marks a value as computed by another shard.
_NOT_COMPUTED_MEANING = "not_computed"
_BLOCK_POINTS = 4096
_DTYPE_CODES = {np.dtype(np.float64): "f8", np.dtype(np.int8): "i1", np.dtype(np.int32): "i4",
                np.dtype(np.int64): "i8"}


def _not_computed_value(variable):
    """The code of ``not_computed`` in a flag variable, or None when the flag cannot take
    it (each flag lists only its own meanings: the closures, computed in the plan of every
    shard, are never not_computed)."""
    meanings = str(variable.attrs["flag_meanings"]).split()
    if _NOT_COMPUTED_MEANING not in meanings:
        return None
    return int(np.asarray(variable.attrs["flag_values"])[meanings.index(_NOT_COMPUTED_MEANING)])


def _open_parts(paths):
    import xarray as xr

    parts = []
    for path in paths:
        path = Path(path)
        if not path.is_file():
            raise UserError("PARTS", str(path), "no such file")
        try:
            parts.append(xr.open_dataset(path, engine="h5netcdf" if path.suffix == ".h5"
                                         else "netcdf4"))
        except (OSError, ValueError) as error:
            for part in parts:
                part.close()
            raise UserError("PARTS", str(path), "is not a NetCDF/HDF5 file written by "
                            f"granflow sweep --shard ({type(error).__name__})") from None
    return parts


def check_parts(parts, paths):
    """Refuse parts that are not exactly the N shards of one sweep."""
    hashes = {part.attrs.get("sweep_hash") for part in parts}
    if len(hashes) != 1 or None in hashes:
        raise UserError("PARTS", [str(p) for p in paths],
                        "are parts of different sweeps (their sweep_hash differs); merge only "
                        "the shards of one config")
    shards = []
    for part, path in zip(parts, paths):
        text = part.attrs.get("shard")
        if not text:
            raise UserError("PARTS", str(path), "is not a shard (written without --shard K/N)")
        k, n = (int(x) for x in str(text).split("/"))
        shards.append((k, n))
    counts = {n for _, n in shards}
    if len(counts) != 1:
        raise UserError("PARTS", [p.attrs["shard"] for p in parts],
                        "come from different splits (N differs)")
    n = counts.pop()
    ks = sorted(k for k, _ in shards)
    if ks != list(range(1, n + 1)):
        missing = sorted(set(range(1, n + 1)) - set(ks))
        repeated = sorted({k for k in ks if ks.count(k) > 1})
        what = "; ".join(
            [f"missing {', '.join(f'{k}/{n}' for k in missing)}"] * bool(missing)
            + [f"repeated {', '.join(f'{k}/{n}' for k in repeated)}"] * bool(repeated))
        raise UserError("PARTS", [p.attrs["shard"] for p in parts],
                        f"must be each of the {plural(n, 'shard')} exactly once ({what})")


def merged_config(text, targets):
    """The ``config`` attribute of a merged file: the shards' config, recording the merged
    output as ``[output] path`` and ``formats`` (a shard's names the shard's own file)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:  # not a config granflow wrote: kept as it is
        return text
    output = doc.setdefault("output", {})
    output["path"] = str(targets[0][1])
    output["formats"] = [fmt for fmt, _ in targets]
    return (f"# the shards of this config, merged by granflow merge into {targets[0][1]}\n"
            + dump_toml(doc))


def _shard_number(part):
    """K of a part's ``shard`` attribute ``"K/N"`` (checked by :func:`check_parts`)."""
    return int(str(part.attrs["shard"]).split("/")[0])


def merged_run_attrs(parts):
    """The ``run_*`` attributes of the merged file from those of ``parts`` (in shard order).

    Numbers (counts, slots, times [s]) are summed over the shards; text (the scheduler) is
    the shards' distinct values, joined.  ``run_shards`` keeps each shard's own values, one
    line per shard; a shard that had no task says so (granflow sweep now refuses to run
    one, older versions wrote it silently).
    """
    runs = [{k: v for k, v in part.attrs.items() if k.startswith("run_")} for part in parts]
    keys = list(dict.fromkeys(k for run in runs for k in run))
    out = {}
    for key in keys:
        values = [run[key] for run in runs if key in run]
        if all(_is_number(v) for v in values):
            total = sum(values)
            out[key] = round(float(total), 3) if any(
                isinstance(v, (float, np.floating)) for v in values) else int(total)
        else:
            out[key] = ", ".join(dict.fromkeys(str(v) for v in values))
    lines = []
    for part, run in zip(parts, runs):
        values = ", ".join(f"{k[len('run_'):]} = {_shown(v)}" for k, v in run.items()
                           if k != "run_time_units")
        empty = " (no task: computed nothing)" if run.get("run_tasks", 1) == 0 else ""
        lines.append(f"{part.attrs['shard']}: {values}{empty}")
    out["run_shards"] = (f"the run_* numbers are sums over these {len(parts)} shards (times "
                         "in s, added up: not the elapsed time); each shard's own:\n"
                         + "\n".join(lines))
    return out


def _is_number(value):
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def _shown(value):
    return repr(value.item()) if isinstance(value, np.generic) else str(value)


def _schema_of(ds, extra_dims=("task_error",)):
    dims = {d: int(s) for d, s in ds.sizes.items() if d not in extra_dims}
    coords = {d: np.asarray(ds[d].values) for d in dims if d in ds.coords}
    variables = []
    # the data variables and the auxiliary coordinates (y_m over theta: CF coordinates)
    names = [n for n in ds.variables if n not in ds.dims]
    for name in names:
        var = ds[name].variable
        if any(d in extra_dims for d in var.dims):
            continue
        dtype = "str" if var.dtype.kind in "OU" else _DTYPE_CODES[var.dtype]
        chunks = var.encoding.get("chunksizes") if dtype != "str" else None
        attrs = dict(var.attrs)
        if var.encoding.get("coordinates"):  # xarray keeps CF coordinates in the encoding
            attrs["coordinates"] = var.encoding["coordinates"]
        filters = var.encoding.get("zlib") or var.encoding.get("compression")
        compression = None
        if dtype != "str" and var.dims:
            level = var.encoding.get("complevel", 1) if filters else None
            shuffle = bool(var.encoding.get("shuffle"))
            compression = next((k for k, v in COMPRESSIONS.items() if v == (shuffle, level)),
                               None)
        variables.append(VariableSpec(name, tuple(var.dims), dtype, attrs,
                                      tuple(chunks) if chunks else None, compression))
    return FileSchema(dims=dims, coords=coords, variables=tuple(variables))


def merge_parts(paths, targets, command_line=""):
    """Merge shard files ``paths`` into ``targets`` (``[(format, path), ...]``).

    Returns the paths written.  Raises UserError for parts that do not belong together.
    """
    parts = _open_parts(paths)
    try:
        check_parts(parts, paths)
        first = parts[0]
        schema = _schema_of(first)
        attrs = {k: v for k, v in first.attrs.items()
                 if k not in ("shard", "history") and not k.startswith("run_")}
        stamp = datetime.now(timezone.utc)
        by_shard = sorted(parts, key=_shard_number)
        lines = [str(part.attrs["history"]) for part in by_shard if part.attrs.get("history")]
        lines.append(f"{stamp:%Y-%m-%dT%H:%M:%SZ}: {command_line or 'granflow merge'}")
        attrs["history"] = "\n".join(lines)
        attrs.update(merged_run_attrs(by_shard))
        if "config" in attrs:
            attrs["config"] = merged_config(str(attrs["config"]), targets)
        writer = ResultWriter(targets, FileSchema(schema.dims, schema.coords, schema.variables,
                                                  attrs))
        try:
            _merge_into(writer, parts, schema)
            _merge_errors(writer, parts)
            return writer.publish()
        except BaseException:
            writer.abort()
            raise
    finally:
        for part in parts:
            part.close()


def _flag_in(ds, name):
    """The flag variable of ``name`` in the file ``ds`` (its new or its old name), or None
    where a value does not depend on the shard (the closures, the coordinates)."""
    flag = status_of(name)
    if flag is None:
        return None
    for candidate in (flag, *(old for old, new in RENAMED.items() if new == flag)):
        if candidate in ds and "flag_meanings" in ds[candidate].attrs:
            return candidate
    return None


def _merge_into(writer, parts, schema, point_dims=None):
    """Every variable from the shard that computed it: where its flag (the status of its
    solve) is not ``not_computed`` in that shard.  Streamed block by block over the flag's
    dims, in whole storage chunks, so memory does not grow with the sweep."""
    first = parts[0]
    for spec in schema.variables:
        flag = _flag_in(first, spec.name)
        not_computed = None if flag is None else _not_computed_value(first[flag])
        if not_computed is None:  # the same in every shard
            writer.write(spec.name, np.asarray(first[spec.name].values))
            continue
        flag_dims = tuple(first[flag].dims)
        shape = tuple(schema.dims[d] for d in flag_dims)
        total = int(np.prod(shape))
        block = _block_points(spec.chunks, len(flag_dims))
        for start in range(0, total, block):
            stop = min(start + block, total)
            for offset, slices in flat_slabs(start, stop, shape):
                index = dict(zip(flag_dims, slices))
                merged = np.asarray(first[spec.name].isel(index).values).copy()
                for part in parts[1:]:
                    mask = np.asarray(part[flag].isel(index).values) != not_computed
                    if mask.any():
                        merged[mask] = np.asarray(part[spec.name].isel(index).values)[mask]
                writer.write(spec.name, merged, index=slices)
    for spec in schema.variables:  # a flag's messages: each entry's from its shard
        if any("messages" in part[spec.name].attrs for part in parts):
            writer.set_variable_attrs(spec.name, {"messages": _merged_messages(parts, spec.name)})


def _merged_messages(parts, flag):
    """The ``messages`` attribute of ``flag``: each entry's line from the shard that
    computed it (the first shard's where the flag is the same in every shard), in C order;
    a line for every entry or only for those that have one, as the shards wrote them
    (:mod:`granflow_cli.io.messages`)."""
    not_computed = _not_computed_value(parts[0][flag])
    dims = parts[0][flag].dims
    coords = coords_of(parts[0], dims)
    lines = None
    for part in parts:
        if "messages" not in part[flag].attrs:  # no entry of this shard has a text
            continue
        own = entry_lines(part[flag].attrs["messages"], dims, coords)
        if lines is None:  # the first shard's, every line
            lines = dict(own)
            if not_computed is None:  # the same in every shard
                break
            continue
        computed = np.asarray(part[flag].values).ravel() != not_computed
        lines.update((i, line) for i, line in own if computed[i])
    return "\n".join(lines[i] for i in sorted(lines))


def _block_points(chunks, n_point_dims):
    """Points per merged block: whole storage chunks (the shards' layout) when they tile
    the flat point space (shape ``(1, ..., 1, c, n, ...)``), about :data:`_BLOCK_POINTS`."""
    if not chunks:
        return _BLOCK_POINTS
    per_chunk = int(np.prod(chunks[:n_point_dims]))
    return max(1, _BLOCK_POINTS // per_chunk) * per_chunk


def _merge_errors(writer, parts):
    """The parts' tables of failed tasks, one after the other (the parts' own layout:
    ``task_error_kind`` with its ``messages``, or the string variables of older files)."""
    rows = [row for p in parts for row in task_errors(p)]
    if not rows:
        return
    kinds, first, last, theta, messages = zip(*rows)
    meanings = next((tuple(str(p["task_error_kind"].attrs["flag_meanings"]).split())
                     for p in parts if "task_error_kind" in p
                     and "flag_meanings" in p["task_error_kind"].attrs), ())
    meanings += tuple(k for k in dict.fromkeys(kinds) if k not in meanings)
    writer.add_error_table(kinds, first, last, theta, messages, meanings)
