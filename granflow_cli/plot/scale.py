"""Figures that scale past a few curves: distinct colours and a legend for a few values,
a colour scale (colour bar) beyond, evenly spaced subsets, and many curves drawn at once.

The rule of every figure: at most :data:`MAX_LEGEND` values of an axis get a colour and a
legend entry of their own; more get a colour map (viridis) and a colour bar, and their
curves are drawn as one :class:`~matplotlib.collections.LineCollection` per axes (2000
``ax.plot`` calls and their legend took 40 s; one collection takes milliseconds).
"""

import numpy as np
from matplotlib import cm, colors
from matplotlib.collections import LineCollection

from .labels import distinct

#: Most values of an axis given a colour of their own and a legend entry.
MAX_LEGEND = 8


def evenly_spaced(n, most):
    """Indices ``0 .. n-1``, or ``most`` of them evenly spaced (first and last kept)."""
    if n <= most:
        return list(range(n))
    return sorted({int(round(i)) for i in np.linspace(0, n - 1, most)})


class ColourScale:
    """The colour of each value of one axis.

    ``len(values) <= max_legend``: the property cycle's colours (``C0``, ``C1``, ...) and
    :attr:`labels` for a legend; :attr:`mappable` is None.  Beyond: viridis over the
    values (log-spaced if they span more than a decade of one sign) and a
    :attr:`mappable` for :func:`colorbar`.
    """

    def __init__(self, values, max_legend=MAX_LEGEND, log=None):
        self.values = np.asarray(values, float)
        self.labels = distinct(self.values)
        if self.values.size <= max_legend:
            self.mappable = None
            self.colors = [f"C{k % 10}" for k in range(self.values.size)]
            self.negated = False
            return
        finite = self.values[np.isfinite(self.values)]
        self.negated = bool(finite.size and np.all(finite < 0))
        shown = -self.values if self.negated else self.values
        low, high = (np.nanmin(shown), np.nanmax(shown)) if finite.size else (0.0, 1.0)
        if log is None:
            log = low > 0 and high / low > 10.0
        if high == low:
            low, high = low - 0.5, high + 0.5
        norm = colors.LogNorm(low, high) if log else colors.Normalize(low, high)
        self.mappable = cm.ScalarMappable(norm=norm, cmap="viridis")
        self.colors = [self.mappable.to_rgba(v) for v in shown]

    @property
    def is_legend(self):
        return self.mappable is None


def colorbar(fig, scale, axes, label, location="right"):
    """A colour bar of ``scale`` beside ``axes``; the label says ``-x`` for negated values."""
    bar = fig.colorbar(scale.mappable, ax=axes, location=location, shrink=0.85, aspect=30,
                       pad=0.02)
    bar.set_label((r"$-$" if scale.negated else "") + label, fontsize=8)
    bar.ax.tick_params(labelsize=7)
    return bar


def draw_curves(ax, curves, curve_colors, linewidth=1.0, **kwargs):
    """Draw ``curves`` (a list of ``(x, y)`` arrays) as one LineCollection; returns it.

    Curves with fewer than two points are skipped.  The data limits are updated (the
    axes' scales must be set before, so that a log axis autoscales in log).
    """
    segments, kept = [], []
    for (x, y), color in zip(curves, curve_colors):
        x, y = np.asarray(x, float), np.asarray(y, float)
        if x.size >= 2:
            segments.append(np.column_stack([x, y]))
            kept.append(color)
    collection = LineCollection(segments, colors=kept, linewidths=linewidth, **kwargs)
    ax.add_collection(collection)
    if segments:
        ax.update_datalim(np.concatenate(segments))
        ax.autoscale_view()
    return collection
