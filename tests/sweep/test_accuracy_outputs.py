"""The error bounds in a sweep's file: beside their variables (CF ancillary_variables),
removable by ``[output] variables``, equal to direct calls of the physics; ``[accuracy]
rtol`` recorded in the solver attributes and passed to the solves."""

import numpy as np
import xarray as xr

from granflow_cli.model.accuracy import resolve_points
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep

from ..results import map_config

TEXT = """
[sweep]
y_m = [0.85, 0.93]
eta = [3.0, 7.3]
ratio = [-0.1, -10.0, -1e4]
[grid]
n_y = 21
[velocity]
model = "both"
[compute]
scheduler = "synchronous"
"""


def run(tmp_path, text, name="out.nc"):
    config = parse_config(text, source="t.toml", output_path=tmp_path / name)
    run_sweep(config)
    with xr.open_dataset(tmp_path / name) as ds:
        return config, ds.load()


def test_bounds_are_written_beside_their_variables_and_equal_direct_calls(tmp_path):
    config, ds = run(tmp_path, TEXT + "[accuracy]\nrtol = 1e-6\n")
    for name, bound in (("C", "C_error_bound"), ("u", "u_error_bound"),
                        ("ratio_full", "ratio_full_error_bound")):
        assert ds[name].attrs["ancillary_variables"] == bound
        assert ds[bound].attrs["units"] == "1"
        assert "not numerical errors" in ds[bound].attrs["description"]
    assert "not a numerical error" in ds.u_l2_error.attrs["description"]
    assert "accuracy.rtol = 1e-06" in ds.attrs["C_solver"]
    assert "panels of width x rate 9.5" in ds.attrs["velocity_solver"]
    assert "accuracy.rtol = 1e-06" in ds.attrs["full_velocity_solver"]
    assert "not_resolved" in ds.status.attrs["flag_meanings"]
    # the file's dims: (y_m, eta, ratio)
    M, E, R = np.meshgrid([0.85, 0.93], [3.0, 7.3], [-0.1, -10.0, -1e4], indexing="ij")
    direct = resolve_points(ds.y.values, E.ravel(), M.ravel(), R.ravel(), -1.0, 1e-6)
    np.testing.assert_array_equal(ds.C.values.ravel(), direct["C"])
    np.testing.assert_array_equal(ds.C_error_bound.values.ravel(), direct["C_error_bound"])
    np.testing.assert_array_equal(ds.u_error_bound.values.ravel(), direct["u_error_bound"])
    np.testing.assert_array_equal(ds.u.values.reshape(-1, ds.y.size), direct["u"])
    assert np.all(ds.u_error_bound.values <= 1e-6)
    full = full_velocity_asymptotic(ds.y.values, E[:, :, 0].ravel(), M[:, :, 0].ravel())
    np.testing.assert_array_equal(ds.ratio_full_error_bound.values.ravel(),
                                  full.ratio_full_error_bound)


def test_without_accuracy_the_values_are_the_same_and_the_bounds_are_added(tmp_path):
    _, plain = run(tmp_path, TEXT, "plain.nc")
    _, chosen = run(tmp_path, TEXT + '[output]\nvariables = ["C", "u", "ratio_full"]\n',
                    "chosen.nc")
    for name in ("C", "u", "ratio_full"):
        np.testing.assert_array_equal(plain[name].values, chosen[name].values)
        assert "ancillary_variables" not in chosen[name].attrs
    assert "C_error_bound" in plain and "C_error_bound" not in chosen
    assert "u_error_bound" not in chosen and "ratio_full_error_bound" not in chosen
    assert "accuracy" not in plain.attrs["C_solver"]
    assert "accuracy" not in plain.attrs["velocity_solver"]


def test_u_error_bound_alone_computes_u_for_it(tmp_path):
    _, ds = run(tmp_path, TEXT + '[output]\nvariables = ["u_error_bound"]\n')
    assert "u" not in ds and np.all(np.isfinite(ds.u_error_bound.values))


MAP = map_config("[25.0, 31.0]", "[0.01, 1.0]")


def test_the_numerical_outputs_are_held_to_rtol_against_the_second_methods(tmp_path):
    # solve_bvp at tol 1e-10 and the Chebyshev velocity on it: the valid entries of a
    # sweep at rtol 1e-3 are within it, and so are their bounds
    from granflow_cli.bvp import solve_phi
    from granflow_cli.bvp.velocity import solve_full_velocity
    from granflow_cli.model.closures import phi_bar, phi_max

    _, ds = run(tmp_path, MAP + "[accuracy]\nrtol = 1e-3\n")
    for name in ("phi_bvp", "alpha_star", "eta_bvp", "ratio_full_bvp", "u_full_bvp"):
        assert ds[name].attrs["ancillary_variables"] == name + "_error_bound"
    assert "accuracy.rtol = 0.001" in ds.attrs["full_velocity_bvp_solver"]
    y = ds["y"].values
    for i, theta in enumerate(ds["theta"].values):
        for j, l_star in enumerate(ds["l"].values):
            assert int(ds["phi_bvp_status"][i, j]) == 0
            assert int(ds["velocity_status_bvp"][i, j]) in (0, 13, 14, 15)  # solved
            ref = solve_phi(float(phi_max(theta)), float(phi_bar(theta)), float(l_star), y=y,
                            tol=1e-10, solver="scipy")
            full = solve_full_velocity(ref, float(theta), 0.38, y=y, method="reference")
            alpha_error = abs(float(ds["alpha_star"][i, j]) / ref.alpha_star - 1.0)
            u_error = np.max(np.abs(ds["u_full_bvp_normalized"][i, j].values
                                    - full.u_normalized))
            assert alpha_error <= float(ds["alpha_star_error_bound"][i, j]) <= 1e-3
            assert u_error <= float(ds["u_full_bvp_error_bound"][i, j]) <= 1e-3


def test_an_entry_beyond_float64_is_not_resolved_with_its_reason(tmp_path):
    # rtol 1e-13: the march's rounding (~1e-11 on the ratio) is above it, even after the
    # finer solve: the velocity is not_resolved, its bounds and rtol in the flag's messages
    _, ds = run(tmp_path, MAP.replace("l = [0.01, 1.0]", "l = [1.0]")
                .replace("theta = [25.0, 31.0]", "theta = [25.0]") + "[accuracy]\nrtol = 1e-13\n")
    assert int(ds["velocity_status_bvp"].values.ravel()[0]) == 16  # not_resolved
    messages = ds["velocity_status_bvp"].attrs["messages"]
    assert "exceed accuracy.rtol = 1e-13 after one refinement" in messages
    assert np.isfinite(ds["u_full_bvp_error_bound"].values).all()


def test_without_the_velocity_bounds_the_values_are_the_same(tmp_path):
    from granflow_cli.sweep.config import parse_config as parse

    names = [n for n in parse(MAP).output.variables if n not in (
        "ratio_full_bvp_error_bound", "u_full_bvp_error_bound")]
    listed = "[output]\nvariables = [" + ", ".join(f'"{n}"' for n in names) + "]\n"
    _, with_bounds = run(tmp_path, MAP, "a.nc")
    _, without = run(tmp_path, MAP + listed, "b.nc")
    assert "u_full_bvp_error_bound" not in without
    for name in ("ratio_full_bvp", "u_full_bvp", "eta_bvp_error_bound"):
        assert np.array_equal(with_bounds[name].values, without[name].values, equal_nan=True)
