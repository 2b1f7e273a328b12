"""Interrupted sweeps: SIGKILL, SIGINT or SIGTERM part-way, then the same command
again computes only what is missing and writes the data of an uninterrupted run.

No sleeps decide anything here: the test waits until some chunks are cached, freezes the
sweep with SIGSTOP (:mod:`tests.cli.frozen`) (a still picture: nothing finishes while the test looks), checks that
the sweep is part-way, sends the signal and lets the sweep go on with SIGCONT.  The sweep
is long enough (24 chunks, seconds of work after the first one) that it cannot end before
the test has looked; if it did, the test fails with that message rather than passing.
"""

import re
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

from ..results import data_of
from .frozen import frozen

CONFIG = """\
[sweep]
theta = {start = 21.0, stop = 28.0, num = 8}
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
N_CHUNKS = 24  # 7200 points / 300


def start(tmp_path, scheduler):
    (tmp_path / "s.toml").write_text(CONFIG.replace("SCHEDULER", scheduler))
    return subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def cached(tmp_path):
    """Number of finished chunks in the cache."""
    cache = tmp_path / "out.nc.cache"
    return len(list(cache.glob("points-*.npz"))) if cache.is_dir() else 0


def wait_for_entries(tmp_path, process, n, timeout=120):
    """Wait until the cache holds ``n`` finished chunks (the run is part-way)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cached(tmp_path) >= n:
            return
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        time.sleep(0.01)
    raise AssertionError("no chunk finished in time")


def signal_part_way(tmp_path, process, signum, n):
    """Once ``n`` chunks are cached, send ``signum`` to the sweep while it is part-way.

    Returns the number of cached chunks when the signal was sent (the sweep stopped, so
    that number is exact).
    """
    wait_for_entries(tmp_path, process, n)
    with frozen(process):
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        at_signal = cached(tmp_path)
        assert n <= at_signal <= N_CHUNKS - 2, f"{at_signal} of {N_CHUNKS} chunks cached"
        process.send_signal(signum)
    return at_signal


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
    """``(tasks computed, tasks from the cache)`` from the summary of a sweep, whose second
    line reads ``24 tasks (24 point chunks): 20 computed, 4 from the cache``."""
    match = re.search(r"^(\d+) tasks? \(.*\): (\d+) computed(?:, (\d+) from the cache)?$",
                      stdout, re.MULTILINE)
    assert match, stdout
    total, computed, cached = (int(g or 0) for g in match.groups())
    assert computed + cached == total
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
    at_kill = signal_part_way(work, process, signal.SIGKILL, 2)  # no cleanup at all
    process.wait(timeout=30)
    assert process.returncode == -signal.SIGKILL
    assert not (work / "out.nc").exists()  # never a partial file at the final path
    kept = cached(work)
    assert kept == at_kill  # killed while stopped: nothing was written after
    out = rerun(work)
    assert computed_and_cached(out) == (N_CHUNKS - kept, kept)
    xr.testing.assert_identical(reference, without_scheduler(data_of(work / "out.nc")))
    assert not (work / "out.nc.cache").exists() and not (work / ".out.nc.partial").exists()


def test_sigint_exits_promptly_and_says_how_to_resume(tmp_path, reference):
    process = start(tmp_path, "processes")
    at_signal = signal_part_way(tmp_path, process, signal.SIGINT, 1)
    sent = time.monotonic()
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    # measured 0.6-1.7 s (2 cores shared with other test runs); 3 s is that and a margin
    # for the load, far below the 25 s a wait for the chunk in flight would take
    assert time.monotonic() - sent < 3.0
    assert "rerun the same command to resume" in stderr and "Traceback" not in stderr
    assert not (tmp_path / "out.nc").exists() and not (tmp_path / ".out.nc.partial").exists()
    kept = cached(tmp_path)
    # Promptly: at most the cache entry being saved when the signal came is finished.
    assert at_signal <= kept <= at_signal + 1
    out = rerun(tmp_path)
    assert computed_and_cached(out) == (N_CHUNKS - kept, kept)
    xr.testing.assert_identical(reference, without_scheduler(data_of(tmp_path / "out.nc")))


def test_sigterm_is_handled_like_sigint_and_exits_143(tmp_path):
    # 128 + SIGTERM, as batch systems expect: a scheduler kill must not look like Ctrl-C.
    process = start(tmp_path, "synchronous")
    at_signal = signal_part_way(tmp_path, process, signal.SIGTERM, 1)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 143, stderr
    # one line, counting the tasks as `granflow plan` and the summary do
    match = re.fullmatch(r"granflow: stopped by SIGTERM after (\d+) of 24 tasks \(24 point "
                         r"chunks\); the finished ones are kept in \S*out.nc.cache; rerun the "
                         r"same command to resume\n", stderr)
    assert match, stderr
    kept = cached(tmp_path)
    assert at_signal <= kept <= at_signal + 1
    # the count said is the tasks finished (the entry being saved at the signal may be one more)
    assert int(match.group(1)) <= kept <= int(match.group(1)) + 1
    assert not (tmp_path / "out.nc").exists() and not (tmp_path / ".out.nc.partial").exists()


LONG_SOLVES = """\
[sweep]
theta = [20.0, 22.0, 24.0, 26.0]
[phi_bvp]
mode = "fixed_alpha"
l = 0.001
alpha = 1e-8
tol = 1e-9
solver = "scipy"
[compute]
scheduler = "SCHEDULER"
workers = 2
[output]
path = "out.nc"
"""


@pytest.mark.parametrize("scheduler,signum", [("threads", signal.SIGINT),
                                              ("processes", signal.SIGTERM)])
def test_a_signal_during_long_solves_stops_without_waiting_for_them(tmp_path, scheduler,
                                                                    signum):
    """Each of these solves takes 5-40 s; the stop must not wait for the running ones.

    Measured on 2 cores shared with other test runs: 0.55-0.65 s with threads, 0.05-1.13
    s with processes (their start and kill).  The bound, 2 s, is the largest of those and
    a margin for the load; a wait for one solve would take 5 s at least."""
    (tmp_path / "s.toml").write_text(LONG_SOLVES.replace("SCHEDULER", scheduler))
    process = subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", "sweep",
                                "s.toml"], cwd=tmp_path, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(tmp_path.glob(".out.nc.partial")):  # the run has started its tasks
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.05)
    time.sleep(2.0)  # well inside the first solves
    assert process.poll() is None, "the solves ended before the signal"
    sent = time.monotonic()
    process.send_signal(signum)
    _, err = process.communicate(timeout=60)
    took = time.monotonic() - sent
    assert process.returncode == 128 + signum
    assert err.strip().count("\n") == 0 and err.startswith("granflow: stopped by "), err
    assert took < 2.0, f"waited {took:.1f} s for the running solves"
    assert not (tmp_path / "out.nc").exists() and not any(tmp_path.glob(".out.nc.partial"))
