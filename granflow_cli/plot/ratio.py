"""The paper's figure 6: the ratio gamma_b/gamma_s' against C for several eta and y_m.

A file with a few curves (at most :data:`MAX_SINGLE_CURVES` pairs of (y_m or theta, eta),
such as configs/fig6_C.toml's 2 x 3) gives the paper's figure: one axes, a colour per eta,
a line style per y_m, one legend.  A larger file gives small multiples: one panel per
value of the first axis (at most :data:`MAX_ROWS` x :data:`MAX_COLS`, evenly spaced
beyond), eta coloured alike in every panel -- with a legend for a few values, a colour
scale beyond, and at most :data:`MAX_CURVES_PER_PANEL` evenly spaced eta per panel, all
drawn as one collection.  The title says what was thinned out.
"""

import numpy as np
from matplotlib.lines import Line2D

from granflow_cli.model.status import Status

from .data import require, usable_mask
from .labels import distinct, name_value, symbol
from .scale import ColourScale, colorbar, draw_curves, evenly_spaced
from .style import TEXT_WIDTH, new_figure, styled

_STYLES = ("-", "--", ":", "-.")
_MARKERS = ("o", "s", "^", "D")
#: Most curves in the single-axes figure (the paper's has 6).
MAX_SINGLE_CURVES = 8
#: Most panels of the small multiples along each side.
MAX_ROWS = 4
MAX_COLS = 3
#: Most eta curves in one panel; more are thinned to evenly spaced values.
MAX_CURVES_PER_PANEL = 24

_X_LABEL = r"inner-velocity constant $C$ [-]"
_Y_LABEL = r"$-\dot\gamma^*_b / \dot\gamma^{*\prime}_s$ [-]"


