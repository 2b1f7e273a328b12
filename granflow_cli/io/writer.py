"""Streaming writers: one result, written slab by slab into NetCDF and/or HDF5 at once.

The main process is the only writer (tasks return arrays; many tasks writing into one
NetCDF/HDF5 file is a race).  Each file is created under a temporary name next to its
final path, filled as results arrive, and renamed into place by :meth:`ResultWriter.publish`
(``os.replace``, atomic on POSIX): the final path holds either the previous file or the
complete new one, never a partial file.

* NetCDF: the netCDF4 library (format NETCDF4), zlib level ``complevel`` with shuffle
  (level 1 by default: on velocity profiles it compresses within 2 % of level 4 at
  80 % of the cost, and compression is most of the writing time of a large sweep).
* HDF5: h5netcdf with ``invalid_netcdf=False``, so coordinates are real HDF5 dimension
  scales attached to every variable, and ``xarray.open_dataset`` reads both files to an
  identical Dataset.
"""

import os
from pathlib import Path

import numpy as np

from .schema import DTYPES, storage_chunks
from .slabs import flat_slabs

FORMATS = ("netcdf", "hdf5")
#: Chunk cache per file/variable: large enough that the few storage chunks shared by two
#: neighbouring tasks stay in memory until both have written them.
CHUNK_CACHE_BYTES = 32 << 20


def partial_path(path):
    """The temporary name a file is written under before it is renamed to ``path``."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial")


class _Sink:
    """One open file (netCDF4.Dataset or h5netcdf.legacyapi.Dataset) with the same API."""

    def __init__(self, fmt, final_path):
        self.format = fmt
        self.final_path = Path(final_path)
        self.temp_path = partial_path(final_path)
        if self.temp_path.exists():  # left by a killed run: it was never a result
            self.temp_path.unlink()
        if fmt == "netcdf":
            import netCDF4

            self.ds = netCDF4.Dataset(self.temp_path, "w", format="NETCDF4")
        elif fmt == "hdf5":
            import h5netcdf.legacyapi

            self.ds = h5netcdf.legacyapi.Dataset(self.temp_path, "w", invalid_netcdf=False,
                                                 rdcc_nbytes=CHUNK_CACHE_BYTES,
                                                 rdcc_nslots=100_003)
        else:
            raise ValueError(f"format {fmt!r}; allowed: {', '.join(FORMATS)}")

    def create(self, name, dtype, dims, *, chunks, complevel):
        kwargs = {}
        if dtype != "str" and dims:
            kwargs.update(zlib=complevel > 0, complevel=max(complevel, 1), shuffle=True,
                          chunksizes=chunks)
        if dtype == "f8":
            kwargs["fill_value"] = np.nan  # unwritten (not computed) values read as NaN
        elif self.format == "netcdf" and dtype != "str":
            # No _FillValue on integers: xarray would mask it and turn the flags into floats.
            # Every integer element is written explicitly.
            kwargs["fill_value"] = False
        var = self.ds.createVariable(name, DTYPES[dtype], dims, **kwargs)
        if self.format == "netcdf" and dims and dtype != "str":
            var.set_var_chunk_cache(size=CHUNK_CACHE_BYTES)
        return var


class ResultWriter:
    """Create the files of a :class:`~granflow_cli.io.schema.FileSchema` and fill them.

    Parameters
    ----------
    targets : sequence of (format, path) -- ``"netcdf"`` or ``"hdf5"`` and the final path
    schema : FileSchema
    point_dims : tuple of str -- the leading dims of per-point variables, for
        :meth:`write_points`
    complevel : int -- zlib level, 0 for none
    """

    def __init__(self, targets, schema, point_dims=(), complevel=1):
        self.schema = schema
        self.point_dims = tuple(point_dims)
        self.point_shape = tuple(schema.dims[d] for d in self.point_dims)
        self.sinks = []
        self._closed = False
        try:
            for fmt, path in targets:
                sink = _Sink(fmt, path)
                self.sinks.append(sink)
                self._create(sink, complevel)
        except BaseException:
            self.abort()
            raise

    def _create(self, sink, complevel):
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
            shape = self.schema.shape(spec)
            chunks = storage_chunks(shape, spec.itemsize) if shape else None
            var = sink.create(spec.name, spec.dtype, spec.dims, chunks=chunks,
                              complevel=complevel)
            for key, value in spec.all_attrs().items():
                var.setncattr(key, value)
        self.set_attrs(self.schema.attrs, sinks=[sink])

    # -- writing ------------------------------------------------------------------------
    def write(self, name, data, index=Ellipsis):
        """Write ``data`` into ``name[index]`` in every file."""
        data = np.asarray(data) if self.schema.variable(name).dtype != "str" else \
            np.asarray(data, dtype=object)
        for sink in self.sinks:
            sink.ds.variables[name][index] = data

    def write_points(self, name, start, stop, data):
        """Write the values of the flat point range ``[start, stop)`` of a per-point variable.

        ``data`` has shape ``(stop - start,) + trailing`` where ``trailing`` are the
        variable's dims after the point dims (e.g. ``(n_y,)``).
        """
        data = np.asarray(data)
        trailing = data.shape[1:]
        for offset, slices in flat_slabs(start, stop, self.point_shape):
            block = tuple(s.stop - s.start for s in slices)
            size = int(np.prod(block))
            piece = data[offset:offset + size].reshape(block + trailing)
            for sink in self.sinks:
                sink.ds.variables[name][slices] = piece

    def add_table(self, dim, columns):
        """A new dimension ``dim`` with 1-D variables ``columns`` (name -> (dtype, values)).

        Used for diagnostics known only at the end (the errors of failed tasks).
        """
        from granflow_cli import glossary

        n = len(next(iter(columns.values()))[1])
        for sink in self.sinks:
            sink.ds.createDimension(dim, n)
            for name, (dtype, values) in columns.items():
                var = sink.create(name, dtype, (dim,), chunks=None, complevel=0)
                for key, value in glossary.attrs(name).items():
                    var.setncattr(key, value)
                var[:] = np.asarray(values, dtype=object if dtype == "str" else DTYPES[dtype])

    def set_attrs(self, attrs, sinks=None):
        """Set global attributes (None values are skipped)."""
        for sink in sinks or self.sinks:
            for key, value in attrs.items():
                if value is not None:
                    sink.ds.setncattr(key, value)

    # -- ending -------------------------------------------------------------------------
    def publish(self):
        """Close every file and rename it atomically into its final place."""
        for sink in self.sinks:
            sink.ds.close()
        self._closed = True
        for sink in self.sinks:
            os.replace(sink.temp_path, sink.final_path)
        return tuple(sink.final_path for sink in self.sinks)

    def abort(self):
        """Close and delete the temporary files; the final paths are not touched."""
        for sink in self.sinks:
            if not self._closed:
                try:
                    sink.ds.close()
                except Exception:  # the file may already be broken; it is deleted anyway
                    pass
            try:
                sink.temp_path.unlink()
            except FileNotFoundError:
                pass
        self._closed = True
