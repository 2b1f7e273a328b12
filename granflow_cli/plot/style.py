"""Figure style shared by every granflow figure: print sizes, fonts, the figure factory.

The figures are built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``: no global figure manager and no GUI backend is involved, so the plotting
functions run the same in a command, a test or a notebook.  The commands still select the
Agg backend (``matplotlib.use("Agg")``) before they import this package.
"""

import contextlib
import functools

import matplotlib as mpl
from matplotlib.figure import Figure

#: Width of one printed text column of a journal page [inch].
TEXT_WIDTH = 6.5

#: Font sizes for print: 9 pt labels read well at 6.5 in width.
RC = {
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 1.4,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "legend.frameon": False,
    "savefig.dpi": 200,
    "mathtext.fontset": "dejavusans",
    # the same ids in every run: an .svg of the same figure is the same file
    "svg.hashsalt": "granflow",
}


def styled(function):
    """Run a figure function inside the granflow rc context (fonts are fixed at creation)."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with mpl.rc_context(RC):
            return function(*args, **kwargs)

    return wrapper


def new_figure(ncols=1, nrows=1, width=TEXT_WIDTH, height=2.8, **subplot_kw):
    """A constrained-layout Figure and its axes (an array when there is more than one)."""
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=True, **subplot_kw)
    return fig, axes


def save_figure(fig, path):
    """Write ``fig`` to ``path``; the format follows the suffix (.png, .pdf or .svg)."""
    # no creation date in .svg and .pdf: the same figure is the same file
    suffix = str(path).lower().rsplit(".", 1)[-1]
    metadata = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(suffix)
    with mpl.rc_context(RC), contextlib.suppress(AttributeError):
        fig.savefig(path, metadata=metadata)
    return path


def panel_label(ax, text):
    """``(a)``, ``(b)`` ... in the upper-left corner, outside the data."""
    ax.set_title(text, loc="left", fontweight="bold")