@styled
def figure_c(ds):
    """Figure 6 of the paper: ``-gamma_b/gamma_s'`` (log axis) against C.

    With at most :data:`MAX_SINGLE_CURVES` curves: one colour per eta, one line style per
    y_m (or theta, if that is the file's first axis), one legend.  With more: one panel
    per value of the first axis, eta coloured alike in every panel (a colour scale for
    more than 8 values).  The ratio is negative for physical profiles, so its magnitude
    is drawn on a log axis.  Points flagged ``no_root`` (ratio between the small-C limit
    R0 and 0) and any other unusable status are left out and counted in the title;
    ``valid_ill_conditioned`` points are drawn and marked with a cross.

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` with ``eta`` and ``ratio`` axes (e.g.
        configs/fig6_C.toml)

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "C", dims=("eta", "ratio"), variables=("C",),
            hint="the C figure needs eta and ratio in [sweep] (e.g. configs/fig6_C.toml)")
    curves = _Curves(ds)
    if curves.firsts.size * curves.etas.size <= MAX_SINGLE_CURVES:
        return _single(curves)
    return _panels(curves)


class _Curves:
    """C, the drawn mask and the ill-conditioned mask as (first, eta, ratio) arrays."""

    def __init__(self, ds):
        first = "y_m" if "y_m" in ds["C"].dims else "theta"
        if first not in ds["C"].dims:  # theta a scalar (or absent): a first axis of one
            ds = ds.expand_dims(first) if first in ds.coords else \
                ds.expand_dims({first: [np.nan]})
        self.first = first
        self.C = np.asarray(ds["C"].transpose(first, "eta", "ratio").values, float)
        self.ratio = np.asarray(ds["ratio"].values, float)
        self.firsts = np.asarray(ds[first].values, float)
        self.etas = np.asarray(ds["eta"].values, float)
        positive = self.ratio > 0
        self.keep = np.isfinite(self.C) & ~positive
        self.ill = np.zeros(self.C.shape, bool)
        if usable_mask(ds, "status") is not None:
            status = np.asarray(ds["status"].transpose(first, "eta", "ratio").values)
            self.keep &= (status == Status.VALID) | (status == Status.VALID_ILL_CONDITIONED)
            self.ill = self.keep & (status == Status.VALID_ILL_CONDITIONED)
        self.n_dropped = int(np.count_nonzero(~self.keep))
        #: a single ratio (--sel ratio=-1, say) gives points, not curves
        self.marker = "o" if self.ratio.size == 1 else None
        self.any_positive = bool(np.any(positive))
        # y_m of each theta, for the panel titles of a theta file
        self.y_m = None
        if first == "theta" and "y_m" in ds and ds["y_m"].dims == ("theta",):
            self.y_m = np.asarray(ds["y_m"].values, float)

    def curve(self, i, j):
        """``(C, -ratio)`` of the drawn points of (first i, eta j)."""
        keep = self.keep[i, j]
        return self.C[i, j][keep], -self.ratio[keep]

    def crosses(self, i, j):
        ill = self.ill[i, j]
        return self.C[i, j][ill], -self.ratio[ill]

    def first_label(self, i):
        text = name_value(self.first, self.firsts[i], self.firsts)
        if self.y_m is not None and np.isfinite(self.y_m[i]):
            text += f" ($y^*_m$ = {self.y_m[i]:.3g})"
        return text

    def notes(self):
        note = []
        if self.n_dropped:
            note.append(f"{self.n_dropped} points without a usable C not drawn (no real root "
                        "for ratios between R0 and 0)")
        if self.any_positive:
            note.append("positive ratios not drawn")
        return note


def _ill_handle():
    return Line2D([], [], linestyle="none", marker="x", color="0.2", ms=4,
                  label="valid, ill-conditioned")


def _single(curves):
    """The paper's figure 6: one axes, one legend entry per curve."""
    fig, ax = new_figure(width=4.6, height=3.6)
    ax.set_yscale("log")
    nf, ne = curves.firsts.size, curves.etas.size
    eta_labels = distinct(curves.etas)
    for j in range(ne):
        for i in range(nf):
            if ne == 1:  # colour the first axis, nothing to tell apart by style
                color, style = f"C{i % 10}", "-"
                label = curves.first_label(i) + f", $\\eta$ = {eta_labels[j]}"
            else:
                color, style = f"C{j % 10}", _STYLES[i % len(_STYLES)]
                label = f"$\\eta$ = {eta_labels[j]}, " + curves.first_label(i)
            if np.isnan(curves.firsts[i]):
                label = f"$\\eta$ = {eta_labels[j]}"
            # one ratio: points, told apart by their marker instead of the line style
            marker = _MARKERS[i % len(_MARKERS)] if curves.marker else None
            ax.plot(*curves.curve(i, j), color=color, linestyle=style, label=label,
                    marker=marker)
            x, y = curves.crosses(i, j)
            if x.size:
                ax.plot(x, y, "x", color=color, ms=4, label="_nolegend_")
    ax.set_xlabel(_X_LABEL)
    ax.set_ylabel(_Y_LABEL)
    _x_limits(ax, curves, range(nf), range(ne))
    handles, _ = ax.get_legend_handles_labels()
    if curves.ill.any():
        handles.append(_ill_handle())
    ax.legend(handles=handles, loc="best", fontsize=7)
    note = curves.notes()
    if note:
        ax.set_title("\n".join(note), fontsize=7, color="0.25")
    return fig


