"""What a result file holds, as plain data: dimensions, coordinates, variables, attributes.

The sweep layer builds a :class:`FileSchema` from a plan; the writers in
:mod:`granflow_cli.io.writer` create the same file from it in NetCDF and in HDF5.  The
variable attributes come from :mod:`granflow_cli.glossary`, plus the CF flag attributes
for status variables.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from granflow_cli import glossary

#: Filter pipelines every NetCDF-4 and HDF5 reader has without plugins: name ->
#: (shuffle, zlib level or None).  Measured on the profiles u of a sweep (4096 points,
#: n_y = 201; ``python -m granflow_cli.bench.engine --case codecs``, docs/report.md
#: benchmark rows `codecs`): shuffle + zlib 1 shrinks them 1.34x at 28.7 us per point,
#: zlib 1 alone 1.08x at 46.1 us, no filter 1x at 0.14 us -- while C and u themselves
#: cost 42 us per point (row `analytic 120000 pts`, synchronous).
COMPRESSIONS = {"none": (False, None), "zlib1": (False, 1), "zlib4": (False, 4),
                "zlib9": (False, 9), "shuffle+zlib1": (True, 1), "shuffle+zlib4": (True, 4),
                "shuffle+zlib9": (True, 9)}
#: The default of the per-point profiles of a sweep (most of its bytes and, compressed,
#: most of its time) and of everything else (small, compressed well).
DEFAULT_PROFILE_COMPRESSION = "none"
DEFAULT_COMPRESSION = "shuffle+zlib1"

#: numpy dtype per schema dtype name; "str" is a variable-length string.
DTYPES = {"f8": np.float64, "i1": np.int8, "i4": np.int32, "i8": np.int64, "str": str}


@dataclass(frozen=True)
class VariableSpec:
    """One variable of a result file."""

    name: str
    dims: tuple
    dtype: str = "f8"
    attrs: dict = field(default_factory=dict)   #: beyond the glossary's (e.g. CF flags)
    #: HDF5 storage chunk shape; None: :func:`storage_chunks` picks one.
    chunks: tuple | None = None
    #: filters: one of :data:`COMPRESSIONS`; None: the writer's default (shuffle + zlib 1)
    compression: str | None = None

    @property
    def itemsize(self):
        return 8 if self.dtype == "str" else np.dtype(DTYPES[self.dtype]).itemsize

    def all_attrs(self):
        """Glossary attributes, then the extra ones (which win)."""
        out = glossary.attrs(self.name)
        out.update(self.attrs)
        return out


@dataclass(frozen=True)
class FileSchema:
    """Dimensions (name -> size), 1-D coordinate values, variables, global attributes."""

    dims: dict
    coords: dict
    variables: tuple
    attrs: dict = field(default_factory=dict)

    def variable(self, name):
        for spec in self.variables:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def shape(self, spec):
        return tuple(self.dims[d] for d in spec.dims)

    def chunks(self, spec):
        """The HDF5 storage chunk shape of ``spec``: its own, or :func:`storage_chunks`'s;
        None for a scalar."""
        shape = self.shape(spec)
        return (spec.chunks or storage_chunks(shape, spec.itemsize)) if shape else None

    def nbytes(self):
        """Uncompressed size of all coordinates and variables [bytes]."""
        total = sum(np.asarray(v).nbytes for v in self.coords.values())
        for spec in self.variables:
            total += math.prod(self.shape(spec)) * spec.itemsize
        return total


def flag_attrs(values, meanings):
    """CF flag attributes of a status variable: ``flag_values``, ``flag_meanings``."""
    return {"flag_values": np.asarray(values, dtype=np.int8), "flag_meanings": " ".join(meanings)}


def storage_chunks(shape, itemsize, target_bytes=1 << 20):
    """HDF5 chunk shape of about ``target_bytes``: whole trailing dimensions first.

    The trailing dimension of a profile variable is y, and a task writes whole profiles of
    consecutive points, so chunks that span the trailing axes keep each write within few
    chunks.
    """
    if not shape:
        return None
    chunks = [1] * len(shape)
    budget = max(1, target_bytes // itemsize)
    for axis in range(len(shape) - 1, -1, -1):
        size = max(1, shape[axis])
        take = min(size, max(1, budget))
        chunks[axis] = take
        budget //= take
        if take < size:
            break
    return tuple(chunks)


def aligned_point_chunks(point_shape, bytes_per_point, target_bytes=1 << 20, divides=None):
    """Storage chunks of per-point variables that tile the flattened point space in blocks.

    A task writes the flat point range ``[start, stop)`` (C order).  If the storage chunks
    along the point dims have the shape ``(1, ..., 1, c, n_{j+1}, ..., n_last)`` and every
    chunk covers a contiguous block of ``P = c * n_{j+1} * ... * n_last`` flat points
    (true when ``c`` divides ``n_j``, or ``j`` is the first dim), then a task whose
    ``start`` and ``stop`` are multiples of ``P`` writes whole chunks only: no chunk is
    compressed, read back and recompressed because two tasks share it.

    Parameters
    ----------
    point_shape : tuple of int -- the point dims' sizes
    bytes_per_point : int -- bytes of the largest per-point variable at one point (a
        profile: ``8 * n_y``)
    target_bytes : int -- largest storage chunk of that variable
    divides : int or None -- ``P`` must divide this (a task size given by the user)

    Returns
    -------
    (chunk, P) -- ``chunk`` the shape over the point dims and ``P`` its flat size, the
        largest such block within ``target_bytes``; ``(None, 0)`` when the best block is
        under 1/8 of the target (a prime-sized axis): then no aligned layout is worth it.
    """
    shape = tuple(int(n) for n in point_shape)
    if not shape or min(shape) < 1:
        return None, 0
    cap = max(1, target_bytes // max(1, bytes_per_point))
    best = (0, None)
    for j in range(len(shape) - 1, -1, -1):
        inner = math.prod(shape[j + 1:])
        if inner > cap:
            break
        limit = min(shape[j], cap // inner)
        if j == 0:  # chunks along the first dim tile the flat space for any c
            candidates = range(limit, 0, -1)
        else:
            candidates = (c for c in range(limit, 0, -1) if shape[j] % c == 0)
        for c in candidates:
            points = c * inner
            if divides is not None and divides % points:
                continue
            if points > best[0]:
                best = (points, (1,) * j + (c,) + shape[j + 1:])
            break
    points, chunk = best
    if chunk is None or points * 8 < min(cap, math.prod(shape)):
        return None, 0
    return chunk, points
