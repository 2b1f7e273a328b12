"""Where the full model (4b) flows monotonically: a map over (theta, l*) of the numerical phi.

Each cell of the map is one (theta, l*) entry of the file, coloured by its flow regime
(``flow_regime_bvp``): monotone flow (u' > 0 in (0, 1), whatever ``velocity_status_bvp``
says of the comparison with (12)), flow reversal or, in grey, no full-model profile,
named by its flag (e.g. eta_undefined: ``tan theta <= mu_s``, no flow).  Files written
before the regime had a flag of its own are read from ``velocity_status_bvp`` and
``full_first_zero_bvp``.
Drawn over it:

* ``l*_min(theta)``: per theta, the smallest l* of the file with a monotone profile
  (markers at those cells: read off the file's grid, not interpolated);
* the upper edge of the band of theta with a monotone profile for some l*: a line where
  the caller gives it (``upper_edge``, e.g. the report's root-finding, with its
  ``l_star_min`` curve), else the interval of the file's grid that holds it (between the
  last theta column with a monotone cell and the next one), shaded;
* the lower edge ``tan theta = mu_s`` (the file's [material] mu_s), below which the layer
  does not flow;
* contours of ``eta_bvp`` at log-spaced levels (decades, or 1-2-5 within fewer).
"""

import math

import numpy as np
from matplotlib import colors
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from granflow_cli.model.status import Status

from .data import FigureDataError, numeric_attrs, require
from .labels import rounded, wrap_parts
from .style import TEXT_WIDTH, new_figure, styled

#: Statuses of velocity_status_bvp that come with a monotone full-model profile: valid,
#: or a flag of (12)'s comparison with it (the full solve itself was valid).  Only for
#: files without ``flow_regime_bvp``.
MONOTONE_STATUSES = (Status.VALID, Status.VALID_ILL_CONDITIONED, Status.NO_ROOT_AT_RATIO_FULL,
                     Status.OUTER_NOT_MONOTONE, Status.NOT_RESOLVED, Status.ROOT_NOT_CONVERGED)
#: Category codes of the map.
MONOTONE, REVERSAL = 0, 1
#: Colours of the categories: monotone, reversal, then the other flags (greys).
_COLOURS = ("#8cc7e8", "#f4b183")
_GREYS = ("0.86", "0.72", "0.6", "0.5")
#: Most other flags given a colour and a legend entry of their own (more: "other").
MAX_OTHER = 3

_HINT = ('the regime figure is a map over (theta, l*): it needs [sweep] theta and l = [...], '
         '[velocity] model = "full" or "both", [material] mu_s and [phi_bvp]')


def flow_regime(ds):
    """``(category, others, status)`` arrays over (theta, l): MONOTONE, REVERSAL or 2 + a
    flag index, from the file's ``flow_regime_bvp`` (older files: from
    ``velocity_status_bvp`` and ``full_first_zero_bvp``).

    Returns
    -------
    category : ndarray (n_theta, n_l) int -- MONOTONE, REVERSAL, or ``2 + k`` for the k-th
        of ``others``
    others : list of str -- the flag words of the other categories: the regime's
        (not_converged, not_resolved), or for an entry without a solve its
        ``velocity_status_bvp`` (eta_undefined, ...)
    status : ndarray (n_theta, n_l) int -- ``velocity_status_bvp``
    """
    status = np.asarray(ds["velocity_status_bvp"].transpose("theta", "l").values, int)
    if "flow_regime_bvp" in ds.variables:
        regime = np.asarray(ds["flow_regime_bvp"].transpose("theta", "l").values, int)
        monotone = regime == Status.MONOTONE
        reversal = regime == Status.FLOW_REVERSAL
        named = np.where(regime == Status.NOT_COMPUTED, status, regime)
    else:  # a file from before the regime flag
        zero = np.asarray(ds["full_first_zero_bvp"].transpose("theta", "l").values, float)
        monotone = np.isin(status, [int(s) for s in MONOTONE_STATUSES]) & ~np.isfinite(zero)
        if "ratio_full_bvp" in ds.variables:
            ratio = np.asarray(ds["ratio_full_bvp"].transpose("theta", "l").values, float)
            monotone &= np.isfinite(ratio)
        reversal = status == Status.FLOW_REVERSAL
        named = status
    category = np.where(monotone, MONOTONE, np.where(reversal, REVERSAL, -1))
    rest = sorted({int(s) for s in named[category < 0]})
    others = [Status(s).name.lower() for s in rest]
    for k, code in enumerate(rest):
        category[(category < 0) & (named == code)] = 2 + k
    return category, others, status


def grid_l_star_min(ds, category=None):
    """Per theta, the smallest l* of the file with a monotone profile (NaN if none)."""
    if category is None:
        category = flow_regime(ds)[0]
    l_values = np.asarray(ds["l"].values, float)
    out = np.full(category.shape[0], np.nan)
    for i, row in enumerate(category):
        have = l_values[row == MONOTONE]
        if have.size:
            out[i] = have.min()
    return out


