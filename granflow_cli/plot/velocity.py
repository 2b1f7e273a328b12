"""The paper's figure 7: normalised velocity profiles u(y)/u(1) for several ratios.

A file with one value of the other axes (y_m or theta, eta), such as configs/fig7_u.toml,
gives the paper's figure: one axes, one line per ratio.  A file with several (the quick
start, configs/default.toml: 3 theta x 2 eta x 3 ratios) gives small multiples: one panel
per (theta or y_m, eta), the ratios in the same colours in every panel and one legend for
all, so that no panel holds more than the ratios' lines.
"""

import itertools

import numpy as np

from granflow_cli.io.reader import normalized

from .data import FigureDataError, require, require_profiles, status_words, usable_mask
from .labels import distinct, value_label
from .scale import evenly_spaced as _evenly_spaced
from .style import TEXT_WIDTH, new_figure, styled

#: Most panels along each side of the grid; a larger sweep shows evenly spaced values of
#: each axis (first and last included) and says so in the figure's title.
MAX_ROWS = 4
MAX_COLS = 3
#: Most ratios given a colour of their own and a legend entry; beyond, a colour scale.
MAX_LEGEND_RATIOS = 8
#: Most profiles in one panel; more ratios are thinned to evenly spaced ones (in the title).
MAX_CURVES_PER_PANEL = 24
#: Height of a row of panels of the small multiples [inch], by the number of rows: a
#: single row is taller, so that its panels are not flat strips.
ROW_HEIGHT = {1: 2.4, 2: 2.0}
DEFAULT_ROW_HEIGHT = 1.75

_RATIO_SYMBOL = r"$\dot\gamma^*_b/\dot\gamma^{*\prime}_s$"


@styled
def figure_u(ds):
    """Figure 7 of the paper: ``u/u(1)`` against height, one line per ratio.

    With a single value of the other axes (y_m or theta, eta): one axes in the paper's
    style, the matching point y_m marked.  With several: one panel per combination (at
    most :data:`MAX_ROWS` x :data:`MAX_COLS`, evenly spaced values beyond), each with its
    y_m, the ratios coloured alike in every panel and one legend (or a colour scale for
    more than :data:`MAX_LEGEND_RATIOS` ratios).  Profiles whose point is flagged (status
    not valid) are left out and named in a note.

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` with a ratio axis and ``u`` (its
        ``u_normalized``, or u / u(1) where the file has none; e.g. configs/fig7_u.toml)

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "u", dims=("ratio", "y"), variables=("u",),
            hint="the u figure needs ratio in [sweep] and the velocity variables "
                 "(e.g. configs/fig7_u.toml)")
    require_profiles(ds, "u")
    if "u_normalized" not in ds.variables and not (ds["y"] == 1.0).any():
        raise FigureDataError("--figure", "u", "draws u / u(1) and the selection has no y = 1; "
                              "keep it, e.g. --sel y=0.5:1")
    first = "y_m" if "y_m" in ds["u"].dims else "theta"
    dims = [d for d in (first, "eta") if d in ds["u"].dims]
    profiles = _Profiles(ds, first, dims)
    if all(ds.sizes[d] == 1 for d in dims):
        return _single(ds, profiles, dims)
    return _panels(ds, profiles, dims)


class _Profiles:
    """The normalised profiles, their status and the colour of each ratio."""

    def __init__(self, ds, first, dims):
        self.first, self.dims = first, dims
        self.u = np.asarray(normalized(ds).transpose(*dims, "ratio", "y").values, float)
        ok = usable_mask(ds, "status")
        self.status = ds["status"].transpose(*dims, "ratio").values if ok is not None else None
        self.y = np.asarray(ds["y"].values, float)
        self.ratios = np.asarray(ds["ratio"].values, float)
        self.ratio_labels = distinct(self.ratios)
        self.y_m = _matching_points(ds, first)
        self.eta_of_first = ds["eta"] if "eta" not in dims and "eta" in ds and \
            ds["eta"].dims == (first,) else None
        n = self.ratios.size
        if n <= MAX_LEGEND_RATIOS:
            self.colors = [f"C{r % 10}" for r in range(n)]
            self.scale = None
        else:  # a colour scale over log |ratio| (linear if a ratio is 0 or positive)
            from matplotlib import cm, colors

            if np.all(self.ratios < 0):
                norm = colors.LogNorm(vmin=-self.ratios.max(), vmax=-self.ratios.min())
                values = -self.ratios
            else:
                norm = colors.Normalize(vmin=self.ratios.min(), vmax=self.ratios.max())
                values = self.ratios
            self.scale = cm.ScalarMappable(norm=norm, cmap="viridis")
            self.colors = [self.scale.to_rgba(v) for v in values]
        self.shown = _evenly_spaced(n, MAX_CURVES_PER_PANEL)

    def thinned(self):
        """``"24 of 100 ratios"`` when not every ratio is drawn, else ``""``."""
        if len(self.shown) == self.ratios.size:
            return ""
        return f"{len(self.shown)} of {self.ratios.size} ratios"

    def draw(self, ax, index):
        """The profiles of combination ``index`` on ``ax``; ``[(ratio, why not drawn)]``."""
        left_out = []
        for r in self.shown:
            profile = self.u[index + (r,)]
            code = None if self.status is None else self.status[index + (r,)]
            if code is not None and code not in (0, 1):
                left_out.append((self.ratio_labels[r], status_words([code]).replace("_", " ")))
            elif not np.all(np.isfinite(profile)):
                left_out.append((self.ratio_labels[r], "no profile"))
            else:
                label = self.ratio_labels[r] if self.scale is None else "_nolegend_"
                ax.plot(profile, self.y, color=self.colors[r], label=label)
        return left_out

    def matching_point(self, index):
        """y_m of combination ``index`` (None if the file has none there)."""
        if not self.y_m or self.first not in self.dims:
            return None
        value = self.y_m[index[0]] if len(self.y_m) > index[0] else None
        return value if value is not None and np.isfinite(value) and 0 < value < 1 else None


def _single(ds, profiles, dims):
    """The paper's figure 7: one axes, one line per ratio, y_m marked."""
    fig, ax = new_figure(width=4.4, height=3.6)
    index = (0,) * len(dims)
    notes = [f"ratio {ratio}: {why}" for ratio, why in profiles.draw(ax, index)]
    value = profiles.matching_point(index)
    if value is not None:
        _mark_matching_point(ax, value, above=True)
    ax.set_xlabel(r"normalised velocity $u^*/u^*(1)$ [-]")
    ax.set_ylabel(r"height above the base $y^*$ [-]")
    _limits(ax)
    title = _panel_title(ds, profiles, dims, dims, index)
    if profiles.scale is None:
        ax.legend(loc="upper left", title=_RATIO_SYMBOL + (f"\n({title})" if title else ""),
                  fontsize=7.5, title_fontsize=7.5, bbox_to_anchor=(0.0, 0.94))
    else:
        _colorbar(fig, profiles, ax)
        if profiles.thinned():
            title += ("\n" if title else "") + f"(showing {profiles.thinned()}, evenly spaced)"
        if title:
            ax.set_title(title, fontsize=8)
    if notes:
        _note(ax, notes)
    return fig


