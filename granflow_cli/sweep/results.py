"""How results reach the cache and the file: one kind's range at a time, any kind alike.

* :func:`write_initial` -- what no task computes (closed forms, flags of unsolved entries);
* :class:`SmallKindsBuffer` -- small kinds' values gathered, written once (and so are the
  reasons of a range kind's entries);
* :func:`write_result` -- a task's (or a cache entry's) result over its range;
* :func:`save_entry` / :func:`entry_result` -- a result as a cache entry and back (encoded
  profiles as their bytes);
* :func:`share` -- the outputs later kinds read; :func:`write_errors` -- failed tasks.
"""

import numpy as np

from granflow_cli.io.messages import dense_lines, sparse_lines
from granflow_cli.model.status import Status

from . import kinds as registry
from . import tasks
from .kinds.base import fill_arrays


#: Bytes above which a small kind's float variable (NaN where unwritten, as the file's own
#: fill) is not held but goes to the writer range by range: the asymptotic phi of 3000
#: inclinations at n_y = 201 is 4.6 MiB, held for the whole run (memray, 3e6 points).
HELD_BYTES_MAX = 1 << 20


class SmallKindsBuffer:
    """The writer, with the variables of small kinds (per theta, per (theta, l*)) held in
    memory until :meth:`flush` writes each whole; everything else goes through, and so do
    a small kind's float variables of more than :data:`HELD_BYTES_MAX` (an index that
    grows with the sweep).

    A small kind's text outputs (the solvers' messages) are not variables of the file:
    cdo skips string variables ("Unsupported data type") and CF checkers flag them.  They
    become the ``messages`` attribute of the kind's flag variable, one line per entry in
    C order of its index, each ``theta = 22, l = 0.01: <message>``
    (:func:`granflow_cli.io.reader.messages` reads them back as an array).

    A range kind (the points) has a text for a few of its entries only: why a point is
    not_resolved.  Its tasks return those (:data:`~.tasks.REASON_INDEX`,
    :data:`~.tasks.REASON_TEXT`), held here (as many as there are reasons, whatever the
    size of the sweep) and written at :meth:`flush` as its flag's ``messages``, a line per
    entry that has one (:func:`granflow_cli.io.messages.sparse_lines`); no attribute
    without any.
    """

    def __init__(self, writer, plan):
        from granflow_cli import glossary

        from .kinds.base import numpy_dtype

        self._writer = writer
        self._plan = plan
        self.arrays = {}
        self.index_dims = {}
        self.texts = {}   #: text output -> the flag variable it annotates
        #: range kind -> [(flat indices, texts), ...] of its entries' reasons
        self.reasons = {}
        for kind in plan.kinds:
            if not kind.small:
                continue
            dims, shape = plan.spaces[kind.key]
            for name in kind.wanted(plan.config):
                row = glossary.entry(name)
                trailing = tuple(plan.schema.dims[d] for d in kind.trailing.get(name, ()))
                dtype = numpy_dtype(row.dtype)
                if (_nan_filled(name)
                        and int(np.prod(shape + trailing)) * dtype.itemsize > HELD_BYTES_MAX):
                    continue
                self.arrays[name] = np.full(shape + trailing, row.fill, dtype=dtype)
                self.index_dims[name] = dims
                if row.dtype == "str":
                    self.texts[name] = kind.status

    def __getattr__(self, name):
        return getattr(self._writer, name)

    def write(self, name, data, index=Ellipsis):
        if name in self.arrays:
            self.arrays[name][index] = data
        else:
            self._writer.write(name, data, index=index)

    def write_range(self, name, start, stop, data):
        if name not in self.arrays:
            return self._writer.write_range(name, start, stop, data)
        target = self.arrays[name]
        n_index = len(self.index_dims[name])
        flat = target.reshape((-1,) + target.shape[n_index:])
        flat[start:stop] = np.asarray(data).reshape((stop - start,) + flat.shape[1:])

    def hold_reasons(self, kind, start, result):
        """Keep the reasons of a range kind's result over ``[start, ...)``, if it has any."""
        index = result.get(tasks.REASON_INDEX)
        if index is not None and len(index) and kind.status in kind.wanted(self._plan.config):
            self.reasons.setdefault(kind.key, []).append(
                (start + np.asarray(index, dtype=np.int64), np.asarray(result[tasks.REASON_TEXT])))

    def flush(self):
        for name, values in self.arrays.items():
            if name in self.texts:
                dims = self.index_dims[name]
                self._writer.set_variable_attrs(self.texts[name], {
                    "messages": dense_lines(dims, self._coords(dims), values)})
            else:
                self._writer.write(name, values)
        self.arrays = {}
        for key, held in self.reasons.items():
            dims = self._plan.spaces[key][0]
            flat, texts = (np.concatenate(parts) for parts in zip(*held))
            self._writer.set_variable_attrs(self._plan.kind(key).status, {
                "messages": sparse_lines(dims, self._coords(dims), flat, texts)})
        self.reasons = {}

    def _coords(self, dims):
        return [self._plan.schema.coords[d] for d in dims]


