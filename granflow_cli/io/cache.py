"""Result cache: one small ``.npz`` file per finished task, keyed by a hash of its inputs.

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
CACHE_FORMAT = 2
#: Names inside an entry: arrays, texts, and the entry's format and key.
_ARRAY, _TEXT, _HEADER, _KEY = "a_", "t_", "_format", "_key"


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
    """A folder of entries ``<kind>-<key>.npz``, each a dict of arrays and of strings.

    An entry is numpy's own ``.npz`` (a zip of ``.npy`` arrays, read with
    ``allow_pickle=False``): 0.7 ms to save and 3 ms to load an entry of a numerical phi
    solve against 12 ms and 6 ms as a NetCDF file -- a (theta, l*) map of 600 solves saves
    1200 entries, and the single writer did little else.  The cache is granflow's own
    scratch, never a result: the result files are NetCDF/HDF5.
    """

    def __init__(self, directory):
        self.directory = Path(directory)

    def path(self, kind, key):
        return self.directory / f"{kind}-{key}.npz"

    def has(self, kind, key):
        return self.path(kind, key).is_file()

    def save(self, kind, key, arrays, texts=None):
        """Store ``arrays`` (name -> ndarray) and ``texts`` (name -> str) atomically."""
        self.directory.mkdir(parents=True, exist_ok=True)
        final = self.path(kind, key)
        temp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
        content = {_ARRAY + name: np.asarray(value) for name, value in arrays.items()}
        content.update({_TEXT + name: np.array(str(value)) for name, value in
                        (texts or {}).items()})
        content[_HEADER] = np.array([CACHE_FORMAT])
        content[_KEY] = np.array(key)
        with open(temp, "wb") as handle:
            np.savez(handle, **content)
        os.replace(temp, final)
        return final

    def load(self, kind, key):
        """``(arrays, texts)`` of an entry, or None if absent or unreadable (then deleted)."""
        path = self.path(kind, key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as entry:
                if int(entry[_HEADER][0]) != CACHE_FORMAT or str(entry[_KEY]) != key:
                    raise ValueError("another format or key")
                arrays = {n[len(_ARRAY):]: entry[n] for n in entry.files if n.startswith(_ARRAY)}
                texts = {n[len(_TEXT):]: str(entry[n]) for n in entry.files
                         if n.startswith(_TEXT)}
            return arrays, texts
        except Exception:  # a damaged entry is recomputed, never trusted
            path.unlink(missing_ok=True)
            return None

    def entries(self):
        return sorted(self.directory.glob("*-*.npz")) if self.directory.is_dir() else []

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
