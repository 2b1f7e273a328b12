"""The full model's figures on real sweep files: u_full (4b) against (12), and the regime map.

Each figure is checked against the file it is drawn from and against what the figure code
did not compute: the file's statuses read directly, (12) from u_profile, an L2 norm by
the trapezoid rule on the file's heights.
"""

import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import QuadMesh

from granflow_cli.model.status import Status
from granflow_cli.model.velocity import u_profile
from granflow_cli.plot import FIGURES, FigureDataError, select
from granflow_cli.plot.u_full import MAX_CURVES, analytic_profile

from .checks import MAX_LEGEND_ENTRIES, assert_inside_the_figure, legend_texts, legends


def _open(path):
    return xr.open_dataset(path)


def _solid(ax):
    return [line for line in ax.get_lines() if line.get_linestyle() == "-"
            and not line.get_label().startswith("_")]


def _dashed(ax):
    return [line for line in ax.get_lines() if line.get_linestyle() == "--"]


def _data_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() not in ("<colorbar>", "<legend>")]


@pytest.mark.parametrize("figure, source", [("u_full", "full_paper"), ("u_full", "full_map"),
                                            ("regime", "full_map")])
def test_nothing_past_the_edge_and_short_legends(figure, source, full_files):
    with _open(full_files[source]) as ds:
        fig = FIGURES[figure](ds)
    assert_inside_the_figure(fig, (figure, source))
    assert legends(fig)
    for legend in legends(fig):
        assert len(legend_texts(legend)) <= MAX_LEGEND_ENTRIES, (figure, source)
    axes = _data_axes(fig)
    assert all(ax.get_xlabel() for ax in axes) and axes[0].get_ylabel()


def test_u_full_draws_the_files_profiles_and_12_at_the_full_models_ratio(full_files):
    with _open(full_files["full_paper"]) as ds:
        fig = FIGURES["u_full"](ds)
        y = ds["y"].values
        u_full = ds["u_full_normalized"].transpose("y_m", "eta", "y").values.reshape(-1, y.size)
        flat = ds[["C_at_ratio_full", "ratio_full", "u_l2_error"]].stack(k=("y_m", "eta"))
        y_m, eta = flat["y_m"].values, flat["eta"].values
        C, ratio, l2 = (flat[v].values for v in ("C_at_ratio_full", "ratio_full", "u_l2_error"))
    (ax,) = _data_axes(fig)
    solid, dashed = _solid(ax), _dashed(ax)
    # 10 entries: 8 evenly spaced drawn, said in the title
    shown = [0, 1, 3, 4, 5, 6, 8, 9]
    assert len(solid) == len(dashed) == MAX_CURVES == len(shown)
    assert "showing 8 of 10 entries, evenly spaced" in fig.get_suptitle()
    for line, k in zip(solid, shown):
        np.testing.assert_array_equal(line.get_xdata(), u_full[k])  # the file's profile
        np.testing.assert_array_equal(line.get_ydata(), y)
        assert f"$L^2$ = {l2[k]:.3g}" in line.get_label()
    for line, k in zip(dashed, shown):
        heights, drawn = line.get_ydata(), line.get_xdata()
        assert set(y) <= set(heights)  # the file's heights and the layers' points
        # (12) at the full model's own ratio: u_profile at C_at_ratio_full, over its u(1)
        expected = u_profile(heights, C[k], eta[k], y_m[k], ratio=ratio[k])
        expected = expected / u_profile(np.array([1.0]), C[k], eta[k], y_m[k], ratio=ratio[k])
        np.testing.assert_allclose(drawn, expected, rtol=1e-12, atol=1e-14)
        # the drawn pair is the pair the file compared: a trapezoid L2 on the 201 heights
        at_y = np.interp(y, heights, drawn)
        trapezoid = math.sqrt(np.trapezoid((at_y - u_full[k]) ** 2, y)
                              / np.trapezoid(u_full[k] ** 2, y))
        assert trapezoid == pytest.approx(l2[k], rel=0.02)


