"""What each figure needs from a result file, checked before anything is drawn.

A figure asked of a file that does not hold its axes (``--figure C`` on a phi-only file,
say) is a user error: :class:`FigureDataError`, one line, exit status 2 from the CLI.
"""

import numpy as np

from granflow_cli.io.errors import UserError
from granflow_cli.model.status import Status, is_usable


class FigureDataError(UserError):
    """The result file lacks a dimension or variable the requested figure is drawn from."""


def require(ds, figure, dims=(), variables=(), hint=""):
    """Raise :class:`FigureDataError` unless ``ds`` has every dim and variable named."""
    missing = [f"dimension {d!r}" for d in dims if d not in ds.dims]
    missing += [f"variable {v!r}" for v in variables if v not in ds.variables]
    if missing:
        have = ", ".join(f"{d}({ds.sizes[d]})" for d in ds.dims) or "none"
        more = f"; {hint}" if hint else ""
        raise FigureDataError("--figure", figure,
                              f"the file has no {' and no '.join(missing)} (its dimensions: "
                              f"{have}){more}")


def numeric_attrs(ds, figure, names, hint=""):
    """``{name: float}`` of the global attributes ``names`` of ``ds`` (the numbers a
    figure draws from); :class:`FigureDataError` naming the missing ones, rather than a
    figure drawn with defaults."""
    missing = [n for n in names if n not in ds.attrs]
    if missing:
        more = f"; {hint}" if hint else ""
        raise FigureDataError("--figure", figure,
                              f"the file has no {', '.join(missing)} attribute"
                              f"{'s' if len(missing) > 1 else ''}: it was written by an older "
                              f"granflow, or without them; rerun its sweep{more}")
    return {n: float(np.asarray(ds.attrs[n]).ravel()[0]) for n in names}


def require_any(ds, figure, variables, hint=""):
    """Raise :class:`FigureDataError` unless ``ds`` has at least one of ``variables``."""
    if any(v in ds.variables for v in variables):
        return
    have = ", ".join(f"{d}({ds.sizes[d]})" for d in ds.dims) or "none"
    more = f"; {hint}" if hint else ""
    missing = " and no ".join(f"variable {v!r}" for v in variables)
    raise FigureDataError("--figure", figure,
                          f"the file has no {missing} (its dimensions: {have}){more}")


def require_profiles(ds, figure):
    """Raise :class:`FigureDataError` if ``ds`` has fewer than two heights ``y`` (a
    selection ``--sel y=0.5`` of a profile figure would draw nothing)."""
    if ds.sizes.get("y", 0) < 2:
        raise FigureDataError("--figure", figure,
                              f"draws profiles over y and the file (after any --sel) has "
                              f"{ds.sizes.get('y', 0)} value of y; keep a range, e.g. "
                              f"--sel y=0.5:1")


def usable_mask(ds, status_name):
    """Boolean array of points with a number (valid or valid but ill-conditioned).

    Without the status variable every finite value counts (a file written without flags
    cannot say more).
    """
    if status_name not in ds:
        return None
    return np.asarray(is_usable(ds[status_name].values))


def status_words(codes):
    """Distinct status names of ``codes`` (for notes on what was left out)."""
    names = sorted({Status(int(c)).name.lower() for c in np.ravel(codes)})
    return ", ".join(names)

