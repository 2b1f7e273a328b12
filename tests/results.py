"""Helpers shared by the tests that compare result files of different runs."""

import xarray as xr


def data_of(path, without_wall_time=False):
    """The Dataset of ``path`` without what describes the run rather than the result.

    The ``run_*`` and ``history`` attributes (when, where, how long) always go;
    ``without_wall_time`` also drops ``phi_bvp_wall_time``, seconds measured in each solve.
    """
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    for key in [k for k in ds.attrs if k.startswith("run_") or k == "history"]:
        del ds.attrs[key]
    if without_wall_time and "phi_bvp_wall_time" in ds:
        ds = ds.drop_vars("phi_bvp_wall_time")
    return ds
