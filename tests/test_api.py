"""The Python API: granflow_cli.run returns the Dataset the CLI writes, and refuses alike."""

import os
import tomllib

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import granflow_cli as gf
from granflow_cli.cli.main import main
from granflow_cli.io.errors import dump_toml

CONFIG = """
[sweep]
theta = [20.0, 25.0]
eta = [3.0, 7.3]
ratio = [-0.1, -10.0]
[grid]
n_y = 41
[phi_bvp]
l = 0.01
"""


def _without_run(ds):
    """Without what differs between runs: the timings, the history, and where the config
    says the output went (-o cli.nc for the file, none for run())."""
    ds = ds.drop_vars("phi_bvp_wall_time")
    for key in [k for k in ds.attrs if k.startswith("run_") or k == "history"]:
        del ds.attrs[key]
    doc = tomllib.loads(ds.attrs["config"])
    doc.pop("output", None)
    ds.attrs["config"] = dump_toml(doc)
    return ds


def test_run_equals_the_file_granflow_sweep_writes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.toml").write_text(CONFIG)
    result = CliRunner().invoke(main, ["sweep", "c.toml", "-o", "cli.nc", "--quiet"],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    from_file = xr.open_dataset(tmp_path / "cli.nc").load()
    from_api = gf.run(tmp_path / "c.toml")
    # the config text and everything computed are the same; only the run differs
    xr.testing.assert_identical(_without_run(from_api), _without_run(from_file))
    assert sorted(os.listdir(tmp_path)) == ["c.toml", "cli.nc"]  # run() wrote nothing here


def test_text_dict_and_path_give_the_same_values(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(CONFIG)
    a = gf.run(path)
    b = gf.run(CONFIG)
    c = gf.run({"sweep": {"theta": [20.0, 25.0], "eta": [3.0, 7.3], "ratio": [-0.1, -10.0]},
                "grid": {"n_y": 41}, "phi_bvp": {"l": 0.01}})
    for other in (b, c):
        for name in a.data_vars:
            if name == "phi_bvp_wall_time":
                continue
            np.testing.assert_array_equal(a[name].values, other[name].values, err_msg=name)


def test_sets_and_output_and_the_one_exception_class(tmp_path):
    ds = gf.run(CONFIG, sets=["sweep.eta=[5.0]"], output=tmp_path / "kept.nc")
    assert ds.eta.values.tolist() == [5.0]
    assert (tmp_path / "kept.nc").is_file()
    with pytest.raises(gf.GranflowError, match=r"^<text>: sweep\.ratio = 1: must be < 0"):
        gf.run(CONFIG.replace("ratio = [-0.1, -10.0]", "ratio = 1"))
    with pytest.raises(gf.GranflowError, match="exists; pass overwrite=True to replace it"):
        gf.run(CONFIG, output=tmp_path / "kept.nc")
    with pytest.raises(gf.GranflowError, match="no such file"):
        gf.open_result(tmp_path / "missing.nc")


def test_strict_raises_on_invalid_entries():
    text = "[sweep]\ntheta = [0.38, 0.45]\neta = 3.0\nratio = -1.0\n"
    ds = gf.run(text)
    from granflow_cli.model import Status

    assert (ds.status.values == Status.NO_COMPRESSIBLE_SOLUTION).all()
    with pytest.raises(gf.GranflowError, match="no_compressible_solution"):
        gf.run(text, strict=True)
