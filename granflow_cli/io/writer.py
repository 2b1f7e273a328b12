"""Streaming writer: one result, written slab by slab into one NetCDF-4 file.

The main process is the only writer (tasks return arrays; many tasks writing into one
NetCDF/HDF5 file is a race).  The file is created under a temporary name next to its
final path, filled as results arrive, and renamed into place by :meth:`ResultWriter.publish`
(``os.replace``, atomic on POSIX): the final path holds either the previous file or the
complete new one, never a partial file.

* NetCDF: the netCDF4 library (format NETCDF4), each variable with the filters its spec
  names (:data:`~granflow_cli.io.schema.COMPRESSIONS`, all readable without plugins):
  by default shuffle + zlib 1, and none for the per-point profiles, where compression
  costs about as much as the physics for 1.34x (the measurement is with COMPRESSIONS).
* HDF5: a NetCDF-4 file *is* an HDF5 file: its coordinates are HDF5 dimension scales
  (``CLASS = "DIMENSION_SCALE"``) attached to every variable through ``DIMENSION_LIST``,
  which is what plain h5py and h5dump users see, and h5netcdf reads it.  So the ``.h5``
  file is a byte copy of the NetCDF-4 file, made before either is renamed into place:
  the data are compressed once, not twice (the two writers used to compress every slab
  each, in the main process).  ``xarray.open_dataset`` reads both to an identical
  Dataset (tests/io/test_writer.py).

Phases of the one file: netCDF4 creates it (dimensions, coordinates, variables with their
filters and fill values, attributes) and is closed; h5py reopens it ("r+") for the
streamed point data -- never both handles open at once.  In that phase the profiles (u,
u_normalized) arrive as storage chunks the tasks compressed themselves
(:func:`encode_chunks`: the file's own filters, shuffle then deflate, read back from the
file by :meth:`ResultWriter.direct_chunk_specs`) and are stored as they are
(``write_direct_chunk``), so the single writer no longer spends a large sweep compressing;
anything else (the per-point scalars, cached or failed chunks) is written through h5py and
the same filters.  Small per-theta writes and attributes go through netCDF4, which reopens
the file ("a") for them after h5py has closed it.

Storage chunks: a variable's :attr:`~granflow_cli.io.schema.VariableSpec.chunks` when the
plan aligned them with its tasks (every task writes whole chunks), else
:func:`~granflow_cli.io.schema.storage_chunks`.
"""

import os
import shutil
import time
from pathlib import Path

import numpy as np

from .schema import COMPRESSIONS, DEFAULT_COMPRESSION, DTYPES, flag_attrs
from .slabs import flat_slabs

FORMATS = ("netcdf", "hdf5")
#: HDF5 chunk cache per variable.  Tasks write whole chunks when the plan aligned them;
#: the cache then only has to hold the chunks of one write.  Unaligned layouts (a
#: [compute] chunk_size that no chunk shape divides) still work, at the cost of reading
#: back the chunks two tasks share when they have left the cache.
CHUNK_CACHE_BYTES = 8 << 20
#: Chunk cache of each dataset in the streaming phase (h5py): none.  Its datasets stay
#: open, and a cache holds its dirty chunks until they are evicted, so the caches of the
#: per-point scalars (chunks of a few kB) filled up as the sweep grew: at 1 MiB a dataset
#: the heap's peak at 3e6 points held 15.2 MiB allocated inside the writes, 8.3 MiB with
#: no cache (memray), and at 8 MiB peak RSS of 1e6 points grew from ~165 to 190 MiB.
#: Where the plan aligned the tasks with the storage chunks (``sweep.kinds.chunks.point_layout``),
#: every write covers whole chunks, which HDF5 then compresses and writes through;
#: unaligned layouts read back the chunks two tasks share.
STREAM_CHUNK_CACHE_BYTES = 0
#: HDF5 metadata cache of the streaming phase, fixed.  Its default (2 MiB, resized up to
#: 32 MiB) kept the chunk index (B-tree nodes, the 8.3 MiB above) of every dataset as the
#: sweep appended chunks: 7 variables of 600 and of 6000 chunks (3e6 points) grew the heap
#: by 2.5 and 14.6 MB; with this cap by 2.3 MB at 6000 and at 12000 chunks, and no slower
#: (12000 chunks: 6.3-6.5 s, against 6.7-6.8 s with 32 MiB; the tasks append chunks in
#: order, so only the index's last nodes are needed).
STREAM_METADATA_CACHE_BYTES = 1 << 17
#: Bytes of a variable that :meth:`ResultWriter.write_range` holds before writing them.
RANGE_BUFFER_BYTES = 1 << 18
#: Bytes held of a variable beyond which its partly filled storage chunks are written too.
PARTIAL_CHUNKS_BYTES = 1 << 23
#: How long a reopen of the file being written waits for a lock another process holds.
LOCK_WAIT_SECONDS = 30.0


