"""Files written before the rename of the phi-solve diagnostics (bvp_* -> phi_bvp_*) are
still read by info, plot and merge, under today's names."""

import netCDF4
import numpy as np
import xarray as xr

from granflow_cli.glossary import RENAMED
from granflow_cli.io.merge import merge_parts
from granflow_cli.io.reader import format_summary, open_result, summarize
from granflow_cli.plot import save_figure
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep

TEXT = """
[sweep]
theta = [15.0, 22.0, 26.0]
[grid]
n_y = 21
[phi_bvp]
tol = 1e-3
[compute]
scheduler = "synchronous"
"""


def _with_old_names(path):
    with netCDF4.Dataset(path, "a") as ds:
        for old, new in RENAMED.items():
            if new in ds.variables:
                ds.renameVariable(new, old)


def test_old_names_read_as_new_ones_by_info_plot_and_merge(tmp_path):
    parts = []
    for k in (1, 2):
        config = parse_config(TEXT, source="t.toml", output_path=tmp_path / f"p{k}.nc")
        run_sweep(config, shard=(k, 2))
        _with_old_names(tmp_path / f"p{k}.nc")
        parts.append(tmp_path / f"p{k}.nc")
    with netCDF4.Dataset(parts[0]) as raw:
        assert "bvp_status" in raw.variables and "phi_bvp_status" not in raw.variables
    with open_result(parts[0]) as ds:
        assert "phi_bvp_status" in ds and "bvp_status" not in ds
    assert "flags of phi_bvp_status" in format_summary(summarize(parts[0]))
    merge_parts(parts, [("netcdf", tmp_path / "m.nc")])
    one = tmp_path / "one.nc"
    run_sweep(parse_config(TEXT, source="t.toml", output_path=one))
    with open_result(tmp_path / "m.nc") as merged, xr.open_dataset(one) as full:
        for name in ("phi_bvp", "phi_bvp_status", "alpha_star"):
            np.testing.assert_array_equal(merged[name].values, full[name].values)
    from granflow_cli.plot import FIGURES

    with open_result(tmp_path / "m.nc") as ds:
        save_figure(FIGURES["phi"](ds), tmp_path / "phi.png")
    assert (tmp_path / "phi.png").stat().st_size > 0