def _panels(curves):
    """Small multiples: a panel per value of the first axis, eta coloured alike."""
    nf, ne = curves.firsts.size, curves.etas.size
    shown_first = evenly_spaced(nf, MAX_ROWS * MAX_COLS)
    shown_eta = evenly_spaced(ne, MAX_CURVES_PER_PANEL)
    scale = ColourScale(curves.etas[shown_eta])
    ncols = min(MAX_COLS, len(shown_first))
    nrows = -(-len(shown_first) // ncols)
    room = 0.75 if scale.is_legend else 0.55
    height = {1: 3.2, 2: 2.1}.get(nrows, 1.75) * nrows + room
    fig, axes = new_figure(ncols=ncols, nrows=nrows, width=TEXT_WIDTH if ncols > 1 else 4.8,
                           height=height, sharex=True, sharey=True)
    axes = np.atleast_1d(axes).reshape(nrows, ncols)
    axes[0, 0].set_yscale("log")  # shared: every panel
    for k, ax in enumerate(axes.ravel()):
        if k >= len(shown_first):
            ax.set_visible(False)
            continue
        i = shown_first[k]
        if scale.is_legend:
            for c, j in enumerate(shown_eta):
                ax.plot(*curves.curve(i, j), color=scale.colors[c],
                        label=f"{scale.labels[c]}", marker=curves.marker)
        elif curves.marker:  # one ratio: a point per eta, no curve to draw
            points = [curves.curve(i, j) for j in shown_eta]
            ax.scatter(np.concatenate([x for x, _ in points]),
                       np.concatenate([y for _, y in points]), s=12,
                       c=[scale.colors[c] for c, (x, _) in enumerate(points)
                          for _ in range(x.size)])
        else:
            draw_curves(ax, [curves.curve(i, j) for j in shown_eta], scale.colors,
                        linewidth=0.9)
        x, y, cross_colors = [], [], []
        for c, j in enumerate(shown_eta):
            cx, cy = curves.crosses(i, j)
            x.append(cx)
            y.append(cy)
            cross_colors += [scale.colors[c]] * cx.size
        if cross_colors:
            ax.scatter(np.concatenate(x), np.concatenate(y), marker="x", s=9,
                       c=cross_colors, linewidths=0.8, zorder=3)
        if not np.isnan(curves.firsts[i]):
            ax.set_title(curves.first_label(i), fontsize=8)
    _x_limits(axes[0, 0], curves, shown_first, shown_eta)  # shared: every panel
    visible = [ax for ax in axes.ravel() if ax.get_visible()]
    for ax in visible:
        ax.label_outer()
    for col in range(ncols):
        bottom = max(r for r in range(nrows) if r * ncols + col < len(shown_first))
        axes[bottom, col].set_xlabel(r"$C$ [-]")
        axes[bottom, col].tick_params(labelbottom=True)
    for row in range(nrows):
        axes[row, 0].set_ylabel(_Y_LABEL)
    fig.suptitle(_suptitle(curves, shown_first, shown_eta), fontsize=9)
    extra = [_ill_handle()] if curves.ill.any() else []
    if scale.is_legend:
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles + extra, labels + [h.get_label() for h in extra],
                   loc="outside lower center", ncols=len(handles) + len(extra),
                   title=symbol("eta"), title_fontsize=8, fontsize=8)
    else:
        colorbar(fig, scale, visible, r"$\eta$ [-]",
                 location="right" if nrows > 1 or ncols == 1 else "bottom")
        if extra:
            fig.legend(handles=extra, loc="outside lower left", fontsize=7)
    return fig


def _x_limits(ax, curves, firsts, etas):
    """C from 0 to a little beyond the largest C drawn."""
    cells = np.ix_(list(firsts), list(etas))
    drawn = curves.C[cells][curves.keep[cells]]
    high = float(drawn.max()) if drawn.size else 0.0
    ax.set_xlim(0.0, 1.03 * high if high > 0 else 1.0)


def _suptitle(curves, shown_first, shown_eta):
    text = r"the ratio against the inner-velocity constant $C$, one curve per $\eta$"
    subsets = []
    if len(shown_first) < curves.firsts.size:
        subsets.append(f"{len(shown_first)} of {curves.firsts.size} values of "
                       f"{symbol(curves.first)}")
    if len(shown_eta) < curves.etas.size:
        subsets.append(f"{len(shown_eta)} of {curves.etas.size} values of $\\eta$")
    if subsets:
        text += "\n(showing " + " and ".join(subsets) + ", evenly spaced)"
    note = curves.notes()
    if note:
        text += "\n" + "; ".join(note)
    return text
