"""The figure functions on real sweep files: labelled axes, legends, flagged points left out."""

import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from granflow_cli.io.reader import normalized
from granflow_cli.model.status import Status
from granflow_cli.plot import FIGURES, FigureDataError, no_solution_threshold, save_figure
from granflow_cli.sweep.config import Closure

from .checks import MAX_LEGEND_ENTRIES, assert_inside_the_figure, legend_texts, legends


def _open(path):
    return xr.open_dataset(path)


FIGURE_CASES = [("closures", "phi"), ("phi", "phi"), ("C", "C"), ("u", "u"), ("u", "default"),
                ("u", "grid"), ("u", "flagged"), ("C", "default"), ("C", "grid"),
                ("C", "C_many"), ("u", "C_many"), ("phi", "phi_many"),
                ("closures", "phi_many"), ("u_full", "full_paper"), ("u_full", "full_map"),
                ("regime", "full_map")]


def _labelled(ax, axes, which):
    """``ax`` has its x (y) label, or shares the axis with the labelled panel of its column
    (row) -- small multiples label the outer panels only."""
    if (ax.get_xlabel() if which == "x" else ax.get_ylabel()):
        return True
    span = "colspan" if which == "x" else "rowspan"
    siblings = (ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
                ).get_siblings(ax)
    mine = getattr(ax.get_subplotspec(), span)
    return any(getattr(other.get_subplotspec(), span) == mine and
               (other.get_xlabel() if which == "x" else other.get_ylabel())
               for other in siblings if other in axes and other.get_subplotspec())


@pytest.mark.parametrize("figure, source", FIGURE_CASES)
def test_every_axis_is_labelled_and_the_file_is_written(figure, source, any_file, tmp_path):
    with _open(any_file(source)) as ds:
        fig = FIGURES[figure](ds)
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.has_data() and ax.get_label() != "<colorbar>"]
    assert axes
    for ax in axes:
        assert _labelled(ax, fig.axes, "x") and _labelled(ax, fig.axes, "y"), \
            (figure, ax.get_title())
    # a legend, or a colour scale for the ratios
    assert any(ax.get_legend() is not None for ax in fig.axes) or fig.legends or \
        any(ax.get_label() == "<colorbar>" for ax in fig.axes)
    # .pdf and .svg are written by the command's tests (tests/cli/test_bench_plot_report.py)
    path = save_figure(fig, tmp_path / f"{figure}.png")
    assert path.stat().st_size > 5000


@pytest.mark.parametrize("figure, source", FIGURE_CASES)
def test_nothing_is_clipped_by_the_figure_edge_and_every_legend_is_short(figure, source,
                                                                        any_file):
    with _open(any_file(source)) as ds:
        fig = FIGURES[figure](ds)
    assert_inside_the_figure(fig, (figure, source))
    # beyond a few curves a colour scale or small multiples, never a legend per curve
    for legend in legends(fig):
        assert len(legend_texts(legend)) <= MAX_LEGEND_ENTRIES, (figure, source)


def test_phi_figure_leaves_out_the_inclination_without_a_solution(result_files):
    with _open(result_files["phi"]) as ds:
        assert int(ds["closure_status"].sel(theta=15.0)) == Status.NO_COMPRESSIBLE_SOLUTION
        fig = FIGURES["phi"](ds)
    asym, numerical = fig.axes[0], fig.axes[1]
    # one line per drawable theta: 25 deg only; 15 deg is named in a note instead
    assert [line.get_label() for line in asym.get_lines()] == ["25$^\\circ$"]
    assert len(numerical.get_lines()) == 1
    assert fig.get_suptitle() == "not drawn: 15$^\\circ$ (no compressible solution)"


def test_c_figure_draws_only_points_with_a_root(result_files):
    with _open(result_files["C"]) as ds:
        status = ds["status"].values
        fig = FIGURES["C"](ds)
        usable = (status == Status.VALID) | (status == Status.VALID_ILL_CONDITIONED)
        C = ds["C"].values
    ax = fig.axes[0]
    lines = [line for line in ax.get_lines() if line.get_label().startswith("$\\eta$")]
    assert len(lines) == 4  # 2 eta x 2 y_m
    drawn = sum(len(line.get_xdata()) for line in lines)
    assert drawn == int(np.count_nonzero(usable)) < status.size  # the no_root points are out
    # and the drawn C values are the file's
    assert sorted(np.concatenate([line.get_xdata() for line in lines])) == \
        pytest.approx(sorted(C[usable]))
    assert ax.get_yscale() == "log"


def _profiles(ax):
    return [line for line in ax.get_lines() if not line.get_label().startswith("_")
            or line.get_label() == "_nolegend_"]


def _panels(fig):
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]


def test_u_figure_has_one_profile_per_ratio_ending_at_one(result_files):
    # configs/fig7_u.toml's kind of file: the paper's figure 7, one axes
    with _open(result_files["u"]) as ds:
        fig = FIGURES["u"](ds)
        n_ratio = ds.sizes["ratio"]
    assert len(_panels(fig)) == 1
    lines = _profiles(fig.axes[0])
    assert len(lines) == n_ratio
    for line in lines:
        assert line.get_xdata()[-1] == pytest.approx(1.0)  # u/u(1) at the surface
    assert fig.axes[0].get_legend().get_title().get_text().endswith("($y^*_m$ = 0.92, "
                                                                    "$\\eta$ = 7.3)")