def test_u_full_of_both_phis_leaves_out_and_names_the_flagged_entries(full_files):
    with _open(full_files["full_map"]) as ds:
        fig = FIGURES["u_full"](ds)
        status = ds["velocity_status_bvp"].transpose("theta", "l").values
        u_bvp = ds["u_full_bvp_normalized"].transpose("theta", "l", "y").values
        u_7 = ds["u_full_normalized"].transpose("theta", "eta", "y").values
        C_bvp = ds["C_at_ratio_full_bvp"].transpose("theta", "l").values
    asym, numerical = _data_axes(fig)
    assert asym.get_title(loc="left").startswith("(a) on the asymptotic")
    assert numerical.get_title(loc="left").startswith("(b) on the numerical")
    # phi (7): every theta (eta 3 only, said once in the panel title)
    assert [tuple(line.get_xdata()) for line in _solid(asym)] == \
        [tuple(u) for u in u_7[:, 0]]
    assert "$\\eta$ = 3" in asym.get_title(loc="left")
    # numerical phi: exactly the monotone entries, read off the statuses here
    monotone = np.isin(status, [Status.VALID, Status.NO_ROOT_AT_RATIO_FULL,
                                Status.OUTER_NOT_MONOTONE, Status.NOT_RESOLVED])
    drawn = [tuple(line.get_xdata()) for line in _solid(numerical)]
    assert drawn == [tuple(u_bvp[i, j]) for i, j in zip(*np.nonzero(monotone))]
    assert len(drawn) == 4  # 21 and 21.6 deg at l* = 1, 30
    # (12) only where it has a C
    assert len(_dashed(numerical)) == int(np.count_nonzero(monotone & np.isfinite(C_bvp)))
    title = fig.get_suptitle()
    assert "(b) not drawn (flow reversal): 5 entries" in title
    assert "(b) not drawn (eta undefined): $\\theta$ = 20.7$^\\circ$, $\\ell^*$ = 0.03" in title
    assert "(b) (12) not drawn (no root at ratio full): $\\theta$ = 21$^\\circ$" in title
    assert "(b) (12) drawn though $\\eta L \\geq \\pi$" in title


def test_u_full_follows_a_selection(full_files):
    with _open(full_files["full_map"]) as ds:
        chosen, _ = select(ds, {"theta": [21.6], "l": [1.0, 30.0]})
        fig = FIGURES["u_full"](chosen)
        expected = ds["u_full_bvp_normalized"].sel(theta=21.6).transpose("l", "y").values[1:]
    numerical = _data_axes(fig)[1]
    assert [tuple(line.get_xdata()) for line in _solid(numerical)] == \
        [tuple(u) for u in expected]
    assert "$\\theta$ = 21.6$^\\circ$" in numerical.get_title(loc="left")


def test_analytic_profile_switches_to_the_layer_quadrature_at_large_C():
    from granflow_cli.model.full_velocity import u12_layers

    y = np.linspace(0.0, 1.0, 11)
    # C = 2.2e5 at eta 2.2e4, y_m 0.966: u_profile has no panels for it, u12_layers does
    C, eta, y_m, ratio = 217842.0, 22000.0, 0.966, -0.5
    assert not np.all(np.isfinite(u_profile(y, C, eta, y_m, ratio=ratio)))
    layers = u12_layers(np.append(y, 1.0), C, eta, y_m, ratio)
    np.testing.assert_allclose(analytic_profile(y, C, eta, y_m, ratio),
                               layers[:-1] / layers[-1], rtol=1e-13)


def _cells(fig):
    (mesh,) = [c for c in _data_axes(fig)[0].collections if isinstance(c, QuadMesh)]
    return np.asarray(mesh.get_array())


