"""The paper's figures 2-3: the closure fits (8a), (8b) against theta, and y_m(theta) (7a).

The simulation data the paper fits (its ref. [17]) are not available, so the figure shows
the fits themselves over the inclinations of the paper (12-36 deg and a margin), the
angle below which the fits give no compressible solution (``phi_bar >= phi_max``), the
matching point (7a) with the band 0.90-0.93 the paper states, and the file's own theta
values as markers.
"""

import math

import numpy as np

from granflow_cli.glossary import NUMERIC_ATTRS
from granflow_cli.model import closures
from granflow_cli.sweep.config import Closure

from .data import numeric_attrs, require, usable_mask
from .style import new_figure, panel_label, styled

#: Inclinations the paper says its fits cover ("about 12 to 36 deg", its ref. [16]) [degree].
PAPER_THETA_RANGE = (12.0, 36.0)
#: The band of y_m the paper states for that range.
PAPER_Y_M_BAND = (0.90, 0.93)


def closure_from_dataset(ds, figure="closures"):
    """The closure coefficients a file was computed with: its numeric attributes
    ``closure_phi_max_slope``, ... (:data:`granflow_cli.glossary.NUMERIC_ATTRS`), never
    re-parsed from its config text.  A file without them is refused
    (:class:`~.data.FigureDataError`): drawn with the defaults, the fits would be wrong
    without a word."""
    names = [n for n, (table, _) in NUMERIC_ATTRS.items() if table == "closure"]
    values = numeric_attrs(ds, figure, names)
    return Closure(**{NUMERIC_ATTRS[n][1]: v for n, v in values.items()})


def fits(theta, closure=Closure()):
    """``phi_max``, ``phi_bar`` and ``y_m`` of the fits (8a), (8b), (7a) at ``theta`` [degree]."""
    pm = closures.phi_max(theta, closure.phi_max_slope, closure.phi_max_intercept)
    pb = closures.phi_bar(theta, closure.phi_bar_slope, closure.phi_bar_intercept)
    return pm, pb, closures.matching_point(pm, pb)


def no_solution_threshold(closure=Closure()):
    """Inclination [degree] at which ``phi_bar = phi_max`` (y_m = 1), or NaN if the fits never cross.

    Both fits are linear in ``tan theta``: ``a1 t + b1 = a2 t + b2`` at
    ``t = (b2 - b1) / (a1 - a2)``.  With the paper's fits this is 18.078 deg; below it
    ``phi_bar > phi_max`` and there is no compressible solution.
    """
    da = closure.phi_max_slope - closure.phi_bar_slope
    if da == 0:
        return math.nan
    t = (closure.phi_bar_intercept - closure.phi_max_intercept) / da
    return math.degrees(math.atan(t)) if t > 0 else math.nan


@styled
def figure_closures(ds):
    """Figure 2-3 of the paper, from a result file with a ``theta`` axis.

    Panel (a): ``phi_max`` (8a) and ``phi_bar`` (8b) against theta, with the file's
    points.  Panel (b): ``y_m`` (7a), the paper's band 0.90-0.93 and its theta range.
    Both shade the inclinations without a compressible solution.

    Parameters
    ----------
    ds : xarray.Dataset -- written by ``granflow sweep`` with ``theta`` in ``[sweep]``

    Returns
    -------
    matplotlib.figure.Figure
    """
    require(ds, "closures", dims=("theta",), variables=("phi_max", "phi_bar"),
            hint="the closures figure is drawn over theta (e.g. configs/fig4_5_phi.toml)")
    closure = closure_from_dataset(ds)
    theta_star = no_solution_threshold(closure)
    theta = np.linspace(10.0, 40.0, 601)
    pm, pb, y_m = fits(theta, closure)

    fig, (ax_phi, ax_ym) = new_figure(ncols=2, height=2.9)
    ax_phi.plot(theta, pm, color="C0", label=r"$\phi_{max}$, fit (8a)")
    ax_phi.plot(theta, pb, color="C1", label=r"$\bar\phi$, fit (8b)")
    file_theta = np.asarray(ds["theta"].values, float)
    ax_phi.plot(file_theta, ds["phi_max"].values, "o", color="C0", ms=4,
                label="file points")
    ax_phi.plot(file_theta, ds["phi_bar"].values, "s", color="C1", ms=4)
    ax_phi.set_xlabel(r"inclination $\theta$ [deg]")
    ax_phi.set_ylabel(r"volume fraction $\phi$ [-]")

    ok = (y_m > 0) & (y_m < 1)
    ax_ym.plot(theta[ok], y_m[ok], color="C2", label=r"$y^*_m$ from (7a), (8)")
    ax_ym.axhspan(*PAPER_Y_M_BAND, color="C3", alpha=0.15,
                  label=r"paper: $y^*_m$ in 0.90-0.93 for $\theta$ = 12-36$^\circ$")
    ax_ym.hlines(PAPER_Y_M_BAND, *PAPER_THETA_RANGE, colors="C3", linestyles=":",
                 linewidth=1.0)
    if "y_m" in ds and ds["y_m"].dims == ("theta",):
        mask = usable_mask(ds, "closure_status")
        values = np.asarray(ds["y_m"].values, float)
        keep = np.isfinite(values) if mask is None else mask & np.isfinite(values)
        ax_ym.plot(file_theta[keep], values[keep], "o", color="C2", ms=4, label="file points")
    ax_ym.set_xlabel(r"inclination $\theta$ [deg]")
    ax_ym.set_ylabel(r"matching point $y^*_m$ [-]")
    # headroom above y_m = 1 keeps the legend off the curve
    ax_ym.set_ylim(0.80, 1.075)

    for ax in (ax_phi, ax_ym):
        ax.set_xlim(theta[0], theta[-1])
        if np.isfinite(theta_star):
            ax.axvspan(theta[0], theta_star, color="0.85", zorder=0)
            ax.axvline(theta_star, color="0.4", linestyle="--", linewidth=1.0)
    if np.isfinite(theta_star):
        for ax, y_text in ((ax_phi, 0.56), (ax_ym, 0.83)):
            ax.text(0.5 * (theta[0] + theta_star), y_text,
                    "no\ncompressible\nsolution:\n" + r"$\bar\phi \geq \phi_{max}$" + "\nbelow\n"
                    + f"{theta_star:.2f}$^\\circ$", ha="center", va="bottom", fontsize=7)
    ax_phi.legend(loc="upper right")
    ax_phi.set_ylim(0.52, 0.92)
    ax_ym.legend(loc="upper right", fontsize=7.5)
    panel_label(ax_phi, "(a)")
    panel_label(ax_ym, "(b)")
    return fig