def reopen(open_file, wait=LOCK_WAIT_SECONDS):
    """``open_file()``, retried while HDF5 cannot lock the file, for up to ``wait`` seconds.

    The file being written is this process's own, closed by one library just before the
    other reopens it.  Yet a child process forked in between (a dask nanny restarting a
    killed worker, any ``subprocess``) shares the closed handle's open file description
    until it closes its copies, and with it HDF5's ``flock``: the reopen then fails at once
    (h5py: ``BlockingIOError``; netCDF4: ``OSError`` "-101 HDF error").  The child lets go
    within milliseconds, so the reopen waits for it.  File locking itself cannot be turned
    off for netCDF4 once HDF5 is loaded (``HDF5_USE_FILE_LOCKING`` is read at start-up).
    """
    deadline = time.monotonic() + wait
    delay = 0.001
    while True:
        try:
            return open_file()
        except OSError as error:
            locked = isinstance(error, BlockingIOError) or error.errno == -101
            if not locked or time.monotonic() >= deadline:
                raise
        time.sleep(delay)
        delay = min(2 * delay, 0.05)


def cap_metadata_cache(h5, nbytes):
    """Fix the HDF5 metadata cache of the open h5py file ``h5`` at ``nbytes``."""
    config = h5.id.get_mdc_config()
    config.set_initial_size = True
    config.initial_size = config.min_size = config.max_size = nbytes
    h5.id.set_mdc_config(config)


