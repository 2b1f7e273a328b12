"""Runs against a real dask.distributed scheduler with two worker processes on 127.0.0.1,
started by the test (one cluster for the module): the same data as a local run; a worker
process killed with SIGKILL mid-run is replaced and its tasks rerun, with the same data;
a task that kills every worker it runs on is given up (KilledWorker) and flagged."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from distributed import Client, LocalCluster

from granflow_cli.io.reader import task_errors
from granflow_cli.model.status import Status
from granflow_cli.sweep import executors, tasks
from granflow_cli.sweep.config import parse_config, with_overrides
from granflow_cli.sweep.execute import run_sweep

from ..results import assert_same_bytes, data_of
from .frozen import frozen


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

#: 3600 points in 12 chunks of 300 (about 0.1 s each): long enough to kill a worker while
#: it computes one, short enough for a test.
KILL_CONFIG = """\
[sweep]
theta = [22.0, 24.0, 26.0, 28.0]
eta = {start = 3.0, stop = 9.0, num = 9}
ratio = {start = -0.1, stop = -1000.0, num = 100, spacing = "log"}
[grid]
n_y = 201
[compute]
chunk_size = 300
[output]
path = "out.nc"
"""
N_KILL_CHUNKS = 12


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes (with nannies, which restart a dead worker)."""
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        cluster.client = client
        yield cluster


@pytest.fixture
def two_workers(cluster):
    """The cluster with both workers up (a previous test may have killed one)."""
    cluster.client.wait_for_workers(2, timeout=60)
    return cluster


def test_distributed_two_workers_equals_local_run(cli, tmp_path, two_workers):
    (tmp_path / "s.toml").write_text(CONFIG)
    local = cli("sweep", "s.toml", "-o", "local.nc", "--scheduler", "synchronous", "--quiet")
    assert local.exit_code == 0, local.output
    command = ("sweep", "s.toml", "-o", "remote.nc", "--scheduler", "distributed",
               "--address", two_workers.scheduler_address, "--keep-cache")
    remote = cli(*command)
    assert remote.exit_code == 0, remote.output
    assert "scheduler distributed" in remote.stdout and "3 numerical phi solves" in remote.stdout
    with xr.open_dataset(tmp_path / "remote.nc") as ds:
        assert ds.attrs["run_slots"] == 2 and ds.attrs["run_scheduler"] == "distributed"
        assert ds.attrs["run_tasks"] == 11  # 8 point chunks + 3 numerical phi solves
    xr.testing.assert_identical(data_of(tmp_path / "local.nc", without_wall_time=True), data_of(tmp_path / "remote.nc", without_wall_time=True))
    # the workers (in another working folder) wrote the phi tasks' dense solutions into
    # this run's cache: a rerun finds every task there
    again = cli(*command, "--overwrite")
    assert again.exit_code == 0, again.output
    assert ": 0 computed" in again.stdout, again.stdout


def test_the_full_model_on_a_distributed_cluster_equals_a_local_run(cli, tmp_path,
                                                                     two_workers):
    """Both full-velocity kinds (the one inside the phi solve's task too), byte for byte."""
    from ..sweep.test_full_velocity_outputs import both

    (tmp_path / "s.toml").write_text(both(True, "synchronous"))
    assert cli("sweep", "s.toml", "-o", "local.nc", "--quiet").exit_code == 0
    remote = cli("sweep", "s.toml", "-o", "remote.nc", "--quiet", "--scheduler",
                 "distributed", "--address", two_workers.scheduler_address)
    assert remote.exit_code == 0, remote.output
    local, far = (data_of(tmp_path / n, without_wall_time=True) for n in ("local.nc", "remote.nc"))
    assert_same_bytes(local, far)


