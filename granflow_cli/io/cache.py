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
import io
import json
import os
import shutil
from pathlib import Path

import numpy as np

#: Bump when the layout of entries changes, to ignore old entries.
CACHE_FORMAT = 6
#: An entry's numeric arrays of one dtype above this many bytes (the dense phi solutions
#: of a block of entries: ~3 MB) are a raw ``.npy`` beside it, written part by part:
#: inside the ``.npz`` they were joined, copied into the zip and CRC'd, ~2 s of the
#: single writer's time on an 80 x 80 map.
RAW_ABOVE = 1 << 16
#: Names inside an entry: arrays that are not numbers, the numeric arrays packed one flat
#: array per dtype, and one JSON text with the entry's format, key, texts, blob names and
#: the index of the packed arrays.
_ARRAY, _PACKED, _META = "a_", "p_", "_meta"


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


def _packed(arrays):
    """The members of an entry for ``arrays``, the numeric ones grouped by dtype, and the
    index of the grouped ones: numeric arrays are stored as one flat array per dtype,
    indexed by (name, dtype, offset, shape), the others as members of their own.  An
    ``.npz`` member costs ~40 us to write: an entry of a numerical phi solve has 20
    arrays, most of them one number, and the texts, key and format were 5 members more
    (1.06 ms a save as 25 members, 0.68 ms with the arrays packed, 0.49 ms with the rest
    in one JSON member; measured on the same loaded 2-core machine).

    Returns (non-numeric members, {dtype: [flat arrays]}, index)."""
    groups, index, content = {}, [], {}
    for name, value in arrays.items():
        array = np.asarray(value)
        if array.dtype.kind not in "biuf":
            content[_ARRAY + name] = array
            continue
        parts = groups.setdefault(array.dtype.str, [0])
        index.append([name, array.dtype.str, parts[0], list(array.shape)])
        parts[0] += array.size
        parts.append(np.ascontiguousarray(array).ravel())
    return content, {dtype: parts[1:] for dtype, parts in groups.items()}, index


def _raw_name(dtype):
    """The name of the raw ``.npy`` beside an entry that holds its packed arrays of a
    dtype (:data:`RAW_ABOVE`)."""
    return _PACKED + np.dtype(dtype).name


def _write_npy(path, dtype, parts, shape=None):
    """A ``.npy`` of ``dtype`` at ``path``, its parts written one after the other (no
    copy to join them); 1-D unless ``shape`` (C order) is given."""
    size = sum(memoryview(part).nbytes for part in parts) // np.dtype(dtype).itemsize
    with open(path, "wb") as handle:
        np.lib.format.write_array_header_1_0(
            handle, {"descr": dtype, "fortran_order": False,
                     "shape": (size,) if shape is None else tuple(shape)})
        for part in parts:
            handle.write(part)


