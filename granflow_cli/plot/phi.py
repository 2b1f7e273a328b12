"""The paper's figures 4-5: the volume fraction phi(y), asymptotic (7) and numerical.

Up to :data:`~.scale.MAX_LEGEND` drawable inclinations get a colour and a legend entry
each (the numerical panel's entries carry the L2 difference from (7)).  Beyond, a colour
scale over theta beside the panels, at most :data:`MAX_CURVES` evenly spaced
inclinations (said in the title), and the range of the L2 differences in panel (b).
Inclinations without a solution are never drawn: they are named, grouped by reason, in
the figure's title.
"""

import numpy as np

from .data import require, require_profiles, status_words, usable_mask
from .labels import distinct
from .scale import ColourScale, colorbar, draw_curves, evenly_spaced
from .style import new_figure, styled

#: Most inclinations drawn; more are thinned to evenly spaced values.
MAX_CURVES = 16
#: Most values listed by name in a "not drawn" note; more are given as a count and range.
MAX_LISTED = 4


@styled
def figure_phi(ds, zoom_from=0.85):
    """Figures 4-5 of the paper from a result file with ``theta`` and ``y`` axes.

    Panel (a): the asymptotic profile (7) per theta.  Panel (b): the numerical profile
    (``phi_bvp``, if the file has it) with its L2 relative difference from (7).  Panel (c):
    both near the free surface (``y >= zoom_from``), where they differ.  Inclinations
    whose closure or numerical solve is flagged (``closure_status``/``phi_bvp_status`` not
    valid, e.g. 15 deg: no compressible solution with the fits) are left out and named in
    the title, never drawn.  More than 8 inclinations: a colour scale instead of legends.

    Parameters
    ----------
    ds : xarray.Dataset -- from ``granflow sweep`` (e.g. configs/fig4_5_phi.toml)
    zoom_from : float -- lower end of panel (c) in y* [1]

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "phi", dims=("theta", "y"), variables=("phi",),
            hint="the phi figure needs theta in [sweep] (e.g. configs/fig4_5_phi.toml)")
    require_profiles(ds, "phi")
    y = np.asarray(ds["y"].values, float)
    theta = np.asarray(ds["theta"].values, float)
    names = [text + "$^\\circ$" for text in distinct(theta)]
    phi = np.asarray(ds["phi"].transpose("theta", "y").values, float)
    has_bvp = "phi_bvp" in ds
    closure_ok = usable_mask(ds, "closure_status")
    closure_ok = np.ones(theta.size, bool) if closure_ok is None else closure_ok
    asym_ok = closure_ok & np.all(np.isfinite(phi), axis=1)
    not_drawn = {}  # reason -> [theta index]
    for i in np.flatnonzero(~asym_ok):
        why = status_words([ds["closure_status"].values[i]]) if "closure_status" in ds \
            else "no values"
        not_drawn.setdefault(why.replace("_", " "), []).append(i)
    num_ok = np.zeros(theta.size, bool)
    l2 = None
    if has_bvp:
        phi_bvp = np.asarray(ds["phi_bvp"].transpose("theta", "y").values, float)
        bvp_ok = usable_mask(ds, "phi_bvp_status")
        bvp_ok = np.ones(theta.size, bool) if bvp_ok is None else bvp_ok
        num_ok = bvp_ok & np.all(np.isfinite(phi_bvp), axis=1)
        for i in np.flatnonzero(asym_ok & ~num_ok):
            why = status_words([ds["phi_bvp_status"].values[i]]) if "phi_bvp_status" in ds \
                else "no values"
            not_drawn.setdefault(f"numerical: {why.replace('_', ' ')}", []).append(i)
        if "phi_l2_error" in ds:
            l2 = np.asarray(ds["phi_l2_error"].values, float)

    drawable = np.flatnonzero(asym_ok | num_ok)
    shown = drawable[evenly_spaced(drawable.size, MAX_CURVES)]
    scale = ColourScale(theta[shown])
    color = dict(zip(shown.tolist(), scale.colors))

    fig, axes = new_figure(ncols=3 if has_bvp else 2, height=3.0 if scale.is_legend else 3.2,
                           sharey=False)
    ax_asym, ax_num = axes[0], axes[1] if has_bvp else None
    ax_zoom = axes[-1]
    if scale.is_legend:
        for i in shown:
            if asym_ok[i]:
                ax_asym.plot(phi[i], y, color=color[i], label=names[i])
                ax_zoom.plot(phi[i], y, color=color[i], linestyle="--")
            if num_ok[i]:
                label = names[i]
                if l2 is not None and np.isfinite(l2[i]):
                    label += f", $L^2$ = {l2[i]:.3f}"
                ax_num.plot(phi_bvp[i], y, color=color[i], label=label)
                ax_zoom.plot(phi_bvp[i], y, color=color[i])
    else:
        asym = [i for i in shown if asym_ok[i]]
        draw_curves(ax_asym, [(phi[i], y) for i in asym], [color[i] for i in asym])
        draw_curves(ax_zoom, [(phi[i], y) for i in asym], [color[i] for i in asym],
                    linestyles="--")
        if has_bvp:
            num = [i for i in shown if num_ok[i]]
            draw_curves(ax_num, [(phi_bvp[i], y) for i in num], [color[i] for i in num])
            draw_curves(ax_zoom, [(phi_bvp[i], y) for i in num], [color[i] for i in num])

    ax_asym.set_title("(a) asymptotic, (7)", loc="left")
    if has_bvp:
        ax_num.set_title("(b) numerical, (4a)+(1b)+(2)", loc="left")
        if scale.is_legend:
            ax_num.legend(loc="lower left", title=r"$\theta$", fontsize=7)
        lines = []
        solver = ds.attrs.get("phi_bvp_solver", "")
        if "l* =" in solver:
            lines.append("$\\ell^*$ = " + solver.split("l* =")[1].split(",")[0].strip())
        if not scale.is_legend and l2 is not None:
            drawn_l2 = l2[[i for i in shown if num_ok[i]]]
            drawn_l2 = drawn_l2[np.isfinite(drawn_l2)]
            if drawn_l2.size:
                lines.append(f"$L^2$ from (7):\n{drawn_l2.min():.3f} .. {drawn_l2.max():.3f}")
        if lines:
            # upper left: the profiles keep to the right below the surface
            ax_num.text(0.03, 0.95, "\n".join(lines), transform=ax_num.transAxes,
                        fontsize=7.5, va="top")
    if scale.is_legend:
        ax_asym.legend(loc="lower left", title=r"$\theta$")
    ax_zoom.set_ylim(zoom_from, 1.0)
    ax_zoom.set_title(("(c)" if has_bvp else "(b)") + " near the surface", loc="left")
    if has_bvp:
        from matplotlib.lines import Line2D

        ax_zoom.legend(handles=[Line2D([], [], color="0.3", linestyle="--", label="(7)"),
                                Line2D([], [], color="0.3", label="numerical")],
                       loc="lower left")
    for ax in axes:
        ax.set_xlabel(r"volume fraction $\phi$ [-]")
        ax.set_xlim(0.0, None)
    for ax in axes[:-1]:
        ax.set_ylim(0.0, 1.0)
    axes[0].set_ylabel(r"height above the base $y^*$ [-]")
    for ax in axes[1:]:
        ax.set_ylabel(r"$y^*$ [-]")
    if not scale.is_legend:
        colorbar(fig, scale, list(axes), r"inclination $\theta$ [deg]")
    title = _title(names, not_drawn, shown.size, drawable.size)
    if title:
        fig.suptitle(title, fontsize=8, color="0.25")
    return fig


def _title(names, not_drawn, n_shown, n_drawable):
    """What was thinned out and what was not drawn, grouped by reason."""
    parts = []
    if n_shown < n_drawable:
        parts.append(f"showing {n_shown} of {n_drawable} inclinations, evenly spaced")
    for why, indices in not_drawn.items():
        if len(indices) <= MAX_LISTED:
            which = ", ".join(names[i] for i in indices)
        else:
            which = f"{len(indices)} inclinations, {names[indices[0]]} .. {names[indices[-1]]}"
        parts.append(f"not drawn: {which} ({why})")
    return "\n".join(parts)
