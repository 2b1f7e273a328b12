"""The paper's figure 6: the ratio gamma_b/gamma_s' against C for several eta and y_m."""

import itertools

import numpy as np

from granflow_cli.model.status import Status

from .data import require, usable_mask
from .style import new_figure, styled

_STYLES = ("-", "--", ":", "-.")


@styled
def figure_c(ds):
    """Figure 6 of the paper: ``-gamma_b/gamma_s'`` (log axis) against C.

    One colour per eta, one line style per y_m (or theta, if that is the file's first
    axis).  The ratio is negative for physical profiles, so its magnitude is drawn on a
    log axis.  Points flagged ``no_root`` (ratio between the small-C limit R0 and 0) and
    any other unusable status are left out; ``valid_ill_conditioned`` points are drawn
    and marked with a cross.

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
    first = "y_m" if "y_m" in ds["C"].dims else "theta"
    C = ds["C"].transpose(first, "eta", "ratio")
    ratio = np.asarray(ds["ratio"].values, float)
    ok = usable_mask(ds, "status")
    status = ds["status"].transpose(first, "eta", "ratio").values if ok is not None else None
    fig, ax = new_figure(width=4.6, height=3.6)
    firsts = np.asarray(ds[first].values, float)
    etas = np.asarray(ds["eta"].values, float)
    n_dropped = 0
    positive = ratio > 0
    for (j, eta), (i, v) in itertools.product(enumerate(etas), enumerate(firsts)):
        c = np.asarray(C.values[i, j], float)
        keep = np.isfinite(c) & ~positive
        if status is not None:
            keep &= np.asarray(status[i, j] == Status.VALID) | \
                    np.asarray(status[i, j] == Status.VALID_ILL_CONDITIONED)
        n_dropped += int(np.count_nonzero(~keep))
        if first == "y_m":
            label = f"$\\eta$ = {eta:g}, $y^*_m$ = {v:.2f}"
        else:
            label = f"$\\eta$ = {eta:g}, $\\theta$ = {v:g}$^\\circ$"
        style = _STYLES[i % len(_STYLES)]
        ax.plot(c[keep], -ratio[keep], color=f"C{j % 10}", linestyle=style, label=label)
        if status is not None:
            ill = keep & (np.asarray(status[i, j]) == Status.VALID_ILL_CONDITIONED)
            if np.any(ill):
                ax.plot(c[ill], -ratio[ill], "x", color=f"C{j % 10}", ms=4)
    ax.set_yscale("log")
    ax.set_xlabel(r"inner-velocity constant $C$ [-]")
    ax.set_ylabel(r"$-\dot\gamma^*_b / \dot\gamma^{*\prime}_s$ [-]")
    ax.set_xlim(0.0, None)
    ax.legend(loc="lower right", fontsize=7)
    note = []
    if n_dropped:
        note.append(f"{n_dropped} points without a usable C not drawn (no real root for "
                    "ratios between R0 and 0)")
    if np.any(positive):
        note.append("positive ratios not drawn")
    if note:
        ax.set_title("\n".join(note), fontsize=7, color="0.25")
    return fig
