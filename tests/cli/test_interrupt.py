"""Interrupted sweeps (issue 5): SIGKILL or SIGINT part-way, then the same command again
computes only what is missing and writes the data of an uninterrupted run."""

import os
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

CONFIG = """\
[sweep]
theta = [22.0, 24.0, 26.0, 28.0]
eta = {start = 3.0, stop = 9.0, num = 9}
ratio = {start = -0.1, stop = -1000.0, num = 100, spacing = "log"}
[grid]
n_y = 201
[compute]
scheduler = "SCHEDULER"
chunk_size = 300
[output]
path = "out.nc"
"""
N_CHUNKS = 12  # 3600 points / 300


def start(tmp_path, scheduler):
    (tmp_path / "s.toml").write_text(CONFIG.replace("SCHEDULER", scheduler))
    return subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_for_entries(tmp_path, process, n, timeout=120):
    """Wait until the cache holds ``n`` finished chunks (the run is part-way)."""
    cache = tmp_path / "out.nc.cache"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cache.is_dir() and len(list(cache.glob("points-*.nc"))) >= n:
            return
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        time.sleep(0.01)
    raise AssertionError("no chunk finished in time")


def data_of(path):
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    for key in [k for k in ds.attrs if k.startswith("run_") or k == "history"]:
        del ds.attrs[key]
    return ds


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The data of an uninterrupted run (computed once for the module's tests).

    The config text differs from the interrupted runs' in the scheduler line only, which
    does not change the numbers; the ``config`` attribute is compared without that line.
    """
    ref = tmp_path_factory.mktemp("ref")
    (ref / "s.toml").write_text(CONFIG.replace("SCHEDULER", "synchronous"))
    subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml", "-q"],
                   cwd=ref, check=True, timeout=300)
    return without_scheduler(data_of(ref / "out.nc"))


def without_scheduler(ds):
    ds.attrs["config"] = "\n".join(line for line in ds.attrs["config"].splitlines()
                                   if not line.startswith("scheduler = "))
    return ds


def computed_and_cached(stdout):
    """``(tasks computed, tasks from the cache)`` from the summary line of a sweep."""
    computed = int(stdout.split("(")[1].split(" tasks computed")[0])
    cached = int(stdout.split(", ")[-2].split(" from the cache")[0]) \
        if "from the cache" in stdout else 0
    return computed, cached


def rerun(tmp_path):
    run = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return run.stdout


def test_sigkill_then_rerun_resumes(tmp_path, reference):
    work = tmp_path / "run"
    work.mkdir()
    process = start(work, "synchronous")
    wait_for_entries(work, process, 2)
    process.kill()  # SIGKILL: no cleanup at all
    process.wait(timeout=30)
    assert not (work / "out.nc").exists()  # never a partial file at the final path
    kept = len(list((work / "out.nc.cache").glob("points-*.nc")))
    assert 2 <= kept < N_CHUNKS
    out = rerun(work)
    assert computed_and_cached(out) == (N_CHUNKS - kept, kept)
    xr.testing.assert_identical(reference, without_scheduler(data_of(work / "out.nc")))
    assert not (work / "out.nc.cache").exists() and not (work / ".out.nc.partial").exists()


def test_sigint_exits_promptly_and_says_how_to_resume(tmp_path, reference):
    process = start(tmp_path, "processes")
    wait_for_entries(tmp_path, process, 1)
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130
    assert time.monotonic() - sent < 30
    assert "rerun the same command to resume" in stderr and "Traceback" not in stderr
    assert not (tmp_path / "out.nc").exists() and not (tmp_path / ".out.nc.partial").exists()
    kept = len(list((tmp_path / "out.nc.cache").glob("points-*.nc")))
    assert 1 <= kept < N_CHUNKS
    out = rerun(tmp_path)
    assert computed_and_cached(out) == (N_CHUNKS - kept, kept)
    xr.testing.assert_identical(reference, without_scheduler(data_of(tmp_path / "out.nc")))


def test_sigterm_is_handled_like_sigint(tmp_path):
    process = start(tmp_path, "synchronous")
    wait_for_entries(tmp_path, process, 1)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "rerun the same command" in stderr
    assert os.listdir(tmp_path / "out.nc.cache")
