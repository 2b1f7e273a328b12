"""The figure functions on real sweep files: labelled axes, legends, flagged points left out."""

import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from granflow_cli.model.status import Status
from granflow_cli.plot import FIGURES, FigureDataError, no_solution_threshold, save_figure
from granflow_cli.sweep.config import Closure


def _open(path):
    return xr.open_dataset(path)


@pytest.mark.parametrize("figure, source", [("closures", "phi"), ("phi", "phi"), ("C", "C"),
                                            ("u", "u")])
def test_every_axis_is_labelled_and_the_file_is_written(figure, source, result_files, tmp_path):
    with _open(result_files[source]) as ds:
        fig = FIGURES[figure](ds)
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.has_data()]
    assert axes
    for ax in axes:
        assert ax.get_xlabel() and ax.get_ylabel(), (figure, ax.get_title())
    assert any(ax.get_legend() is not None for ax in fig.axes) or fig.legends
    for suffix in (".png", ".pdf"):
        path = save_figure(fig, tmp_path / f"{figure}{suffix}")
        assert path.stat().st_size > 5000


def test_phi_figure_leaves_out_the_inclination_without_a_solution(result_files):
    with _open(result_files["phi"]) as ds:
        assert int(ds["closure_status"].sel(theta=15.0)) == Status.NO_COMPRESSIBLE_SOLUTION
        fig = FIGURES["phi"](ds)
    asym, numerical = fig.axes[0], fig.axes[1]
    # one line per drawable theta: 25 deg only; 15 deg is named in a note instead
    assert [line.get_label() for line in asym.get_lines()] == ["25$^\\circ$"]
    assert len(numerical.get_lines()) == 1
    assert "no\ncompressible\nsolution" in " ".join(t.get_text() for t in asym.texts)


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


def test_u_figure_has_one_profile_per_ratio_ending_at_one(result_files):
    with _open(result_files["u"]) as ds:
        fig = FIGURES["u"](ds)
        n_ratio = ds.sizes["ratio"]
    lines = [line for line in fig.axes[0].get_lines() if not line.get_label().startswith("_")]
    assert len(lines) == n_ratio
    for line in lines:
        assert line.get_xdata()[-1] == pytest.approx(1.0)  # u/u(1) at the surface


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