def upper_edge_bracket(ds, category=None):
    """Where the file puts the upper edge of the monotone band: ``(low, high, how)``.

    ``low`` is the largest theta with a monotone cell, ``high`` the next theta of the
    file (none of its cells monotone), ``how`` ``"bracket"``; ``"beyond"`` when the band
    reaches the file's largest theta (high NaN), ``"none"`` without a monotone cell (both
    NaN).  The edge itself lies between: the file's grid says no more (the report draws
    it by root-finding).
    """
    if category is None:
        category = flow_regime(ds)[0]
    theta = np.asarray(ds["theta"].values, float)
    order = np.argsort(theta)
    columns = [i for i in order if np.any(category[i] == MONOTONE)]
    if not columns:
        return math.nan, math.nan, "none"
    position = int(np.flatnonzero(order == columns[-1])[0])
    if position == len(order) - 1:
        return float(theta[columns[-1]]), math.nan, "beyond"
    return float(theta[columns[-1]]), float(theta[order[position + 1]]), "bracket"


def mu_s_of(ds, figure="regime"):
    """The file's [material] mu_s: its ``mu_s`` coordinate after a selection of one value,
    else its numeric attribute ``material_mu_s`` (never re-parsed from the config text);
    :class:`~.data.FigureDataError` without either."""
    if "mu_s" in ds.coords and ds["mu_s"].size == 1:
        return float(np.asarray(ds["mu_s"].values).ravel()[0])
    if "mu_s" in ds.dims:
        raise FigureDataError("--figure", figure, f"the file has {ds.sizes['mu_s']} values "
                              "of mu_s: choose one with --sel mu_s=...")
    return numeric_attrs(ds, figure, ["material_mu_s"])["material_mu_s"]


def _edges(values, log):
    """Cell edges around sorted centres (half a step beyond the ends)."""
    v = np.log10(values) if log else np.asarray(values, float)
    if v.size == 1:
        half = 0.25 if log else 0.5
        e = np.array([v[0] - half, v[0] + half])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate(([v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]))
    return 10.0**e if log else e


def eta_levels(eta):
    """Log-spaced contour levels within the finite positive values of ``eta``."""
    finite = eta[np.isfinite(eta) & (eta > 0)]
    if finite.size == 0:
        return np.array([])
    low, high = float(finite.min()), float(finite.max())
    decades = 10.0 ** np.arange(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1)
    levels = decades[(decades > low) & (decades < high)]
    if levels.size < 3:
        levels = np.sort(np.concatenate([decades * m for m in (1.0, 2.0, 5.0)]))
        levels = levels[(levels > low) & (levels < high)]
    return levels


