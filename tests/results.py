"""Helpers shared by the tests that compare result files of different runs."""

import tomllib

import numpy as np
import xarray as xr

from granflow_cli.io.errors import dump_toml


def data_of(path, without_wall_time=False):
    """The Dataset of ``path`` without what describes the run rather than the result.

    The ``run_*`` and ``history`` attributes (when, where, how long) always go, and the
    ``config`` attribute loses its ``[output]`` table and header line (where this file was
    written, which differs between the runs compared; the rest of the config must match);
    ``without_wall_time`` also drops ``phi_bvp_wall_time``, seconds measured in each solve.
    """
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    for key in [k for k in ds.attrs if k.startswith("run_") or k == "history"]:
        del ds.attrs[key]
    if "config" in ds.attrs:
        doc = tomllib.loads(str(ds.attrs["config"]))
        doc.pop("output", None)
        ds.attrs["config"] = dump_toml(doc)
    if without_wall_time and "phi_bvp_wall_time" in ds:
        ds = ds.drop_vars("phi_bvp_wall_time")
    return ds


def assert_same_bytes(reference, other, label=""):
    """The two Datasets have the same data variables, each of the same dtype and bytes."""
    assert set(other.data_vars) == set(reference.data_vars), label
    for name in reference.data_vars:
        a, b = np.asarray(reference[name].values), np.asarray(other[name].values)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), (label, name)


def map_config(theta, l_star, n_y=21):
    """The TOML of a small (theta, l*) map with the full velocity on the fast solver, in
    this process: ``theta`` and ``l_star`` as TOML values (a list or a range table)."""
    return (f"[sweep]\ntheta = {theta}\nl = {l_star}\n[grid]\nn_y = {n_y}\n"
            "[material]\nmu_s = 0.38\n[velocity]\nmodel = \"full\"\n[phi_bvp]\n"
            "[compute]\nscheduler = \"synchronous\"\n")