def _panels(ds, profiles, dims):
    """Small multiples: one panel per combination of the other axes."""
    varying = [d for d in dims if ds.sizes[d] > 1]
    shown = {d: _evenly_spaced(ds.sizes[d], MAX_ROWS if d == varying[0] and len(varying) == 2
                               else MAX_ROWS * MAX_COLS if len(varying) == 1 else MAX_COLS)
             for d in varying}
    if len(varying) == 2:  # rows: the first axis, columns: eta
        nrows, ncols = len(shown[varying[0]]), len(shown[varying[1]])
        cells = [[(i, j) for j in shown[varying[1]]] for i in shown[varying[0]]]
    else:
        values = shown[varying[0]]
        ncols = min(MAX_COLS, len(values))
        nrows = -(-len(values) // ncols)
        cells = [[(v,) for v in values[row * ncols:(row + 1) * ncols]] for row in range(nrows)]
    legend_room = 0.45 if profiles.scale is None else 0.7
    fig, axes = new_figure(ncols=ncols, nrows=nrows, width=TEXT_WIDTH,
                           height=ROW_HEIGHT.get(nrows, DEFAULT_ROW_HEIGHT) * nrows + legend_room, sharex=True, sharey=True)
    axes = np.atleast_2d(axes).reshape(nrows, ncols)
    missing = []  # (panel title, [(ratio or None: every ratio, why), ...])
    for row, col in itertools.product(range(nrows), range(ncols)):
        ax = axes[row, col]
        if col >= len(cells[row]):  # the last row of a wrapped grid: an empty slot
            ax.set_visible(False)
            continue
        chosen = dict(zip(varying, cells[row][col]))
        index = tuple(chosen.get(d, 0) for d in dims)
        title = _panel_title(ds, profiles, varying, dims, index)
        left_out = profiles.draw(ax, index)
        if len(left_out) == len(profiles.ratios):  # an empty panel: say why inside it
            reasons = sorted({why for _, why in left_out})
            ax.text(0.5, 0.5, "no profile:\n" + "\n".join(reasons), transform=ax.transAxes,
                    ha="center", va="center", fontsize=7, color="0.25")
            missing.append((title, [(None, why) for why in reasons]))
        elif left_out:
            missing.append((title, left_out))
        value = profiles.matching_point(index)
        if value is not None:
            _mark_matching_point(ax, value, above=False)
        ax.set_title(title, fontsize=8)
        _limits(ax)
    for ax in axes.ravel():
        if not ax.get_visible():
            continue
        ax.label_outer()
    # label_outer hides the tick labels inside the grid; the labels go on the outer panels
    # (the bottom one of each column, the first of each row).
    for col in range(ncols):
        bottom = max(row for row in range(nrows) if col < len(cells[row]))
        axes[bottom, col].set_xlabel(r"velocity $u^*/u^*(1)$ [-]")
        axes[bottom, col].tick_params(labelbottom=True)
    for row in range(nrows):
        axes[row, 0].set_ylabel(r"height $y^*$ [-]")
    fig.suptitle(_suptitle(ds, dims, varying, shown, profiles) + _missing_note(missing),
                 fontsize=9)
    if profiles.scale is None:
        handles, labels = _legend_entries(axes, profiles.ratio_labels)
        fig.legend(handles, labels, loc="outside lower center", ncols=len(labels),
                   title=_RATIO_SYMBOL, title_fontsize=8, fontsize=8)
    else:
        _colorbar(fig, profiles, [ax for ax in axes.ravel() if ax.get_visible()],
                  location="bottom")
    return fig


def _legend_entries(axes, ratio_labels):
    """One legend entry per ratio drawn in any panel, in the file's order of the ratios."""
    entries = {}
    for ax in axes.ravel():
        for line in ax.get_lines():
            entries.setdefault(line.get_label(), line)
    labels = [label for label in ratio_labels if label in entries]
    return [entries[label] for label in labels], labels


def _colorbar(fig, profiles, ax, location="right"):
    bar = fig.colorbar(profiles.scale, ax=ax, location=location, shrink=0.8, aspect=30)
    if np.all(profiles.ratios < 0):
        bar.set_label(r"$-$" + _RATIO_SYMBOL + " [-]", fontsize=8)
    else:
        bar.set_label(_RATIO_SYMBOL + " [-]", fontsize=8)


def _mark_matching_point(ax, value, above):
    ax.axhline(value, color="0.4", linestyle=":", linewidth=1.0)
    # Left of the profiles (they start at u = 0 at the base and rise to the right).
    offset, va = (0.01, "bottom") if above else (-0.015, "top")
    ax.text(0.02, value + offset, f"$y^*_m$ = {value:.3g}", fontsize=7, color="0.3", va=va,
            transform=ax.get_yaxis_transform())


def _limits(ax):
    ax.set_xlim(0.0, 1.02)
    ax.set_ylim(0.0, 1.0)


def _note(ax, notes):
    ax.text(0.98, 0.02, "not drawn:\n" + "\n".join(notes), transform=ax.transAxes,
            ha="right", va="bottom", fontsize=6.5, color="0.25")


def _panel_title(ds, profiles, varying, dims, index):
    """The values of the varying axes at ``index`` (the fixed ones are in the suptitle)."""
    parts = [f"{_name(d)} = {value_label(d, ds[d].values[i], ds[d].values)}"
             for d, i in zip(dims, index)
             if d in varying]
    if profiles.eta_of_first is not None:
        parts.append(f"$\\eta$ = {float(profiles.eta_of_first.values[index[0]]):.3g}")
    return ", ".join(parts)


def _missing_note(missing):
    """The profiles left out, grouped by reason, as extra lines of the figure's title.

    In the title because constrained layout makes room for it (a note inside a panel
    would cover profiles, a free figure text could overlap the legend).
    """
    if not missing:
        return ""
    by_reason = {}
    for title, left_out in missing:
        for ratio, why in left_out:
            ratios, panels = by_reason.setdefault(why, (set(), []))
            ratios.add(ratio)
            if title not in panels:
                panels.append(title)
    parts = []
    for why, (ratios, panels) in by_reason.items():
        if None in ratios:
            what = "every ratio"
        elif len(ratios) <= 3:
            what = "ratio " + ", ".join(sorted(ratios, key=float, reverse=True))
        else:
            what = f"{len(ratios)} ratios"
        where = f"at {'; '.join(panels)}" if len(panels) <= 2 else f"in {len(panels)} panels"
        parts.append(f"{what} ({why}) {where}")
    return "\nnot drawn: " + "; ".join(parts)


def _suptitle(ds, dims, varying, shown, profiles):
    text = r"normalised velocity profiles $u^*/u^*(1)$"
    fixed = [f"{_name(d)} = {value_label(d, ds[d].values[0])}" for d in dims
             if d not in varying]
    subsets = [f"{len(shown[d])} of {ds.sizes[d]} values of {_name(d)}" for d in varying
               if len(shown[d]) < ds.sizes[d]]
    if profiles.thinned():
        subsets.append(profiles.thinned())
    if fixed:
        text += ", " + ", ".join(fixed)
    if subsets:
        text += "\n(showing " + " and ".join(subsets) + ", evenly spaced)"
    return text


def _name(dim):
    return {"y_m": "$y^*_m$", "theta": "$\\theta$", "eta": "$\\eta$"}.get(dim, dim)



def _matching_points(ds, first):
    if first == "y_m":
        return [float(v) for v in ds["y_m"].values]
    if "y_m" in ds:
        return [float(v) for v in np.asarray(ds["y_m"].values, float)]
    return []
