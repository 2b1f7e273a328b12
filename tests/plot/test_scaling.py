"""Figures past a few curves: small multiples, colour scales, thinned axes, rounded labels."""

import re

import numpy as np
import pytest
import xarray as xr

from granflow_cli.model.status import Status
from granflow_cli.plot import FIGURES
from granflow_cli.plot.labels import distinct, name_value, value_label
from granflow_cli.plot.scale import MAX_LEGEND

from .checks import colorbars, curves, legend_texts, legends, panels


def _numbers(text):
    """The numbers written in a label (mathtext and degree signs aside)."""
    return re.findall(r"-?\d+(?:\.\d+)?", text.replace("$^\\circ$", ""))


def test_labels_are_rounded_but_tell_the_values_apart():
    assert value_label("theta", 28.571428571) == "28.6$^\\circ$"
    assert name_value("eta", 6.1025641) == "$\\eta$ = 6.1"
    assert distinct(np.linspace(15.0, 40.0, 15))[:3] == ["15", "16.8", "18.6"]
    # close values get the digits that keep them apart, and no more
    assert distinct([25.0, 25.01, 25.02]) == ["25", "25.01", "25.02"]
    assert distinct([-0.1, -1.0, -1000.0]) == ["-0.1", "-1", "-1000"]  # no 1e+03
    assert distinct([7.3, 7.3]) == ["7.3", "7.3"]


def test_c_figure_of_many_curves_is_a_panel_per_theta_on_a_colour_scale(scaling_files):
    with xr.open_dataset(scaling_files["C_many"]) as ds:
        fig = FIGURES["C"](ds)
        C = ds["C"].transpose("theta", "eta", "ratio").values
        status = ds["status"].transpose("theta", "eta", "ratio").values
        ratio = ds["ratio"].values
        etas = ds["eta"].values
    axes = panels(fig)
    assert len(axes) == 8  # one per theta, 240 curves in all in the file
    # theta from {start, stop, num} labelled rounded: 21.4, not 21.4286
    titles = [ax.get_title() for ax in axes]
    assert titles[1].startswith("$\\theta$ = 21.4$^\\circ$ ($y^*_m$ = ")
    assert all(len(n.replace("-", "").replace(".", "")) <= 3
               for t in titles for n in _numbers(t.split(" (")[0]))
    # 30 eta: a colour scale, no legend per curve; thinned to 24 evenly spaced
    (bar,) = colorbars(fig)
    assert "eta" in bar.get_ylabel()
    assert bar.get_ylim() == pytest.approx((etas.min(), etas.max()))
    assert not any(len(legend_texts(legend)) > 1 for legend in legends(fig))
    assert "showing 24 of 30 values of $\\eta$" in fig.get_suptitle()
    shown = [round(i) for i in np.linspace(0, etas.size - 1, 24)]
    for i, ax in enumerate(axes):
        drawn = curves(ax)
        assert len(drawn) == 24
        for (x, y), j in zip(drawn, shown):  # the file's usable C of that (theta, eta)
            usable = np.isin(status[i, j], (Status.VALID, Status.VALID_ILL_CONDITIONED))
            np.testing.assert_array_equal(x, C[i, j][usable])
            np.testing.assert_array_equal(y, -ratio[usable])
    # and a shared log y axis
    assert {ax.get_yscale() for ax in axes} == {"log"}


def test_c_figure_draws_few_artists_however_large_the_file(scaling_files):
    # 2000 ax.plot calls took 40 s: the curves of a panel are one collection
    with xr.open_dataset(scaling_files["C_many"]) as ds:
        fig = FIGURES["C"](ds)
    for ax in panels(fig):
        assert len(ax.get_lines()) + len(ax.collections) <= 3


def test_c_figure_of_a_few_eta_in_many_panels_has_one_legend(u_files):
    # the u test's grid: 6 theta x 4 eta = 24 curves, 4 per panel, 4 legend entries
    with xr.open_dataset(u_files["grid"]) as ds:
        fig = FIGURES["C"](ds)
    assert len(panels(fig)) == 6
    (legend,) = fig.legends
    assert legend_texts(legend) == ["2", "4", "6", "8"]
    assert legend.get_title().get_text() == "$\\eta$"
    assert all(len(curves(ax)) == 4 for ax in panels(fig))
    assert not colorbars(fig)


def test_c_figure_of_the_paper_keeps_one_axes(result_files):
    with xr.open_dataset(result_files["C"]) as ds:
        fig = FIGURES["C"](ds)
    assert len(panels(fig)) == 1
    assert len(legend_texts(fig.axes[0].get_legend())) == 4 <= MAX_LEGEND


def test_phi_figure_of_many_inclinations_has_a_colour_scale(scaling_files):
    with xr.open_dataset(scaling_files["phi_many"]) as ds:
        fig = FIGURES["phi"](ds)
        theta = ds["theta"].values
        l2 = ds["phi_l2_error"].values
        flagged = ds["closure_status"].values != Status.VALID
    asym, numerical, zoom = panels(fig)
    assert flagged.sum() == 3
    # 17 drawable inclinations: 16 evenly spaced, on a colour scale
    assert len(curves(asym)) == len(curves(numerical)) == 16
    assert len(curves(zoom)) == 32  # (7) and numerical
    assert asym.get_legend() is None and numerical.get_legend() is None
    assert legend_texts(zoom.get_legend()) == ["(7)", "numerical"]
    (bar,) = colorbars(fig)
    assert bar.get_ylim() == pytest.approx((theta[~flagged].min(), theta[~flagged].max()))
    title = fig.get_suptitle()
    assert "showing 16 of 17 inclinations, evenly spaced" in title
    assert "not drawn: 15$^\\circ$, 16.1$^\\circ$, 17.1$^\\circ$ (no compressible solution)" \
        in title
    # the L2 differences as a range, rounded
    (note,) = numerical.texts
    assert f"{np.nanmin(l2[~flagged]):.3f} .. {np.nanmax(l2[~flagged]):.3f}" in note.get_text()


def test_u_figure_labels_are_rounded(u_files, tmp_path):
    # theta from {start = 21, stop = 31, num = 6}: integers; shift them off the grid
    with xr.open_dataset(u_files["grid"]) as ds:
        shifted = ds.assign_coords(theta=ds["theta"] + 1.0 / 7.0)
        fig = FIGURES["u"](shifted)
    titles = [ax.get_title() for ax in panels(fig)]
    assert titles[0] == "$\\theta$ = 21.1$^\\circ$, $\\eta$ = 2"


def test_u_figure_draws_at_most_24_profiles_a_panel(scaling_files):
    with xr.open_dataset(scaling_files["C_many"]) as ds:
        fig = FIGURES["u"](ds)
        n_ratio = ds.sizes["ratio"]
    assert n_ratio == 30
    assert len(panels(fig)) == 12
    counts = [len(curves(ax)) for ax in panels(fig)]
    # 24 ratios evenly spaced in each panel, less the flagged ones (no root at -0.05)
    assert max(counts) == 24 and min(counts) >= 20
    assert "(showing 4 of 8 values of $\\theta$ and 3 of 30 values of $\\eta$ and 24 of 30 " \
        "ratios, evenly spaced)" in fig.get_suptitle()
