"""The error bounds in a sweep's file: beside their variables (CF ancillary_variables),
removable by ``[output] variables``, equal to direct calls of the physics; ``[accuracy]
rtol`` recorded in the solver attributes and passed to the solves."""

import numpy as np
import xarray as xr

from granflow_cli.model.accuracy import resolve_points
from granflow_cli.model.full_velocity import full_velocity_asymptotic
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep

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
