"""The ``messages`` attribute of a flag variable: the text of its entries, one line each,
``theta = 22, l = 0.01: <text>`` (the entry's coordinates, then its text).

Text is an attribute, never a string variable: cdo skips those ("Unsupported data type")
and CF checkers flag them.  The attribute has one of two forms, read alike:

* dense: a line for every entry, in C order of the flag's dims (a small kind's solver
  messages, the failed tasks), read by position;
* sparse: a line only for the entries that have a text, in C order (why a point of a
  range kind is not_resolved: a line per point of a 1e6-point sweep would be megabytes of
  nothing), read by the coordinates each line names.

A dense attribute has as many lines as the flag has entries; a sparse one fewer (or as
many, when every entry has a text: then both readings agree).
"""

import numpy as np

#: Between an entry's coordinates and its text.
_SEPARATOR = ": "


def axis_labels(values):
    """How a line names each value of a coordinate: 10 significant digits, or every digit
    of the float where two values agree to 10 (so that a line names one entry only)."""
    values = np.asarray(values, dtype=np.float64).ravel()
    labels = [f"{float(v):.10g}" for v in values]
    if len(set(labels)) < len(labels):
        labels = [repr(float(v)) for v in values]
    return labels


def _one_line(text):
    """A text on one line: a newline inside it would start another entry's line."""
    return " ".join(str(text).split())


def _line(dims, labels, index, text):
    where = ", ".join(f"{d} = {axis[i]}" for d, axis, i in zip(dims, labels, index))
    return f"{where}{_SEPARATOR}{_one_line(text)}"


def dense_lines(dims, coords, values):
    """The dense attribute: a line for every entry of ``values`` (an array over ``dims``,
    whose coordinates are ``coords``, one 1-D array per dim), in C order."""
    labels = [axis_labels(c) for c in coords]
    return "\n".join(_line(dims, labels, index, values[index])
                     for index in np.ndindex(values.shape))


def sparse_lines(dims, coords, flat, texts):
    """The sparse attribute: a line for each entry at C-order flat index ``flat[i]`` of the
    index over ``dims`` (coordinates ``coords``) with text ``texts[i]``, in C order of the
    flat index; None without any (no attribute)."""
    flat = np.asarray(flat, dtype=np.int64)
    if not flat.size:
        return None
    order = np.argsort(flat, kind="stable")
    labels = [axis_labels(c) for c in coords]
    shape = tuple(len(c) for c in coords)
    indices = np.unravel_index(flat[order], shape)
    return "\n".join(_line(dims, labels, index, texts[i])
                     for i, index in zip(order.tolist(), zip(*(a.tolist() for a in indices))))


def coords_of(ds, dims):
    """The coordinates :func:`entry_lines` reads a flag's lines by, from an xarray Dataset
    ``ds``: a 1-D array per dim, a dim's indices where it has no coordinate variable."""
    return [np.asarray(ds[d].values) if d in ds.coords else np.arange(ds.sizes[d])
            for d in dims]


def entry_lines(text, dims, coords):
    """``[(flat index, line), ...]`` of a ``messages`` attribute of a flag over ``dims``
    (``coords``: a 1-D array per dim; a dim without a coordinate variable, its indices),
    whichever form it has."""
    lines = str(text).split("\n")
    shape = tuple(len(c) for c in coords)
    if len(lines) == int(np.prod(shape)):  # dense (or sparse with every entry): by position
        return list(enumerate(lines))
    position = [{label: i for i, label in enumerate(axis_labels(c))} for c in coords]
    out = []
    for line in lines:
        where = line.split(_SEPARATOR, 1)[0]
        try:
            named = dict(part.split(" = ", 1) for part in where.split(", "))
            index = tuple(by_label[named[d]] for d, by_label in zip(dims, position))
        except (KeyError, ValueError):
            raise ValueError(f"a line of a messages attribute over ({', '.join(dims)}) names "
                             f"no entry of it: {line!r}") from None
        out.append((int(np.ravel_multi_index(index, shape)), line))
    return out


def text_of(line):
    """The text of a line, without the coordinates that name its entry."""
    return line.split(_SEPARATOR, 1)[1] if _SEPARATOR in line else line