def write_initial(writer, plan):
    """Everything known before any task: closed formulas, the flags of unsolved entries.

    Small kinds write their :meth:`~.kinds.base.Kind.initial` values over the whole
    index; a range kind (the points) writes not_computed for the ranges of other shards,
    range by range (bounded memory).
    """
    config = plan.config
    for kind in plan.kinds:
        for name, value in (kind.initial(plan) or {}).items():
            writer.write(name, value)
        if kind.small or kind.key not in plan.ranges:
            continue
        owned = set(plan.own[kind.key])
        wanted = [n for n in kind.wanted(config) if not _nan_filled(n)]
        for index, (start, stop) in enumerate(plan.ranges[kind.key]):
            if index in owned:
                continue
            values = fill_arrays(wanted, stop - start, len(plan.y), kind.trailing)
            if kind.status in values:
                values[kind.status][...] = Status.NOT_COMPUTED
            for name, value in values.items():
                writer.write_range(name, start, stop, value)


def _nan_filled(name):
    from granflow_cli import glossary

    row = glossary.entry(name)
    return row.dtype == "f8" and np.isnan(row.fill)


def entry_result(kind, entry):
    """A cached result, or None for a missing entry or one that lacks an output (written
    by a version with fewer of them): then the task is computed again."""
    if entry is None:
        return None
    arrays, texts = entry
    chunks = {}
    for name in [n[len(_BYTES):] for n in arrays if n.startswith(_BYTES)]:
        data, offsets = arrays.pop(_BYTES + name), arrays.pop(_OFFSETS + name)
        ends = np.cumsum(arrays.pop(_SIZES + name))
        chunks[name] = [(tuple(int(i) for i in offset), data[end - size:end].tobytes())
                        for offset, end, size in zip(offsets, ends, np.diff(ends, prepend=0))]
    if any(name not in arrays and name not in texts and name not in chunks
           for name in kind.outputs if name not in kind.derived):
        return None
    out = dict(arrays)
    if chunks:
        out["chunks"] = chunks
    per_entry = {n for n in kind.outputs if _is_text(n)}
    for name, text in texts.items():
        out[name] = np.array(text.split("\x1e") if text else [""], dtype=object) \
            if name in per_entry else text
    return out


def _is_text(name):
    from granflow_cli import glossary

    return glossary.entry(name).dtype == "str"


#: Names in a cache entry of a variable cached as the storage chunks its task encoded.
_BYTES, _OFFSETS, _SIZES = "chunk_bytes__", "chunk_offsets__", "chunk_sizes__"


def save_entry(cache, kind, key, result):
    """Cache a kind's result: its arrays but the derived ones, and its messages.

    A profile the task encoded as storage chunks is cached as those bytes, so a resume
    copies them into the file as they are (never decoded and encoded again)."""
    arrays, texts, blobs = {}, {}, {}
    encoded = result.get("chunks", {})
    for name, chunks in encoded.items():
        blobs[_BYTES + name] = [data for _, data in chunks]
        arrays[_OFFSETS + name] = np.array([offset for offset, _ in chunks], dtype=np.int64)
        arrays[_SIZES + name] = np.array([len(data) for _, data in chunks], dtype=np.int64)
    for name, value in result.items():
        if name in kind.derived or name in encoded or name in ("chunks", "error", "stashed"):
            continue
        if isinstance(value, np.ndarray) and value.dtype == object:
            texts[name] = "\x1e".join(str(v) for v in value.ravel())
        elif isinstance(value, np.ndarray):
            arrays[name] = value
    cache.save(kind.key, key, arrays, texts=texts, blobs=blobs,
               stashed=result.get("stashed", ()))


def write_result(writer, plan, kind, start, stop, result):
    """Write a kind's result over the flat range ``[start, stop)`` of its index."""
    encoded = result.get("chunks", {})  # compressed by the task: written as they are
    if not kind.small:
        writer.hold_reasons(kind, start, result)
    for name in kind.wanted(plan.config):
        if name in encoded:
            writer.write_chunks(name, encoded[name])
        elif name in result:
            writer.write_range(name, start, stop, result[name])
        elif name in kind.derived:  # a cache entry holds the source only
            writer.write_range(name, start, stop,
                               tasks.derive(name, result[kind.derived[name]]))


def share(plan, kind, start, stop, result, upstream):
    """Keep the outputs later kinds read (``Kind.shared``), over the kind's index."""
    for name in kind.shared:
        if name not in upstream:
            upstream[name] = np.full(int(np.prod(plan.spaces[kind.key][1])), np.nan)
        if name in result:
            upstream[name][start:stop] = np.asarray(result[name], dtype=np.float64).ravel()


def write_errors(writer, stats):
    """The table of failed tasks, if any: their kind, range or inclination, and the text."""
    if not stats.errors:
        return
    kind, first, last, theta, message = zip(*stats.errors)
    writer.add_error_table(kind, first, last, theta, message, tuple(k.key for k in registry.KINDS))