def test_regime_map_cells_l_min_and_edges_are_the_files(full_files):
    with _open(full_files["full_map"]) as ds:
        fig = FIGURES["regime"](ds)
        status = ds["velocity_status_bvp"].transpose("theta", "l").values
        zero = ds["full_first_zero_bvp"].transpose("theta", "l").values
        theta, l_values = ds["theta"].values, ds["l"].values
        eta = ds["eta_bvp"].values
    ax = _data_axes(fig)[0]
    assert ax.get_yscale() == "log"
    # cells, (l, theta) as drawn: 0 monotone, 1 reversal, 2 the one other flag
    expected = np.where(np.isfinite(zero), 1, np.where(status == Status.ETA_UNDEFINED, 2, 0))
    np.testing.assert_array_equal(_cells(fig).reshape(l_values.size, theta.size), expected.T)
    # l*_min: per theta the least l* whose status is a monotone one, looked up here
    (l_min_line,) = [line for line in ax.get_lines() if line.get_marker() == "o"]
    lookup = [(t, min(l for l, s in zip(l_values, row) if s in (14, 15)))
              for t, row in zip(theta, status) if any(s in (14, 15) for s in row)]
    assert list(zip(l_min_line.get_xdata(), l_min_line.get_ydata())) == lookup
    # the upper edge lies between the last theta with a monotone cell and the next
    texts = legend_texts(fig.legends[0])
    assert "upper edge of the band: in 21.6-22.4$^\\circ$ (file's grid)" in texts
    # no flow below tan(theta) = mu_s = 0.38 of the file's config
    lower = math.degrees(math.atan(0.38))
    assert [line.get_xdata()[0] for line in ax.get_lines() if line.get_linestyle() == ":"] \
        == [pytest.approx(lower)]
    assert f"$\\tan\\theta = \\mu_s$: {lower:.2f}$^\\circ$ (no flow below)" in texts
    # eta contours at decades (or 1-2-5) strictly inside the file's eta_bvp
    (contours,) = [c for c in ax.collections if hasattr(c, "levels")]
    levels = 10.0 ** np.asarray(contours.levels)
    assert levels.size and np.all((levels > np.nanmin(eta)) & (levels < np.nanmax(eta)))
    mantissa = levels / 10.0 ** np.floor(np.log10(levels))
    assert set(np.round(mantissa, 9)) <= {1.0, 2.0, 5.0}
    assert "$\\mu_s$ = 0.38" in ax.get_title()


def test_regime_draws_a_given_edge_and_l_min_curve(full_files):
    with _open(full_files["full_map"]) as ds:
        fig = FIGURES["regime"](ds, upper_edge=22.164, l_star_min=[(21.0, 0.03), (21.6, 0.07)])
    ax = _data_axes(fig)[0]
    edges = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert [line.get_xdata()[0] for line in edges] == [22.164]
    (curve,) = [line for line in ax.get_lines() if line.get_color() == "C3"
                and line.get_linestyle() == "-"]
    assert curve.get_xdata().tolist() == [21.0, 21.6]
    assert curve.get_ydata().tolist() == [0.03, 0.07]
    assert "upper edge of the band: 22.164$^\\circ$ (root-finding)" in \
        legend_texts(fig.legends[0])


def test_regime_of_one_l_row_after_a_selection(full_files):
    with _open(full_files["full_map"]) as ds:
        chosen, _ = select(ds, {"l": [1.0]})
        fig = FIGURES["regime"](chosen)
    assert _cells(fig).size == 4
    assert_inside_the_figure(fig, "regime, one l*")


@pytest.mark.parametrize("figure, source, message", [
    ("regime", "phi", "the file has no dimension 'l'"),
    ("regime", "l_only", "no variable 'velocity_status_bvp'"),
    ("regime", "full_paper", "no dimension 'theta' and no dimension 'l'"),
    ("u_full", "C", "no variable 'u_full_normalized' and no variable 'u_full_bvp_normalized'"),
    ("u_full", "l_only", "[velocity] model = \"full\" or \"both\""),
])
def test_files_without_the_figures_data_are_refused_in_one_line(figure, source, message,
                                                                 any_file):
    with _open(any_file(source)) as ds, pytest.raises(FigureDataError) as error:
        FIGURES[figure](ds)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_u_full_of_one_height_is_refused(full_files):
    with _open(full_files["full_paper"]) as ds, pytest.raises(FigureDataError) as error:
        FIGURES["u_full"](select(ds, {"y": [0.5]})[0])
    assert "--sel y=0.5:1" in str(error.value)


def test_regime_reads_mu_s_from_the_files_number_and_stops_without_it(full_files):
    with _open(full_files["full_map"]) as ds:
        assert ds.attrs["material_mu_s"] == 0.38
        ds.attrs["config"] = ds.attrs["config"].replace("0.38", "0.5")  # the text is not read
        fig = FIGURES["regime"](ds)
        assert "$\\mu_s$ = 0.38" in fig.axes[0].get_title()
        del ds.attrs["material_mu_s"]
        with pytest.raises(FigureDataError) as error:
            FIGURES["regime"](ds)
    assert "no material_mu_s attribute" in str(error.value) and "\n" not in str(error.value)
