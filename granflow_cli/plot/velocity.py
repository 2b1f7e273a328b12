"""The paper's figure 7: normalised velocity profiles u(y)/u(1) for several ratios."""

import itertools

import numpy as np

from .data import require, status_words, usable_mask
from .style import new_figure, styled


@styled
def figure_u(ds):
    """Figure 7 of the paper: ``u/u(1)`` against height, one line per ratio.

    Every combination of the other axes (y_m or theta, eta) gets its own line style; the
    matching point y_m is marked.  Profiles whose point is flagged (status not valid) are
    left out and named in a note.

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` with a ratio axis and ``u_normalized``
        (e.g. configs/fig7_u.toml)

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "u", dims=("ratio", "y"), variables=("u_normalized",),
            hint="the u figure needs ratio in [sweep] and the velocity variables "
                 "(e.g. configs/fig7_u.toml)")
    first = "y_m" if "y_m" in ds["u_normalized"].dims else "theta"
    dims = [d for d in (first, "eta") if d in ds["u_normalized"].dims]
    u = ds["u_normalized"].transpose(*dims, "ratio", "y")
    ok = usable_mask(ds, "status")
    status = ds["status"].transpose(*dims, "ratio").values if ok is not None else None
    y = np.asarray(ds["y"].values, float)
    ratios = np.asarray(ds["ratio"].values, float)
    fig, ax = new_figure(width=4.4, height=3.6)
    notes = []
    styles = ("-", "--", ":", "-.")
    combos = list(itertools.product(*(range(ds.sizes[d]) for d in dims)))
    for k, index in enumerate(combos):
        where = ", ".join(f"{_name(d)} = {float(ds[d].values[i]):g}" for d, i in zip(dims, index))
        for r, ratio in enumerate(ratios):
            profile = np.asarray(u.values[index + (r,)], float)
            if status is not None and status[index + (r,)] not in (0, 1):
                notes.append(f"ratio {ratio:g} ({where}): "
                             f"{status_words([status[index + (r,)]]).replace('_', ' ')}")
                continue
            if not np.all(np.isfinite(profile)):
                notes.append(f"ratio {ratio:g} ({where}): no profile")
                continue
            label = f"{ratio:g}" + (f" ({where})" if len(combos) > 1 else "")
            ax.plot(profile, y, color=f"C{r % 10}", linestyle=styles[k % len(styles)],
                    label=label)
    y_m = _matching_points(ds, first)
    for value in y_m:
        ax.axhline(value, color="0.4", linestyle=":", linewidth=1.0)
        ax.text(0.02, value + 0.01, f"$y^*_m$ = {value:g}", fontsize=7.5, color="0.3",
                transform=ax.get_yaxis_transform())
    ax.set_xlabel(r"normalised velocity $u^*/u^*(1)$ [-]")
    ax.set_ylabel(r"height above the base $y^*$ [-]")
    ax.set_xlim(0.0, 1.02)
    ax.set_ylim(0.0, 1.0)
    title = ", ".join(f"{_name(d)} = {float(ds[d].values[0]):g}" for d in dims
                      if ds.sizes[d] == 1)
    ax.legend(loc="upper left", title=r"$\dot\gamma^*_b/\dot\gamma^{*\prime}_s$"
              + (f"\n({title})" if title else ""), fontsize=7.5, title_fontsize=7.5,
              bbox_to_anchor=(0.0, 0.94))
    if notes:
        ax.text(0.98, 0.02, "not drawn:\n" + "\n".join(notes), transform=ax.transAxes,
                ha="right", va="bottom", fontsize=7, color="0.25")
    return fig


def _name(dim):
    return {"y_m": "$y^*_m$", "theta": "$\\theta$", "eta": "$\\eta$"}.get(dim, dim)


def _matching_points(ds, first):
    if first == "y_m":
        return [float(v) for v in ds["y_m"].values]
    if "y_m" in ds:
        values = np.asarray(ds["y_m"].values, float)
        return [float(v) for v in values if np.isfinite(v) and 0 < v < 1]
    return []