def test_u_figure_of_the_quick_start_has_a_panel_per_theta_and_eta(u_files):
    # `make run` then `granflow plot outputs/default.nc --figure u`: 18 profiles, which in
    # one axes were a tangle; one panel per (theta, eta), three profiles in each
    with _open(u_files["default"]) as ds:
        fig = FIGURES["u"](ds)
        thetas, etas = ds.theta.values, ds.eta.values
        y_m = ds.y_m.values
        expected = normalized(ds).values
    panels = _panels(fig)
    assert len(panels) == len(thetas) * len(etas) == 6
    titles = [ax.get_title() for ax in panels]
    assert titles == [f"$\\theta$ = {t:g}$^\\circ$, $\\eta$ = {e:g}" for t in thetas
                      for e in etas]
    for k, ax in enumerate(panels):
        i, j = divmod(k, len(etas))
        lines = _profiles(ax)
        assert [line.get_label() for line in lines] == ["-0.1", "-1", "-10"]
        for r, line in enumerate(lines):  # the file's profiles, in place
            np.testing.assert_array_equal(line.get_xdata(), expected[i, j, r])
        # the matching point of the panel's theta, marked and labelled
        assert [line.get_ydata()[0] for line in ax.get_lines()
                if line.get_linestyle() == ":"] == [pytest.approx(y_m[i])]
        assert f"$y^*_m$ = {y_m[i]:.3g}" in [t.get_text() for t in ax.texts]
    (legend,) = fig.legends  # one legend for every panel, outside them
    assert [t.get_text() for t in legend.get_texts()] == ["-0.1", "-1", "-10"]
    # labels on the outer panels: x on the bottom row, y on the left column
    assert [bool(ax.get_xlabel()) for ax in panels] == [False] * 4 + [True] * 2
    assert [bool(ax.get_ylabel()) for ax in panels] == [True, False] * 3


def test_u_figure_of_a_large_sweep_shows_evenly_spaced_panels_and_a_colour_scale(u_files):
    with _open(u_files["grid"]) as ds:
        fig = FIGURES["u"](ds)
        n_ratio = ds.sizes["ratio"]
    panels = _panels(fig)
    assert len(panels) == 4 * 3  # of 6 x 4
    titles = [ax.get_title() for ax in panels]
    assert titles[0] == "$\\theta$ = 21$^\\circ$, $\\eta$ = 2"  # first and last values kept
    assert titles[-1] == "$\\theta$ = 31$^\\circ$, $\\eta$ = 8"
    assert "showing 4 of 6 values of $\\theta$ and 3 of 4 values of $\\eta$" in \
        fig.get_suptitle()
    assert all(len(_profiles(ax)) == n_ratio for ax in panels)
    assert not fig.legends  # 9 ratios: a colour scale instead of a legend
    (bar,) = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert bar.get_xscale() == "log" and "[-]" in bar.get_xlabel()


def test_u_figure_names_what_it_leaves_out(u_files):
    with _open(u_files["flagged"]) as ds:
        fig = FIGURES["u"](ds)
    first, second = _panels(fig)
    assert _profiles(first) == [] and "no compressible solution" in first.texts[0].get_text()
    assert [line.get_label() for line in _profiles(second)] == ["-1"]
    assert fig.get_suptitle().endswith(
        "not drawn: every ratio (no compressible solution) at $\\theta$ = 15$^\\circ$; "
        "ratio -0.02 (no root) at $\\theta$ = 25$^\\circ$")
    assert "$\\eta$ = 3" in fig.get_suptitle().splitlines()[0]  # the fixed axis, once


@pytest.mark.parametrize("figure, source, missing", [("phi", "C", "theta"), ("C", "phi", "eta"),
                                                     ("u", "phi", "ratio"),
                                                     ("closures", "u", "theta")])
def test_a_figure_the_file_has_no_axes_for_is_a_user_error(figure, source, missing,
                                                           result_files):
    with _open(result_files[source]) as ds, pytest.raises(FigureDataError) as error:
        FIGURES[figure](ds)
    assert f"no dimension {missing!r}" in str(error.value)
    assert "\n" not in str(error.value)


def test_no_solution_threshold_follows_the_closure_coefficients():
    # the paper's fits: phi_bar = phi_max at tan(theta) = 0.0457 / 0.14
    assert no_solution_threshold() == pytest.approx(math.degrees(math.atan(0.0457 / 0.14)),
                                                    rel=1e-12)
    shifted = Closure(phi_bar_intercept=0.95)
    assert no_solution_threshold(shifted) == pytest.approx(
        math.degrees(math.atan((0.95 - 0.9356) / 0.14)), rel=1e-12)
    # parallel fits never cross
    assert math.isnan(no_solution_threshold(Closure(phi_bar_slope=-0.3929)))


def test_the_closures_figure_draws_the_files_numbers_not_its_text(tmp_path):
    """The fits come from the file's numeric attributes: an unknown key in its config text
    changes nothing, and a file without them is refused in one line, not drawn with the
    defaults (the paper's phi_bar intercept 0.9813 instead of the file's 0.99)."""
    from granflow_cli import run

    ds = run("[sweep]\ntheta = [20.0, 30.0]\n[grid]\nn_y = 11\n[closure]\n"
             "phi_bar_intercept = 0.99\n")
    assert ds.attrs["closure_phi_bar_intercept"] == 0.99
    ds.attrs["config"] += "[closure]\nunknown_key = 1\n"  # no longer parses
    threshold = no_solution_threshold(Closure(phi_bar_intercept=0.99))
    fig = FIGURES["closures"](ds)
    drawn = [line for ax in fig.axes for line in ax.get_lines()
             if np.allclose(line.get_xdata(), threshold)]
    assert drawn  # the no-solution line at the file's 19.94 deg, not the defaults' 18.08
    assert abs(threshold - no_solution_threshold()) > 1.0
    del ds.attrs["closure_phi_bar_intercept"]
    with pytest.raises(FigureDataError) as error:
        FIGURES["closures"](ds)
    assert "no closure_phi_bar_intercept attribute" in str(error.value)
    assert "\n" not in str(error.value)
