"""A run against a real dask.distributed scheduler with two worker processes on 127.0.0.1,
started by the test, gives the same data as the local in-process run."""

import xarray as xr
from distributed import LocalCluster

CONFIG = """\
[sweep]
theta = [15.0, 22.0, 25.0, 28.0]
eta = [3.0, 7.3, 9.0]
ratio = {start = -0.02, stop = -1000.0, num = 6, spacing = "log"}
[grid]
n_y = 31
[phi_bvp]
[compute]
chunk_size = 9
"""


def data_of(path):
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    # what describes the run, not the result: when, where, how long
    for key in [k for k in ds.attrs if k.startswith("run_") or k == "history"]:
        del ds.attrs[key]
    return ds.drop_vars("bvp_wall_time")  # seconds measured in the solve, differ by run


def test_distributed_two_workers_equals_local_run(cli, tmp_path):
    (tmp_path / "s.toml").write_text(CONFIG)
    local = cli("sweep", "s.toml", "-o", "local.nc", "--scheduler", "synchronous", "--quiet")
    assert local.exit_code == 0, local.output
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                      dashboard_address=None) as cluster:
        remote = cli("sweep", "s.toml", "-o", "remote.nc", "--scheduler", "distributed",
                     "--address", cluster.scheduler_address)
    assert remote.exit_code == 0, remote.output
    assert "scheduler distributed" in remote.stdout and "3 numerical phi solves" in remote.stdout
    with xr.open_dataset(tmp_path / "remote.nc") as ds:
        assert ds.attrs["run_slots"] == 2 and ds.attrs["run_scheduler"] == "distributed"
        assert ds.attrs["run_tasks"] == 11  # 8 point chunks + 3 numerical phi solves
    xr.testing.assert_identical(data_of(tmp_path / "local.nc"), data_of(tmp_path / "remote.nc"))
