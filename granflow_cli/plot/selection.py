"""``--sel DIM=VALUES``: restrict a result file to nearest values of its dimensions.

The spelling follows xarray's ``ds.sel(theta=25, method="nearest")``:

* ``theta=25`` -- the file's theta value nearest to 25 (the first of two equally near);
* ``eta=3,7.3`` -- the nearest value to each (duplicates kept once, in the file's order);
* ``ratio=-10:-0.1`` -- every value between the two (inclusive, either order).

Every dimension of the file can be selected (``theta`` or ``y_m``, ``eta``, ``ratio``,
``y``).  The selected dimensions stay dimensions (of length 1 for one value), so every
figure draws from the selection as from a smaller file.  Mistakes are
:class:`~granflow_cli.io.errors.UserError` on ``--sel``: one line naming the fix.  This
module does not import matplotlib.
"""

import difflib
import math

import numpy as np

from granflow_cli.io.errors import UserError

KEY = "--sel"
EXAMPLE = "e.g. --sel theta=25 --sel eta=3,7.3 or --sel ratio=-10:-0.1"


def parse_selection(texts):
    """``["theta=25", "eta=3,7.3"]`` -> ``{"theta": [25.0], "eta": [3.0, 7.3]}``.

    A range ``LOW:HIGH`` is kept as the tuple ``(low, high)``.  Raises
    :class:`UserError` for a text without ``=``, a value that is not a number, or a
    dimension given twice.
    """
    selection = {}
    for text in texts:
        dim, sep, values = str(text).partition("=")
        dim, values = dim.strip(), values.strip()
        if not sep or not dim or not values:
            raise UserError(KEY, text, f"must be DIM=VALUE[,VALUE...] or DIM=LOW:HIGH; "
                                       f"{EXAMPLE}")
        if dim in selection:
            raise UserError(KEY, text, f"{dim} is selected twice; give all its values in "
                                       f"one --sel, e.g. --sel {dim}=3,7.3")
        if ":" in values:
            parts = values.split(":")
            if len(parts) != 2:
                raise UserError(KEY, text, f"a range is LOW:HIGH with two numbers, e.g. "
                                           f"--sel {dim}=20:30")
            selection[dim] = tuple(_number(text, dim, p) for p in parts)
        else:
            selection[dim] = [_number(text, dim, v) for v in values.split(",")]
    return selection


def _number(text, dim, value):
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not math.isfinite(number):
        raise UserError(KEY, text, f"{value.strip()!r} is not a number; values are numbers "
                                   f"in the file's units, e.g. --sel {dim}=25 or "
                                   f"--sel {dim}=3,7.3")
    return number


def select(ds, selection):
    """``ds`` restricted to ``selection`` (from :func:`parse_selection`), and notes.

    Returns ``(dataset, notes)``; ``notes`` says, one line per dimension, where the value
    used is not the value asked for (``theta = 25.26 (nearest to 25)``).  Values outside
    the file's range by more than half a step, a range holding none of the file's values
    and a name that is not a dimension of the file raise :class:`UserError`.
    """
    notes = []
    for dim, wanted in selection.items():
        _check_dimension(ds, dim, _text(dim, wanted))
        values = np.asarray(ds[dim].values, float)
        if isinstance(wanted, tuple):
            low, high = sorted(wanted)
            picked = np.flatnonzero((values >= low) & (values <= high))
            if picked.size == 0:
                raise UserError(KEY, _text(dim, wanted),
                                f"no {dim} value of the file lies in {_g(low)} .. "
                                f"{_g(high)}; the file's {dim}: {_range(values)}")
        else:
            picked, moved = [], []
            for value in wanted:
                index = _nearest(dim, values, value)
                if index not in picked:
                    picked.append(index)
                if not math.isclose(values[index], value, rel_tol=1e-9, abs_tol=1e-12):
                    moved.append(f"{_g(values[index])} (nearest to {_g(value)})")
            picked = np.sort(np.asarray(picked, int))
            if moved:
                notes.append(f"{dim} = " + ", ".join(moved))
        ds = ds.isel({dim: picked})
    return ds, notes


def _text(dim, wanted):
    """The ``--sel`` text of a parsed selection, for messages."""
    if isinstance(wanted, tuple):
        return f"{dim}={_g(wanted[0])}:{_g(wanted[1])}"
    return f"{dim}=" + ",".join(_g(v) for v in wanted)


def _check_dimension(ds, dim, text):
    if dim in ds.dims and dim in ds.coords:
        return
    # the axes a value can be picked on: dimensions with coordinates (not, say, an
    # index of task errors)
    axes = [d for d in ds.dims if d in ds.coords]
    have = ", ".join(f"{d}({ds.sizes[d]})" for d in axes) or "none"
    if dim in ds.variables and ds[dim].dims:
        along = ds[dim].dims
        example = _g(ds[along[0]].values[0]) if along[0] in ds.coords else "25"
        raise UserError(KEY, text, f"{dim} is not a dimension of this file; it varies along "
                                  f"{', '.join(along)}: select {along[0]} instead, e.g. "
                                  f"--sel {along[0]}={example}")
    other = {"theta": "y_m", "y_m": "theta"}.get(dim)
    if other in axes:  # the two ways of posing the first axis
        raise UserError(KEY, text, f"this file is swept over {other}, not {dim} (its "
                                   f"dimensions: {have}); e.g. --sel {other}="
                                   f"{_g(ds[other].values[0])}")
    close = difflib.get_close_matches(dim, list(map(str, axes)), n=1, cutoff=0.8)
    hint = f"did you mean {close[0]}? " if close else ""
    raise UserError(KEY, text, f"the file has no dimension {dim!r} ({hint}its dimensions: "
                              f"{have}); {EXAMPLE}")


def _nearest(dim, values, value):
    """Index of the value nearest to ``value``; refused beyond half a step off the ends."""
    finite = np.isfinite(values)
    if not np.any(finite):
        raise UserError(KEY, f"{dim}={_g(value)}", f"the file's {dim} has no values")
    low, high = values[finite].min(), values[finite].max()
    step = (high - low) / (finite.sum() - 1) if finite.sum() > 1 else 0.0
    margin = 0.5 * step + 1e-9 * max(abs(low), abs(high), 1.0)
    if not low - margin <= value <= high + margin:
        raise UserError(KEY, f"{dim}={_g(value)}", f"outside the file's {dim}: "
                                                   f"{_range(values)}")
    return int(np.nanargmin(np.abs(values - value)))


def _range(values):
    finite = values[np.isfinite(values)]
    if finite.size == 1:
        return f"{_g(finite[0])} only"
    if finite.size <= 6:
        return ", ".join(_g(v) for v in finite)
    return f"{_g(finite.min())} .. {_g(finite.max())} ({finite.size} values)"


def _g(value):
    return f"{float(value):.6g}"
