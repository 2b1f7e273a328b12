"""Rectangular pieces of a contiguous block of a C-order flattened array.

A sweep task covers a contiguous block ``[start, stop)`` of the flattened point space;
NetCDF and HDF5 write hyperslabs.  :func:`flat_slabs` turns the one into the other, so
that a chunk's result is written in at most ``2 * ndim - 1`` rectangular writes.
"""

import math


def flat_slabs(start, stop, shape):
    """Split the flat index range ``[start, stop)`` of an array of ``shape`` into hyperslabs.

    Parameters
    ----------
    start, stop : int -- flat (C-order) index range, ``0 <= start <= stop <= prod(shape)``
    shape : tuple of int

    Returns
    -------
    list of (offset, slices) -- ``slices`` (a tuple of ``slice``, one per dimension) selects
        a rectangular block whose flattened elements are ``offset, offset + 1, ...`` of the
        range, counted from ``start``; the blocks cover the range in order, without overlap.
    """
    shape = tuple(int(n) for n in shape)
    total = math.prod(shape)
    if not 0 <= start <= stop <= total:
        raise ValueError(f"range [{start}, {stop}) outside the {total} elements of shape {shape}")
    out = []
    _split(start, stop, shape, (), 0, start, out)
    return out


def _split(start, stop, shape, prefix, base, origin, out):
    """Append the slabs of ``[start, stop)`` (relative to the sub-array ``prefix``)."""
    if start >= stop:
        return
    if not shape:
        out.append((base - origin, prefix))
        return
    inner = math.prod(shape[1:])
    first, first_rem = divmod(start, inner)
    last, last_rem = divmod(stop, inner)
    if first == last:  # the range stays inside one row of the leading dimension
        _split(first_rem, last_rem, shape[1:], prefix + (slice(first, first + 1),),
               base + first * inner, origin, out)
        return
    if first_rem:  # the partial leading row
        _split(first_rem, inner, shape[1:], prefix + (slice(first, first + 1),),
               base + first * inner, origin, out)
        first += 1
    if last > first:  # the whole rows in the middle: one slab
        out.append((base + first * inner - origin,
                    prefix + (slice(first, last),) + tuple(slice(0, n) for n in shape[1:])))
    if last_rem:  # the partial trailing row
        _split(0, last_rem, shape[1:], prefix + (slice(last, last + 1),),
               base + last * inner, origin, out)