def _kill_a_busy_worker(client, process, cache, min_entries, timeout=60):
    """Once ``min_entries`` chunks are cached, SIGKILL a worker that is running a task.

    The sweep is frozen (SIGSTOP) while the test looks and kills, so what it sees holds at
    the kill: the sweep is part-way, and the tasks the worker held have not reached the
    sweep (it fetches no result while stopped), so they must be rerun elsewhere.
    Returns ``(pid, keys it was processing, cache entries at the kill)``.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, "the sweep ended before a worker could be killed"
        done = len(list(cache.glob("points-*.npz"))) if cache.is_dir() else 0
        if done >= min_entries:
            with frozen(process):
                assert process.poll() is None, "the sweep ended before a worker was killed"
                done = len(list(cache.glob("points-*.npz")))
                busy = {addr: keys for addr, keys in client.processing().items() if keys}
                if busy:
                    address, keys = next(iter(busy.items()))
                    pid = client.run(os.getpid, workers=[address])[address]
                    os.kill(pid, signal.SIGKILL)
                    return pid, keys, done
        time.sleep(0.005)
    raise AssertionError("no worker was busy part-way through the sweep")


def test_a_worker_killed_mid_run_is_replaced_and_the_data_are_unchanged(tmp_path,
                                                                         two_workers):
    client = two_workers.client
    ref = tmp_path / "ref"
    ref.mkdir()
    run_sweep(with_overrides(parse_config(KILL_CONFIG, source="s.toml",
                                          output_path=ref / "out.nc"), scheduler="synchronous"))
    work = tmp_path / "run"
    work.mkdir()
    (work / "s.toml").write_text(KILL_CONFIG)
    before = set(client.scheduler_info()["workers"])
    process = subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", "sweep",
                                "s.toml", "--scheduler", "distributed", "--address",
                                two_workers.scheduler_address, "--keep-cache"], cwd=work,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid, keys, done = _kill_a_busy_worker(client, process, work / "out.nc.cache", 2)
        out, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert keys and 2 <= done < N_KILL_CHUNKS  # killed while computing, part-way
    assert process.returncode == 0, err
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # the worker process is gone
    client.wait_for_workers(2, timeout=60)  # ... and its nanny started a new one
    assert set(client.scheduler_info()["workers"]) != before
    with xr.open_dataset(work / "out.nc") as ds:
        assert ds.attrs["run_tasks_computed"] == N_KILL_CHUNKS
        assert ds.attrs["run_task_errors"] == 0 and ds.attrs["run_lost_tasks"] == 0
        # the loss is counted: the worker, and the tasks it held that ran again elsewhere
        assert ds.attrs["run_lost_workers"] == 1 and ds.attrs["run_rerun_tasks"] >= 1
        assert not (ds.status.values == Status.TASK_ERROR).any()
    assert len(list((work / "out.nc.cache").glob("points-*.npz"))) == N_KILL_CHUNKS
    xr.testing.assert_identical(data_of(ref / "out.nc", without_wall_time=True), data_of(work / "out.nc", without_wall_time=True))


POINTS = """
[sweep]
theta = [22.0, 25.0, 28.0]
eta = [3.0, 7.3]
ratio = [-0.5, -1.0, -10.0, -100.0]
[grid]
n_y = 11
[compute]
chunk_size = 6
"""


def test_a_task_that_kills_its_workers_is_flagged_and_the_run_goes_on(tmp_path, two_workers,
                                                                      monkeypatch):
    real = tasks.solve_point_chunk

    def kills_its_worker_on_the_second_chunk(inputs):  # sent to the workers by value
        if inputs["start"] == 6:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(inputs)

    reference = run_sweep(with_overrides(parse_config(POINTS, output_path=tmp_path / "ref.nc"),
                                         scheduler="synchronous"))
    assert reference.tasks_computed == 4
    scheduler = two_workers.scheduler
    monkeypatch.setattr(scheduler, "allowed_failures", 0)  # give up at the first death
    monkeypatch.setattr(tasks, "solve_point_chunk", kills_its_worker_on_the_second_chunk)
    config = with_overrides(parse_config(POINTS, output_path=tmp_path / "o.nc"),
                            scheduler="distributed", address=two_workers.scheduler_address)
    stats = run_sweep(config)
    # The killer's chunk is given up; a chunk queued on the same worker when it died may be
    # given up with it (dask counts the death against every task the worker held).
    assert stats.lost_tasks == stats.task_errors >= 1 and stats.cache_kept
    with xr.open_dataset(tmp_path / "o.nc") as ds, xr.open_dataset(tmp_path / "ref.nc") as ref:
        flat, expected = ds.status.values.ravel(), ref.status.values.ravel()
        lost = flat == Status.TASK_ERROR
        assert lost[6:12].all() and lost.sum() == 6 * stats.task_errors
        np.testing.assert_array_equal(flat[~lost], expected[~lost])
        np.testing.assert_array_equal(ds.u.values.reshape(24, -1)[~lost],
                                      ref.u.values.reshape(24, -1)[~lost])
        assert np.isnan(ds.u.values.reshape(24, -1)[lost]).all()
        assert 6 in ds.task_error_first_point.values.tolist()
        assert all(row[4].startswith("KilledWorker") for row in task_errors(ds))
    # the rerun computes the lost chunks only and writes the reference data
    monkeypatch.setattr(tasks, "solve_point_chunk", real)
    two_workers.client.wait_for_workers(2, timeout=60)
    again = run_sweep(config, overwrite=True)
    assert again.tasks_computed == stats.task_errors and again.task_errors == 0
    assert again.tasks_from_cache == 4 - stats.task_errors
    xr.testing.assert_identical(data_of(tmp_path / "ref.nc", without_wall_time=True), data_of(tmp_path / "o.nc", without_wall_time=True))


def test_local_clusters_get_the_allowed_failures_setting():
    compute = parse_config(POINTS + 'scheduler = "threads"\nworkers = 1\n').compute
    cluster = executors.make_cluster(compute)
    try:
        assert cluster.scheduler.allowed_failures == executors.ALLOWED_FAILURES
    finally:
        cluster.close()


def test_a_batch_whose_worker_dies_is_sent_again_task_by_task(two_workers, monkeypatch):
    """Short tasks travel in batches; when one kills its worker, its batch-mates are
    computed alone and only the killer is given up."""
    from dataclasses import dataclass

    @dataclass
    class Tag:
        index: int
        cost: float = 0.01

    def square_or_die(x):  # sent to the workers by value
        if x == 5:
            os.kill(os.getpid(), signal.SIGKILL)
        return x * x

    submitted = []
    real_submit = two_workers.client.submit

    def submit(function, arg, **kwargs):
        submitted.append(len(arg) if function is tasks.run_batch else 1)
        return real_submit(function, arg, **kwargs)

    monkeypatch.setattr(two_workers.scheduler, "allowed_failures", 0)
    monkeypatch.setattr(two_workers.client, "submit", submit)
    # one batch in flight: no task of another batch waits on the worker that dies (dask
    # would give those up too, as the test above allows)
    executor = executors.DaskExecutor(two_workers.client, window=1)
    items = [(Tag(i), square_or_die, i) for i in range(16)]
    out = {tag.index: (result, error) for tag, result, error in
           executor.results(iter(items), total_cost=0.16)}
    assert sorted(out) == list(range(16)) and max(submitted) > 1
    killed = [i for i, (_, error) in out.items() if error is not None]
    assert killed == [5] and out[5][1].startswith("KilledWorker")
    assert all(out[i] == (i * i, None) for i in range(16) if i != 5)


def test_a_scheduler_left_without_workers_stops_the_sweep(monkeypatch):
    """No worker and none coming (an existing scheduler whose workers all left): the run
    stops after NO_WORKER_SECONDS with WorkersLost, instead of waiting for ever."""
    monkeypatch.setattr(executors, "NO_WORKER_SECONDS", 1.0)
    monkeypatch.setattr(executors, "WATCH_SECONDS", 0.2)
    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as empty, Client(empty) as client:
        executor = executors.DaskExecutor(client)
        started = time.monotonic()
        with pytest.raises(executors.WorkersLost, match="no dask worker for 1 s"):
            list(executor.results(iter([("tag", abs, -1)])))
        assert time.monotonic() - started < 30  # a hang guard: it raised, not waited
