"""The paper's figures 4-5: the volume fraction phi(y), asymptotic (7) and numerical."""

import numpy as np

from .data import require, status_words, usable_mask
from .style import new_figure, styled


def _theta_label(theta):
    return f"{theta:g}$^\\circ$"


@styled
def figure_phi(ds, zoom_from=0.85):
    """Figures 4-5 of the paper from a result file with ``theta`` and ``y`` axes.

    Panel (a): the asymptotic profile (7) per theta.  Panel (b): the numerical profile
    (``phi_bvp``, if the file has it) with its L2 relative difference from (7).  Panel (c):
    both near the free surface (``y >= zoom_from``), where they differ.  Inclinations
    whose closure or numerical solve is flagged (``closure_status``/``bvp_status`` not
    valid, e.g. 15 deg: no compressible solution with the fits) are left out and named in
    a note, never drawn.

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
    y = np.asarray(ds["y"].values, float)
    theta = np.asarray(ds["theta"].values, float)
    phi = np.asarray(ds["phi"].transpose("theta", "y").values, float)
    has_bvp = "phi_bvp" in ds
    closure_ok = usable_mask(ds, "closure_status")
    closure_ok = np.ones(theta.size, bool) if closure_ok is None else closure_ok
    if has_bvp:
        phi_bvp = np.asarray(ds["phi_bvp"].transpose("theta", "y").values, float)
        bvp_ok = usable_mask(ds, "bvp_status")
        bvp_ok = np.ones(theta.size, bool) if bvp_ok is None else bvp_ok
        l2 = np.asarray(ds["phi_l2_error"].values, float) if "phi_l2_error" in ds else None

    fig, axes = new_figure(ncols=3 if has_bvp else 2, height=3.0, sharey=False)
    ax_asym, ax_num = axes[0], axes[1] if has_bvp else None
    ax_zoom = axes[-1]
    notes = []
    for i, th in enumerate(theta):
        color = f"C{i % 10}"
        if closure_ok[i] and np.all(np.isfinite(phi[i])):
            ax_asym.plot(phi[i], y, color=color, label=_theta_label(th))
            ax_zoom.plot(phi[i], y, color=color, linestyle="--")
        else:
            why = status_words([ds["closure_status"].values[i]]) if "closure_status" in ds \
                else "no values"
            # one word per line: the note sits between the profiles of panel (a)
            notes.append(f"{_theta_label(th)}: " + "\n".join(why.replace("_", " ").split()))
        if has_bvp:
            if bvp_ok[i] and np.all(np.isfinite(phi_bvp[i])):
                label = _theta_label(th)
                if l2 is not None and np.isfinite(l2[i]):
                    label += f", $L^2$ = {l2[i]:.3f}"
                ax_num.plot(phi_bvp[i], y, color=color, label=label)
                ax_zoom.plot(phi_bvp[i], y, color=color)
            elif closure_ok[i]:
                notes.append(f"{_theta_label(th)} numerical: "
                             f"{status_words([ds['bvp_status'].values[i]]).replace('_', ' ')}")

    ax_asym.set_title("(a) asymptotic, (7)", loc="left")
    if has_bvp:
        ax_num.set_title("(b) numerical, (4a)+(1b)+(2)", loc="left")
        ax_num.legend(loc="lower left", title=r"$\theta$", fontsize=7)
        solver = ds.attrs.get("phi_bvp_solver", "")
        if "l* =" in solver:
            ax_num.text(0.03, 0.97, "$\\ell^*$ = " + solver.split("l* =")[1].split(",")[0].strip(),
                        transform=ax_num.transAxes, va="top", fontsize=7.5)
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
    if notes:
        ax_asym.text(0.03, 0.62, "not drawn:\n" + "\n".join(notes), transform=ax_asym.transAxes,
                     va="top", fontsize=7, color="0.25")
    return fig