def partial_path(path):
    """The temporary name a file is written under before it is renamed to ``path``."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial")


class _Sink:
    """The open NetCDF-4 file (netCDF4.Dataset) being written."""

    def __init__(self, final_path):
        import netCDF4

        self.final_path = Path(final_path)
        self.temp_path = partial_path(final_path)
        if self.temp_path.exists():  # left by a killed run: it was never a result
            self.temp_path.unlink()
        self.ds = netCDF4.Dataset(self.temp_path, "w", format="NETCDF4")
        self.h5 = None       #: the h5py handle of the streaming phase (ds closed then)
        self.pending = []    #: write() calls of the streaming phase, for the next netCDF4 phase
        #: h5py datasets opened in this streaming phase, by name (emptied when h5 closes)
        self._datasets = {}

    def points(self):
        """The file open with h5py for the streamed point data (the netCDF4 handle closed).

        Never both open: the netCDF4 Dataset (variables, attributes, fill values) is closed
        first, and reopened by :meth:`netcdf` after this handle is closed.
        """
        if self.h5 is None:
            import h5py

            if self.ds is not None:
                self.ds.close()
                self.ds = None
            self.h5 = reopen(lambda: h5py.File(self.temp_path, "r+",
                                               rdcc_nbytes=STREAM_CHUNK_CACHE_BYTES))
            cap_metadata_cache(self.h5, STREAM_METADATA_CACHE_BYTES)
        return self.h5

    def dataset(self, name):
        """The h5py dataset ``name`` of the streaming phase, looked up once (``h5[name]``
        cost 0.27 ms a call: 451 calls in the main thread of a 1.2e5-point sweep)."""
        dset = self._datasets.get(name)
        if dset is None:
            dset = self._datasets[name] = self.points()[name]
        return dset

    def netcdf(self):
        """The file open with netCDF4 (the h5py handle closed), pending writes applied."""
        if self.ds is None:
            import netCDF4

            if self.h5 is not None:
                self._datasets = {}
                self.h5.close()
                self.h5 = None
            self.ds = reopen(lambda: netCDF4.Dataset(self.temp_path, "a"))
            pending, self.pending = self.pending, []
            for name, data, index in pending:
                self.ds.variables[name][index] = data
        return self.ds

    def close(self):
        if self.pending:
            self.netcdf()
        self._datasets = {}
        for handle in (self.h5, self.ds):
            if handle is not None:
                handle.close()
        self.h5 = self.ds = None

    def create(self, name, dtype, dims, *, chunks, compression):
        kwargs = {}
        if dtype != "str" and dims:
            shuffle, level = COMPRESSIONS[compression]
            kwargs.update(zlib=level is not None, complevel=level or 1, shuffle=shuffle,
                          chunksizes=chunks)
        if dtype == "f8":
            kwargs["fill_value"] = np.nan  # unwritten (not computed) values read as NaN
        elif dtype != "str":
            # No _FillValue on integers: xarray would mask it and turn the flags into floats.
            # Every integer element is written explicitly.
            kwargs["fill_value"] = False
        var = self.ds.createVariable(name, DTYPES[dtype], dims, **kwargs)
        if dims and dtype != "str":
            var.set_var_chunk_cache(size=CHUNK_CACHE_BYTES)
        return var


class ResultWriter:
    """Create the files of a :class:`~granflow_cli.io.schema.FileSchema` and fill them.

    Parameters
    ----------
    targets : sequence of (format, path) -- ``"netcdf"`` or ``"hdf5"`` and the final path;
        the first is written, the others are copies of it
    schema : FileSchema
    point_dims : tuple of str -- the leading dims of per-point variables, for
        :meth:`write_points`
    compression : str -- the filters of variables whose spec names none (:data:`COMPRESSIONS`)
    """

    def __init__(self, targets, schema, point_dims=(), compression=DEFAULT_COMPRESSION):
        self.schema = schema
        self.point_dims = tuple(point_dims)
        self.point_shape = tuple(schema.dims[d] for d in self.point_dims)
        self.sinks = []
        self._closed = False
        self._ranges = {}  #: name -> [(start, stop, data), ...] held by write_range
        self._held = {}    #: name -> bytes held
        self._flush_at = {}  #: name -> bytes held at which write_range flushes next
        targets = list(targets)
        for fmt, _ in targets:
            if fmt not in FORMATS:
                raise ValueError(f"format {fmt!r}; allowed: {', '.join(FORMATS)}")
        self.copies = [Path(path) for _, path in targets[1:]]
        try:
            sink = _Sink(targets[0][1])
            self.sinks.append(sink)
            self._create(sink, compression)
        except BaseException:
            self.abort()
            raise

    def _create(self, sink, compression):
        ds = sink.ds
        for dim, size in self.schema.dims.items():
            ds.createDimension(dim, size)
        for name, values in self.schema.coords.items():
            from granflow_cli import glossary

            var = ds.createVariable(name, np.float64, (name,))
            var[:] = np.asarray(values, dtype=np.float64)
            for key, value in glossary.attrs(name).items():
                var.setncattr(key, value)
        for spec in self.schema.variables:
            var = sink.create(spec.name, spec.dtype, spec.dims, chunks=self.schema.chunks(spec),
                              compression=spec.compression or compression)
            for key, value in spec.all_attrs().items():
                var.setncattr(key, value)
        self.set_attrs(self.schema.attrs, sinks=[sink])

    # -- writing ------------------------------------------------------------------------
    def write(self, name, data, index=Ellipsis):
        """Write ``data`` into ``name[index]`` in every file."""
        if name in self._ranges:  # held ranges first: this write may overlap them
            self._flush_ranges(name)
        data = np.asarray(data) if self.schema.variable(name).dtype != "str" else \
            np.asarray(data, dtype=object)
        for sink in self.sinks:
            if sink.ds is None:  # streaming phase: applied when netCDF4 reopens the file
                sink.pending.append((name, data, index))
            else:
                sink.ds.variables[name][index] = data

    def write_points(self, name, start, stop, data):
        """Write the values of the flat point range ``[start, stop)`` of a per-point variable.

        ``data`` has shape ``(stop - start,) + trailing`` where ``trailing`` are the
        variable's dims after the point dims (e.g. ``(n_y,)``).
        """
        if name in self._ranges:
            self._flush_ranges(name)
        data = np.asarray(data)
        trailing = data.shape[1:]
        for offset, slices in flat_slabs(start, stop, self.point_shape):
            block = tuple(s.stop - s.start for s in slices)
            size = int(np.prod(block))
            piece = data[offset:offset + size].reshape(block + trailing)
            for sink in self.sinks:
                sink.dataset(name)[slices] = piece

    def write_range(self, name, start, stop, data):
        """Write the flat range ``[start, stop)`` of a variable's index (its dims but the
        trailing ``y``): ``data`` has shape ``(stop - start,) + trailing``.

        Numeric ranges are held until :data:`RANGE_BUFFER_BYTES` of the variable are, and
        then written as the fewest contiguous blocks: a task's few thousand points of C or
        a flag, written one by one through h5py, cost 0.7 ms a call (400 calls in the main
        thread of a 1.2e5-point sweep).  Any other write of the variable, and
        :meth:`publish`, write them first.
        """
        spec = self.schema.variable(name)
        if spec.dtype == "str":
            self._write_range_now(name, start, stop, data)
            return
        data = np.array(data, copy=True)
        self._ranges.setdefault(name, []).append((start, stop, data))
        self._held[name] = self._held.get(name, 0) + data.nbytes
        if self._held[name] >= self._flush_at.get(name, RANGE_BUFFER_BYTES):
            self._flush_ranges(name, whole_chunks=self._held[name] < PARTIAL_CHUNKS_BYTES)
            # what stays held (parts of chunks): the next try after as much again
            self._flush_at[name] = self._held.get(name, 0) + RANGE_BUFFER_BYTES

    def _flat_chunk(self, name):
        """Entries of the index per storage chunk where each chunk is one flat range of
        it (a chunk spans every index dim but the first), else None."""
        spec = self.schema.variable(name)
        shape = self.schema.shape(spec)
        chunks = self.schema.chunks(spec)
        n_index = len([d for d in spec.dims if d != "y"])
        if not chunks or tuple(chunks[1:]) != shape[1:] or n_index < 1:
            return None
        return int(chunks[0] * np.prod(shape[1:n_index], dtype=np.int64))

    def _flush_ranges(self, name=None, whole_chunks=False):
        """Write the held ranges of ``name`` (None: of every variable), merged where they
        touch.  ``whole_chunks``: write only the storage chunks the held ranges fill and
        hold the rest (a partly written chunk is read, inflated, merged and deflated
        again at every later write: four times a chunk, 11 ms a write, for the profiles
        of a 60 x 60 (theta, l*) map written in ranges of RANGE_BUFFER_BYTES)."""
        for key in ([name] if name is not None else list(self._ranges)):
            per_chunk = self._flat_chunk(key) if whole_chunks else None
            pieces = sorted(self._ranges.pop(key, ()), key=lambda piece: piece[0])
            self._held.pop(key, None)
            run = []
            for piece in pieces:
                if run and piece[0] != run[-1][1]:
                    self._write_run(key, run, per_chunk)
                    run = []
                run.append(piece)
            if run:
                self._write_run(key, run, per_chunk)

    def _write_run(self, name, run, per_chunk=None):
        data = run[0][2] if len(run) == 1 else np.concatenate([piece[2] for piece in run])
        start, stop = run[0][0], run[-1][1]
        if per_chunk:
            # the whole chunks inside [start, stop) now; the ends stay held
            first = -(-start // per_chunk) * per_chunk
            last = stop // per_chunk * per_chunk
            if last <= first:  # no whole chunk: all of it waits
                self._hold(name, start, stop, data)
                return
            for begin, end in ((start, first), (last, stop)):
                if end > begin:
                    self._hold(name, begin, end, data[begin - start:end - start].copy())
            data, start, stop = data[first - start:last - start], first, last
        self._write_range_now(name, start, stop, data)

    def _hold(self, name, start, stop, data):
        self._ranges.setdefault(name, []).append((start, stop, data))
        self._held[name] = self._held.get(name, 0) + data.nbytes

    def _write_range_now(self, name, start, stop, data):
        spec = self.schema.variable(name)
        index_dims = tuple(d for d in spec.dims if d != "y")
        shape = tuple(self.schema.dims[d] for d in index_dims)
        text = spec.dtype == "str"
        data = np.asarray(data, dtype=object) if text else np.asarray(data)
        trailing = data.shape[1:]
        for offset, slices in flat_slabs(start, stop, shape):
            block = tuple(s.stop - s.start for s in slices)
            piece = data[offset:offset + int(np.prod(block))].reshape(block + trailing)
            if text:  # variable-length strings: through netCDF4
                self.write(name, piece, index=slices + (slice(None),) * len(trailing))
                continue
            for sink in self.sinks:
                sink.dataset(name)[slices] = piece

    def direct_chunk_specs(self, names):
        """How tasks may compress whole storage chunks of ``names`` themselves.

        Opens the streaming phase (h5py).  Returns ``{name: spec}`` for the variables whose
        storage chunks the plan aligned with the tasks and whose HDF5 filter pipeline is
        one :func:`encode_chunk` reproduces exactly (shuffle then deflate, either or
        none); ``spec``: ``chunk`` (storage chunk shape), ``point_shape``, ``dtype``,
        ``shuffle`` (bool), ``level`` (zlib level or None), ``fill``.  The bytes a task
        makes go to :meth:`write_chunks`.
        """
        import h5py

        specs = {}
        if len(self.sinks) != 1:
            return specs
        h5 = None
        for name in names:
            try:
                spec = self.schema.variable(name)
            except KeyError:
                continue
            index_dims = tuple(d for d in spec.dims if d != "y")
            n_point = len(index_dims)
            if spec.chunks is None or spec.dtype == "str" or not n_point:
                continue
            h5 = h5 or self.sinks[0].points()
            if name not in h5:
                continue
            dset = h5[name]
            shape = self.schema.shape(spec)
            if dset.chunks != tuple(spec.chunks) or dset.shape != shape or \
                    tuple(spec.chunks[n_point:]) != shape[n_point:]:
                continue
            dcpl = dset.id.get_create_plist()
            filters = [dcpl.get_filter(i) for i in range(dcpl.get_nfilters())]
            codes = [f[0] for f in filters]
            shuffle = h5py.h5z.FILTER_SHUFFLE in codes
            level = None
            if h5py.h5z.FILTER_DEFLATE in codes:
                level = int(filters[codes.index(h5py.h5z.FILTER_DEFLATE)][2][0])
            expected = ([h5py.h5z.FILTER_SHUFFLE] if shuffle else []) + \
                ([h5py.h5z.FILTER_DEFLATE] if level is not None else [])
            if codes != expected:  # another filter, or deflate before shuffle
                continue
            fill = np.nan if spec.dtype == "f8" else 0
            specs[name] = {"chunk": tuple(int(c) for c in dset.chunks),
                           "point_shape": shape[:n_point],
                           "dtype": np.dtype(DTYPES[spec.dtype]).str,
                           "shuffle": shuffle, "level": level, "fill": fill}
        return specs

    def write_chunks(self, name, chunks):
        """Write chunks encoded by :func:`encode_chunks` (``[(offset, bytes), ...]``)."""
        if name in self._ranges:
            self._flush_ranges(name)
        dset = self.sinks[0].dataset(name)
        for offset, data in chunks:
            dset.id.write_direct_chunk(offset, data, filter_mask=0)

    def add_table(self, dim, columns, attrs=None):
        """A new dimension ``dim`` with 1-D variables ``columns`` (name -> (dtype, values)),
        each with its glossary attributes and ``attrs[name]``.

        Used for diagnostics known only at the end (the errors of failed tasks).
        """
        from granflow_cli import glossary

        n = len(next(iter(columns.values()))[1])
        for sink in self.sinks:
            sink.netcdf().createDimension(dim, n)
            for name, (dtype, values) in columns.items():
                var = sink.create(name, dtype, (dim,), chunks=None, compression="none")
                for key, value in {**glossary.attrs(name), **(attrs or {}).get(name, {})}.items():
                    var.setncattr(key, value)
                var[:] = np.asarray(values, dtype=object if dtype == "str" else DTYPES[dtype])

    def add_error_table(self, kinds, first, last, theta, messages, meanings):
        """The table of failed tasks (dimension ``task_error``), one row per task: its
        kind (``task_error_kind``, a CF flag whose ``meanings`` are the solve kinds' keys),
        its flat range and inclination, and its error text as the ``messages`` attribute
        of ``task_error_kind``, one line per row (``task_error = 0: ValueError: ...``):
        text is an attribute, never a string variable, which cdo skips and CF checkers
        flag."""
        codes = np.array([meanings.index(k) for k in kinds], dtype=np.int8)
        lines = "\n".join(f"task_error = {i}: {' '.join(str(m).split())}"
                           for i, m in enumerate(messages))
        self.add_table("task_error", {
            "task_error_kind": ("i1", codes),
            "task_error_first_point": ("i8", np.asarray(first, dtype=np.int64)),
            "task_error_last_point": ("i8", np.asarray(last, dtype=np.int64)),
            "task_error_theta": ("f8", np.asarray(theta, dtype=np.float64)),
        }, attrs={"task_error_kind": {**flag_attrs(np.arange(len(meanings)), meanings),
                                      "messages": lines}})

    def set_variable_attrs(self, name, attrs):
        """Set attributes of the variable ``name`` (None values are skipped)."""
        for sink in self.sinks:
            var = sink.netcdf().variables[name]
            for key, value in attrs.items():
                if value is not None:
                    var.setncattr(key, value)

    def set_attrs(self, attrs, sinks=None):
        """Set global attributes (None values are skipped)."""
        for sink in sinks or self.sinks:
            ds = sink.netcdf()
            for key, value in attrs.items():
                if value is not None:
                    ds.setncattr(key, value)

    # -- ending -------------------------------------------------------------------------
    def publish(self):
        """Close the file, give it the other formats' names, rename each atomically into place.

        The ``.h5`` of ``formats = ["netcdf", "hdf5"]`` holds the same bytes as the ``.nc``
        (a NetCDF-4 file is an HDF5 file), so it is a hard link to it: no second copy on
        disk and no time copying (a 400 MB result took ~1 s and 400 MB more); where the
        folder cannot hold hard links it is a copy.  Every name is complete before the first
        rename, so a failure leaves every final path as it was.
        """
        self._flush_ranges()
        sink = self.sinks[0]
        sink.close()
        self._closed = True
        try:
            for path in self.copies:
                partial = partial_path(path)
                partial.unlink(missing_ok=True)
                try:
                    os.link(sink.temp_path, partial)
                except OSError:  # another file system, or none with hard links
                    shutil.copyfile(sink.temp_path, partial)
        except BaseException:
            self.abort()
            raise
        os.replace(sink.temp_path, sink.final_path)
        for path in self.copies:
            os.replace(partial_path(path), path)
        return (sink.final_path, *self.copies)

    def abort(self):
        """Close and delete the temporary files; the final paths are not touched."""
        self._ranges, self._held = {}, {}
        for sink in self.sinks:
            if not self._closed:
                sink.pending = []
                try:
                    sink.close()
                except Exception:  # the file may already be broken; it is deleted anyway
                    pass
        for path in [sink.temp_path for sink in self.sinks] + \
                [partial_path(p) for p in self.copies]:
            try:
                path.unlink()
            except FileNotFoundError:
                pass
        self._closed = True


def encode_chunks(name, spec, start, stop, data):
    """The storage chunks of ``name`` over the flat point range ``[start, stop)``, encoded.

    Runs in the task.  ``data`` (``(stop - start,) + trailing``) covers whole chunks of
    ``spec`` (:meth:`ResultWriter.direct_chunk_specs`); the last chunk of the variable may
    be cut by the end of the point space, and is padded with the fill value to the full
    chunk shape, as HDF5 stores it.  Each chunk gets HDF5's filters in their order:
    shuffle (the byte transpose), then deflate (zlib at ``level``).  Returns
    ``[(offset, bytes), ...]`` for ``dset.id.write_direct_chunk``.
    """
    import math
    import zlib

    chunk = spec["chunk"]
    point_shape = tuple(spec["point_shape"])
    n_point = len(point_shape)
    per_chunk = math.prod(chunk[:n_point])
    total = math.prod(point_shape)
    data = np.ascontiguousarray(data, dtype=np.dtype(spec["dtype"]))
    trailing = data.shape[1:]
    if tuple(chunk[n_point:]) != trailing or start % per_chunk or \
            (stop % per_chunk and stop != total):
        raise ValueError(f"{name}: points [{start}, {stop}) are not whole chunks {chunk}")
    out = []
    for first in range(start, stop, per_chunk):
        offset = tuple(int(i) for i in np.unravel_index(first, point_shape)) + \
            (0,) * len(trailing)
        if any(o % c for o, c in zip(offset, chunk)):
            raise ValueError(f"{name}: point {first} does not start a chunk {chunk}")
        piece = data[first - start:min(first + per_chunk, stop) - start]
        if len(piece) < per_chunk:  # the edge chunk: HDF5 stores full-size chunks
            padded = np.full((per_chunk,) + trailing, spec["fill"], dtype=data.dtype)
            padded[:len(piece)] = piece
            piece = padded
        raw = piece.reshape(-1)
        if spec["shuffle"] and raw.dtype.itemsize > 1:
            raw = raw.view(np.uint8).reshape(-1, raw.dtype.itemsize).T.copy()
        raw = raw.tobytes()
        if spec["level"] is not None:
            raw = zlib.compress(raw, spec["level"])
        out.append((offset, raw))
    return out