@styled
def figure_regime(ds, upper_edge=None, l_star_min=None):
    """Monotone against reversing flow of the full model over (theta, l*).

    Cells: the file's (theta, l*) entries, coloured by flow regime (monotone, flow
    reversal, or grey with the flag of an entry without a profile).  Lines:
    ``l*_min(theta)`` (the smallest l* of the file with a monotone profile), the upper
    edge of the theta band (``upper_edge`` [degree] if given, e.g. found by root-finding,
    else the interval of the file's grid that holds it; see :func:`upper_edge_bracket`),
    ``tan theta = mu_s``, and contours of ``eta_bvp`` (log levels, labelled).

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` with ``[sweep] l = [...]`` and
        ``[velocity] model = "full"`` or ``"both"``
    upper_edge : float, optional -- the band's upper edge [degree], drawn as given
    l_star_min : array_like (n, 2), optional -- ``(theta, l*_min)`` pairs found by
        root-finding, drawn as a line

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "regime", dims=("theta", "l"),
            variables=("velocity_status_bvp", "full_first_zero_bvp", "eta_bvp"), hint=_HINT)
    mu_s = mu_s_of(ds)  # before anything is drawn: a file without it is refused
    ds = ds.sortby(["theta", "l"])
    theta = np.asarray(ds["theta"].values, float)
    l_values = np.asarray(ds["l"].values, float)
    category, others, status = flow_regime(ds)
    shown_others = others[:MAX_OTHER]
    n_colours = 2 + len(shown_others) + (1 if len(others) > MAX_OTHER else 0)
    palette = list(_COLOURS) + list(_GREYS[:n_colours - 2])
    drawn = np.where(category >= 2 + MAX_OTHER, 2 + MAX_OTHER, category)
    cmap = colors.ListedColormap(palette)
    norm = colors.BoundaryNorm(np.arange(n_colours + 1) - 0.5, n_colours)

    fig, ax = new_figure(width=TEXT_WIDTH, height=4.2)
    ax.set_yscale("log")
    ax.pcolormesh(_edges(theta, False), _edges(l_values, True), drawn.T, cmap=cmap, norm=norm,
                  shading="flat", edgecolors="white", linewidth=0.3)
    ax.grid(False)
    handles = [Patch(facecolor=_COLOURS[0], label="monotone: $u' > 0$ in (0, 1)"),
               Patch(facecolor=_COLOURS[1], label="flow reversal: $u'$ = 0 inside")]
    for k, word in enumerate(shown_others):
        handles.append(Patch(facecolor=palette[2 + k], label=f"no profile: {_words(word)}"))
    if len(others) > MAX_OTHER:
        handles.append(Patch(facecolor=palette[-1], label=f"{len(others) - MAX_OTHER} "
                                                          "other flags"))

    eta = np.asarray(ds["eta_bvp"].transpose("theta", "l").values, float)
    levels = eta_levels(eta)
    if levels.size and theta.size > 1 and l_values.size > 1:
        with np.errstate(all="ignore"):
            log_eta = np.where(np.isfinite(eta) & (eta > 0), np.log10(eta), np.nan)
        contours = ax.contour(theta, l_values, np.ma.masked_invalid(log_eta).T,
                              levels=np.log10(levels), colors="0.2", linewidths=0.7)
        ax.clabel(contours, fmt=lambda v: rounded(10.0**v, 2), fontsize=6.5, inline=True)
        handles.append(Line2D([], [], color="0.2", linewidth=0.7,
                              label=r"$\eta$ of (10b) with the solved $\alpha^*$"))

    l_min = grid_l_star_min(ds, category)
    has = np.isfinite(l_min)
    if has.any():
        ax.plot(theta[has], l_min[has], "o-", color="k", ms=3.5, linewidth=1.1,
                label=r"$\ell^*_{min}(\theta)$")
        handles.append(Line2D([], [], color="k", marker="o", ms=3.5,
                              label=r"$\ell^*_{min}(\theta)$: least $\ell^*$ of the file with "
                                    "a monotone profile"))
    if l_star_min is not None:
        found = np.asarray(l_star_min, float).reshape(-1, 2)
        found = found[np.all(np.isfinite(found), axis=1)]
        if found.size:
            ax.plot(found[:, 0], found[:, 1], color="C3", linewidth=1.2)
            handles.append(Line2D([], [], color="C3", label=r"$\ell^*_{min}(\theta)$ by "
                                                            "root-finding"))
    notes = []
    if upper_edge is not None and np.isfinite(upper_edge):
        ax.axvline(upper_edge, color="C3", linestyle="--", linewidth=1.2)
        handles.append(Line2D([], [], color="C3", linestyle="--",
                              label=f"upper edge of the band: {upper_edge:.3f}$^\\circ$ "
                                    "(root-finding)"))
    else:
        low, high, how = upper_edge_bracket(ds, category)
        if how == "bracket":
            ax.axvspan(low, high, facecolor="none", edgecolor="C3", hatch="///",
                       linewidth=0.0, alpha=0.6)
            handles.append(Patch(facecolor="none", edgecolor="C3", hatch="///",
                                 label=f"upper edge of the band: in {rounded(low)}-"
                                       f"{rounded(high)}$^\\circ$ (file's grid)"))
        elif how == "beyond":
            notes.append("the monotone band reaches the file's largest theta")
        else:
            notes.append("no monotone profile in the file")
    lower = math.degrees(math.atan(mu_s))
    x_lo, x_hi = _edges(theta, False)[[0, -1]]
    if np.isfinite(lower) and x_lo <= lower <= x_hi:
        ax.axvline(lower, color="0.3", linestyle=":", linewidth=1.2)
        handles.append(Line2D([], [], color="0.3", linestyle=":",
                              label=f"$\\tan\\theta = \\mu_s$: {lower:.2f}$^\\circ$ (no flow "
                                    "below)"))
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(*_edges(l_values, True)[[0, -1]])
    ax.set_xlabel(r"inclination $\theta$ [deg]")
    ax.set_ylabel(r"nonlocal length $\ell^*$ [-]")
    notes += _comparison_flags(status, category)
    title = f"flow of the full model (4b) on the numerical $\\phi$, $\\mu_s$ = {rounded(mu_s)}"
    if notes:
        title += "\n" + wrap_parts(notes, int(14 * TEXT_WIDTH))
    ax.set_title(title, fontsize=8)
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=7)
    return fig


def _words(word):
    return {"eta_undefined": r"$\tan\theta \leq \mu_s$ (eta undefined)"}.get(word, word.replace("_", " "))


def _comparison_flags(status, category):
    """Parts of a note on what (12) makes of the monotone cells, where it is flagged
    (``velocity_status_bvp``: a fact of (12), not of the regime)."""
    mono = category == MONOTONE
    counts = {}
    for code in status[mono]:
        if code not in (Status.VALID, Status.VALID_ILL_CONDITIONED):
            word = Status(int(code)).name.lower().replace("_", " ")
            counts[word] = counts.get(word, 0) + 1
    if not counts:
        return []
    total = sum(counts.values())
    parts = [f"{w}: {n}" for w, n in counts.items()]
    parts[0] = (f"(12) at the full model's ratio is flagged at {total} of the "
                f"{int(mono.sum())} monotone cells ({parts[0]}")
    parts[-1] += ")"
    return parts
