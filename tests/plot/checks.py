"""What a reader checks on any figure: nothing past the edge, short legends, labelled axes."""

from matplotlib.backends.backend_agg import FigureCanvasAgg

#: Most entries of any legend of any figure (the ratios' or eta's 8 colours, plus the
#: marker of ill-conditioned points).
MAX_LEGEND_ENTRIES = 9


def drawn(fig):
    """Draw ``fig`` on an Agg canvas; returns the renderer (text sizes are known after)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def assert_inside_the_figure(fig, what=""):
    """Everything drawn (texts, tick labels, legends, colour bars) lies inside the figure."""
    renderer = drawn(fig)
    box = fig.get_tightbbox(renderer)  # [inch]
    width, height = fig.get_size_inches()
    tolerance = 1 / fig.dpi  # a pixel
    assert box.x0 >= -tolerance and box.y0 >= -tolerance, (what, box)
    assert box.x1 <= width + tolerance and box.y1 <= height + tolerance, \
        (what, box, width, height)


def legends(fig):
    """Every legend of ``fig``: the figure's and the axes'."""
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes
                                if ax.get_legend() is not None]


def legend_texts(legend):
    return [t.get_text() for t in legend.get_texts()]


def colorbars(fig):
    return [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]


def panels(fig):
    """The visible data axes (not colour bars)."""
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]


def curves(ax):
    """Every curve drawn on ``ax`` as ``(x, y)``: Line2D lines in data coordinates (not
    markers-only ones, nor reference lines such as ``axhline``) and the segments of line
    collections."""
    out = []
    for line in ax.get_lines():
        if line.get_linestyle() in ("None", "none", "") or line.get_transform() != ax.transData:
            continue
        out.append((line.get_xdata(), line.get_ydata()))
    from matplotlib.collections import LineCollection

    for collection in ax.collections:
        if isinstance(collection, LineCollection):
            out += [(seg[:, 0], seg[:, 1]) for seg in collection.get_segments()]
    return out