def _unpacked(packed, index):
    """The numeric arrays of an entry from its flat array per dtype (``packed``: dtype ->
    array; the inverse of :func:`_packed`)."""
    out = {}
    for name, dtype, offset, shape in index:
        size = int(np.prod(shape, dtype=np.int64))
        out[name] = packed[dtype][offset:offset + size].reshape(shape).copy()
    return out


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

    def _blob(self, kind, key, name):
        return self.directory / f"{kind}-{key}.{name}.npy"

    def save(self, kind, key, arrays, texts=None, blobs=None, stashed=()):
        """Store ``arrays`` (name -> ndarray), ``texts`` (name -> str) and ``blobs`` (name ->
        list of bytes, e.g. a profile's encoded storage chunks) atomically; ``stashed``:
        names of arrays the task wrote beside the entry itself (:meth:`stash`).

        A blob is its own ``.npy`` beside the entry (a 1-D uint8 array, its parts written
        one after the other): no copy to join them, and no zip CRC over megabytes (saving
        8 MiB of chunks inside the ``.npz`` took ~50 ms a task, most of a large sweep's
        writing).  So are the packed numeric arrays of a dtype above RAW_ABOVE bytes.  The
        ``.npz`` is renamed into place last, so it exists only when everything of the
        entry is complete.
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        final = self.path(kind, key)
        for name, parts in (blobs or {}).items():
            self._side_file(kind, key, name, "|u1", parts)
        temp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
        content, groups, index = _packed(arrays)
        raw = []
        for dtype, parts in groups.items():
            if sum(part.nbytes for part in parts) > RAW_ABOVE:
                self._side_file(kind, key, _raw_name(dtype), dtype, parts)
                raw.append(dtype)
            else:
                content[_PACKED + dtype] = np.concatenate(parts)
        content[_META] = np.array(json.dumps({
            "format": CACHE_FORMAT, "key": key, "index": index, "blobs": sorted(blobs or {}),
            "raw": raw, "stashed": sorted(stashed),
            "texts": {name: str(value) for name, value in (texts or {}).items()}}))
        # zipfile seeks back over each member's header: in a real file every seek is a
        # flush and a system call (an entry of 21 small arrays, with the rename: 1.06-1.26
        # ms written to the file, 0.82-1.00 ms built in memory and written at once)
        buffer = io.BytesIO()
        np.savez(buffer, **content)
        with open(temp, "wb") as handle:
            handle.write(buffer.getbuffer())
        os.replace(temp, final)
        return final

    def stash(self, kind, key, name, array):
        """Write ``array`` beside the entry ``(kind, key)`` before the entry exists: run in
        the task, by a worker that shares this folder, so that the array does not travel
        to the single writer (the dense phi solutions of a block: ~1.3 MB of a 64-entry
        task, 7 % of the 80 x 80 map's parallel phase on 2 processes).  The entry, saved
        later with ``stashed=[name, ...]``, reads it back; an entry whose stashed array is
        missing (a worker on another file system) is recomputed."""
        self.directory.mkdir(parents=True, exist_ok=True)
        array = np.ascontiguousarray(array)
        self._side_file(kind, key, name, array.dtype.str, [array.ravel()], array.shape)

    def _side_file(self, kind, key, name, dtype, parts, shape=None):
        """A ``.npy`` beside the entry (:func:`_write_npy`), atomically: written under a
        unique temporary name (a worker on another host may write beside this process)
        and renamed."""
        import uuid

        blob = self._blob(kind, key, name)
        temp = blob.with_name(f".{blob.name}.{uuid.uuid4().hex}.tmp")
        _write_npy(temp, dtype, parts, shape)
        os.replace(temp, blob)

    def load(self, kind, key):
        """``(arrays, texts)`` of an entry (its blobs among the arrays, as uint8 arrays), or
        None if absent or unreadable (then deleted)."""
        path = self.path(kind, key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as entry:
                meta = json.loads(str(entry[_META]))
                if meta["format"] != CACHE_FORMAT or meta["key"] != key:
                    raise ValueError("another format or key")
                arrays = {n[len(_ARRAY):]: entry[n] for n in entry.files if n.startswith(_ARRAY)}
                packed = {dtype[len(_PACKED):]: entry[dtype] for dtype in entry.files
                          if dtype.startswith(_PACKED)}
                for dtype in meta["raw"]:
                    packed[dtype] = np.load(self._blob(kind, key, _raw_name(dtype)),
                                            allow_pickle=False)
                arrays.update(_unpacked(packed, meta["index"]))
                texts = meta["texts"]
                blobs = meta["blobs"]
            for name in blobs + meta["stashed"]:
                arrays[name] = np.load(self._blob(kind, key, name), allow_pickle=False)
            return arrays, texts
        except Exception:  # a damaged entry is recomputed, never trusted
            self._remove(path)
            return None

    def _remove(self, path):
        path.unlink(missing_ok=True)
        for blob in path.parent.glob(path.stem + ".*.npy"):
            blob.unlink(missing_ok=True)

    def entries(self):
        return sorted(self.directory.glob("*-*.npz")) if self.directory.is_dir() else []

    def entry_size(self, path):
        """Size of the entry at ``path``, its blobs included [bytes]."""
        return path.stat().st_size + sum(b.stat().st_size
                                         for b in path.parent.glob(path.stem + ".*.npy"))

    def nbytes(self):
        """Size of the entries, their blobs included [bytes]."""
        return sum(self.entry_size(p) for p in self.entries())

    def prune(self, max_bytes):
        """Remove the oldest entries (by modification time) until at most ``max_bytes``
        remain; returns the number removed."""
        entries = sorted(self.entries(), key=lambda p: p.stat().st_mtime_ns, reverse=True)
        total, removed = 0, 0
        for path in entries:
            total += self.entry_size(path)
            if total > max_bytes:
                self._remove(path)
                removed += 1
        return removed

    def clear(self):
        """Remove the whole cache folder."""
        shutil.rmtree(self.directory, ignore_errors=True)
