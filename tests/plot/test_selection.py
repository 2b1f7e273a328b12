"""``--sel DIM=VALUES``: nearest-value selection on any dimension, and its refusals."""

import numpy as np
import pytest
import xarray as xr

from granflow_cli.io.errors import UserError
from granflow_cli.plot import FIGURES, parse_selection, select

from .checks import curves, panels


def test_parse_selection():
    assert parse_selection(["theta=25", "eta=3,7.3", "ratio=-10:-0.1"]) == {
        "theta": [25.0], "eta": [3.0, 7.3], "ratio": (-10.0, -0.1)}
    assert parse_selection([]) == {}
    assert parse_selection([" eta = 3 , 7.3 "]) == {"eta": [3.0, 7.3]}


@pytest.mark.parametrize("texts, message", [
    (["theta"], "--sel = 'theta': must be DIM=VALUE[,VALUE...] or DIM=LOW:HIGH; e.g. "
                "--sel theta=25 --sel eta=3,7.3 or --sel ratio=-10:-0.1"),
    (["theta="], "must be DIM=VALUE"),
    (["=25"], "must be DIM=VALUE"),
    (["theta=abc"], "--sel = 'theta=abc': 'abc' is not a number; values are numbers in the "
                    "file's units, e.g. --sel theta=25 or --sel theta=3,7.3"),
    (["eta=3,,7"], "'' is not a number"),
    (["eta=nan"], "'nan' is not a number"),
    (["ratio=1:2:3"], "a range is LOW:HIGH with two numbers, e.g. --sel ratio=20:30"),
    (["eta=3", "eta=7.3"], "--sel = 'eta=7.3': eta is selected twice; give all its values "
                           "in one --sel, e.g. --sel eta=3,7.3"),
])
def test_bad_selection_texts_are_refused(texts, message):
    with pytest.raises(UserError) as error:
        parse_selection(texts)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_nearest_values_are_selected_and_said(u_files):
    # theta 21, 23, ..., 31; eta 2, 4, 6, 8
    with xr.open_dataset(u_files["grid"]) as ds:
        chosen, notes = select(ds, parse_selection(["theta=25.4", "eta=3.1,7.3,8"]))
        assert chosen["theta"].values.tolist() == [25.0]
        assert chosen["eta"].values.tolist() == [4.0, 8.0]  # 3.1 -> 4, 7.3 -> 8 once
        assert chosen.sizes["ratio"] == ds.sizes["ratio"]  # untouched
        np.testing.assert_array_equal(chosen["u"].values,
                                      ds["u"].sel(theta=[25.0], eta=[4.0, 8.0]))
        assert notes == ["theta = 25 (nearest to 25.4)",
                         "eta = 4 (nearest to 3.1), 8 (nearest to 7.3)"]
        exact, notes = select(ds, parse_selection(["eta=2,8"]))
        assert notes == [] and exact["eta"].values.tolist() == [2.0, 8.0]
        ranged, _ = select(ds, parse_selection(["ratio=-0.5:-20"]))
        values = ranged["ratio"].values
        assert values.size and np.all((values >= -20) & (values <= -0.5))
        assert values.size == int(np.count_nonzero((ds.ratio >= -20) & (ds.ratio <= -0.5)))


def test_a_selection_restricts_what_the_figure_draws(u_files):
    # `granflow plot grid.nc --figure u --sel theta=25 --sel eta=3,7.3`: 2 panels of 24
    with xr.open_dataset(u_files["grid"]) as ds:
        chosen, _ = select(ds, parse_selection(["theta=25", "eta=3,7.3"]))
        fig = FIGURES["u"](chosen)
        n_ratio = ds.sizes["ratio"]
    drawn = panels(fig)
    # eta 3 lies halfway between 2 and 4: the first of the two
    assert [ax.get_title() for ax in drawn] == ["$\\eta$ = 2", "$\\eta$ = 8"]
    assert "$\\theta$ = 25$^\\circ$" in fig.get_suptitle()
    assert all(len(curves(ax)) == n_ratio for ax in drawn)


@pytest.mark.parametrize("texts, message", [
    (["tehta=25"], "--sel = 'tehta=25': the file has no dimension 'tehta' (did you mean "
                   "theta? its dimensions: theta(6), y(11), eta(4), ratio(9)); e.g. "
                   "--sel theta=25"),
    (["y_m=0.92"], "--sel = 'y_m=0.92': y_m is not a dimension of this file; it varies "
                   "along theta: select theta instead, e.g. --sel theta=21"),
    (["theta=100"], "--sel = 'theta=100': outside the file's theta: 21, 23, 25, 27, 29, 31"),
    (["eta=-1"], "outside the file's eta: 2, 4, 6, 8"),
    (["theta=40:50"], "--sel = 'theta=40:50': no theta value of the file lies in 40 .. 50"),
])
def test_selections_the_file_cannot_meet_are_refused(u_files, texts, message):
    with xr.open_dataset(u_files["grid"]) as ds, pytest.raises(UserError) as error:
        select(ds, parse_selection(texts))
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_a_single_valued_axis_takes_only_its_value(result_files):
    # the u file: y_m = 0.92 and eta = 7.3 only
    with xr.open_dataset(result_files["u"]) as ds:
        assert select(ds, {"eta": [7.3]})[0].sizes["eta"] == 1
        with pytest.raises(UserError, match="outside the file's eta: 7.3 only"):
            select(ds, {"eta": [7.0]})


def test_one_ratio_gives_points_not_invisible_curves(result_files, u_files):
    # --sel ratio=-1: one C per (y_m, eta); a one-point line would draw nothing
    with xr.open_dataset(result_files["C"]) as ds:
        chosen, _ = select(ds, {"ratio": [-1.0]})
        fig = FIGURES["C"](chosen)
        C = chosen["C"].transpose("y_m", "eta", "ratio").values
    lines = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("$")]
    assert len(lines) == 4 and all(line.get_marker() not in ("None", None) for line in lines)
    assert sorted(line.get_xdata()[0] for line in lines) == pytest.approx(sorted(C.ravel()))
    # small multiples on a colour scale: the points as one scatter per panel
    with xr.open_dataset(u_files["grid"]) as ds:
        many = xr.concat([ds.assign_coords(eta=ds.eta + k / 10) for k in range(3)], "eta",
                         data_vars="minimal", coords="minimal", compat="override")
        chosen, _ = select(many, {"ratio": [-1.0]})
        fig = FIGURES["C"](chosen)
    assert all(len(ax.collections[0].get_offsets()) == 12 for ax in panels(fig))


@pytest.mark.parametrize("figure", ["phi", "u"])
def test_a_profile_figure_of_one_height_is_refused(u_files, figure):
    with xr.open_dataset(u_files["default"]) as ds:
        chosen, _ = select(ds, {"y": [0.5]})
        with pytest.raises(UserError) as error:
            FIGURES[figure](chosen)
        assert FIGURES[figure](select(ds, {"y": (0.5, 1.0)})[0]) is not None
    assert str(error.value) == (f"--figure = {figure!r}: draws profiles over y and the file "
                                "(after any --sel) has 1 value of y; keep a range, e.g. "
                                "--sel y=0.5:1")
