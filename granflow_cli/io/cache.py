"""Result cache: one small NetCDF file per finished task, keyed by a hash of its inputs.

A sweep keeps each finished chunk here as it finishes, so that an interrupted run
(SIGINT, SIGTERM, SIGKILL, a lost node) can be rerun and compute only what is missing;
with ``[output] cache = "keep"`` it stays after a clean run too (up to ``cache_limit``,
the oldest entries removed first), so that a changed config recomputes only what it
changes.
The key hashes everything that changes the numbers (the inputs of the task, the
settings of the solvers, and the source of the code that computes them), so a changed
config or a changed solver invalidates only the tasks it changes.  Entries are written under a temporary name and
renamed into place, so an entry is either complete or absent.
"""

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

#: Bump when the layout of entries changes, to ignore old entries.
CACHE_FORMAT = 1


def cache_key(kind, settings, arrays):
    """Hex digest of a task: ``kind``, JSON-able ``settings`` and the bytes of ``arrays``."""
    digest = hashlib.sha256()
    header = {"cache_format": CACHE_FORMAT, "kind": kind, "settings": settings}
    digest.update(json.dumps(header, sort_keys=True, default=repr).encode())
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(f"|{name}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()[:32]


def cache_dir_for(output_path):
    """The cache folder of an output file: ``<output>.cache`` next to it."""
    output_path = Path(output_path)
    return output_path.with_name(output_path.name + ".cache")


class ChunkCache:
    """A folder of entries ``<kind>-<key>.nc``, each a dict of arrays and of strings."""

    def __init__(self, directory):
        self.directory = Path(directory)

    def path(self, kind, key):
        return self.directory / f"{kind}-{key}.nc"

    def has(self, kind, key):
        return self.path(kind, key).is_file()

    def save(self, kind, key, arrays, texts=None):
        """Store ``arrays`` (name -> ndarray) and ``texts`` (name -> str) atomically."""
        import netCDF4

        self.directory.mkdir(parents=True, exist_ok=True)
        final = self.path(kind, key)
        temp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
        with netCDF4.Dataset(temp, "w", format="NETCDF4") as ds:
            ds.setncattr("granflow_cache_format", CACHE_FORMAT)
            ds.setncattr("granflow_cache_key", key)
            for name, value in (texts or {}).items():
                ds.setncattr(f"text_{name}", str(value))
            for name, value in arrays.items():
                value = np.asarray(value)
                dims = []
                for size in value.shape:
                    dim = f"n{size}"
                    if dim not in ds.dimensions:
                        ds.createDimension(dim, size)
                    dims.append(dim)
                var = ds.createVariable(name, value.dtype, tuple(dims), fill_value=False)
                var.set_auto_mask(False)
                var[...] = value
        os.replace(temp, final)
        return final

    def load(self, kind, key):
        """``(arrays, texts)`` of an entry, or None if absent or unreadable (then deleted)."""
        import netCDF4

        path = self.path(kind, key)
        if not path.is_file():
            return None
        try:
            with netCDF4.Dataset(path, "r") as ds:
                if ds.getncattr("granflow_cache_key") != key:
                    raise ValueError("key mismatch")
                arrays = {}
                for name, var in ds.variables.items():
                    var.set_auto_mask(False)
                    arrays[name] = np.asarray(var[...])
                texts = {k[len("text_"):]: ds.getncattr(k) for k in ds.ncattrs()
                         if k.startswith("text_")}
            return arrays, texts
        except Exception:  # a damaged entry is recomputed, never trusted
            path.unlink(missing_ok=True)
            return None

    def entries(self):
        return sorted(self.directory.glob("*-*.nc")) if self.directory.is_dir() else []

    def nbytes(self):
        """Size of the entries [bytes]."""
        return sum(p.stat().st_size for p in self.entries())

    def prune(self, max_bytes):
        """Remove the oldest entries (by modification time) until at most ``max_bytes``
        remain; returns the number removed."""
        entries = sorted(self.entries(), key=lambda p: p.stat().st_mtime_ns, reverse=True)
        total, removed = 0, 0
        for path in entries:
            total += path.stat().st_size
            if total > max_bytes:
                path.unlink(missing_ok=True)
                removed += 1
        return removed

    def clear(self):
        """Remove the whole cache folder."""
        shutil.rmtree(self.directory, ignore_errors=True)
