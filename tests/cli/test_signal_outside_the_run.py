"""SIGTERM and Ctrl-C before the run starts and after its files are written: the same exit
status as during the run (128 + the signal), one line on stderr, no traceback, no damaged
or partial file.

The signal is sent by the sweep process to itself at an exact point: a profile hook
(``sys.setprofile``) sends it when the named function is entered, so the test does not
depend on timing.  Nothing is replaced: the sweep, its files and the signal are real.
"""

import signal
import subprocess
import sys

import pytest
import xarray as xr

from ..results import data_of

CONFIG = """\
[sweep]
y_m = 0.92
eta = 7.3
ratio = [-0.1, -1.0, -10.0]
[grid]
n_y = 11
[compute]
scheduler = "synchronous"
[output]
path = "out.nc"
"""

#: Runs ``granflow sweep s.toml`` and sends ``signum`` to itself on entering ``target``
#: (a function's qualified name).
SELF_SIGNAL = """\
import os, sys
from granflow_cli.cli.main import main

target, signum = sys.argv[1], int(sys.argv[2])

def hook(frame, event, arg):
    if event == "call" and frame.f_code.co_qualname == target:
        sys.setprofile(None)
        os.kill(os.getpid(), signum)

sys.setprofile(hook)
main(["sweep", "s.toml"], prog_name="granflow")
"""


def run_signalled(folder, target, signum):
    (folder / "s.toml").write_text(CONFIG)
    return subprocess.run([sys.executable, "-c", SELF_SIGNAL, target, str(int(signum))],
                          cwd=folder, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ref")
    (folder / "s.toml").write_text(CONFIG)
    subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml", "-q"],
                   cwd=folder, check=True, timeout=120)
    return data_of(folder / "out.nc")


@pytest.mark.parametrize("target, signum", [
    ("make_plan", signal.SIGTERM),   # the command has read the config
    ("preflight", signal.SIGTERM),   # inside run_sweep, before its own handling starts
    ("preflight", signal.SIGINT),
])
def test_a_signal_before_the_run_stops_it_with_nothing_written(tmp_path, target, signum):
    run = run_signalled(tmp_path, target, signum)
    assert run.returncode == 128 + signum, run.stderr
    name = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C (SIGINT)"
    assert run.stderr == f"granflow: stopped by {name} before the sweep started; nothing was " \
                         "computed\n"
    assert run.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.parametrize("target, signum, note", [
    # run_sweep removes the cache after the files are in place
    ("ChunkCache.clear", signal.SIGTERM, "; its cache out.nc.cache may be left, partly removed"),
    # the summary is printed whole, then the signal acts
    ("_summary", signal.SIGTERM, ""),
    ("_summary", signal.SIGINT, ""),
])
def test_a_signal_after_the_files_are_written_keeps_them_whole(tmp_path, reference, target,
                                                              signum, note):
    run = run_signalled(tmp_path, target, signum)
    assert run.returncode == 128 + signum, run.stderr
    name = "SIGTERM" if signum == signal.SIGTERM else "Ctrl-C (SIGINT)"
    assert run.stderr == f"granflow: stopped by {name} after the sweep was written: out.nc " \
                         f"complete{note}\n"
    if target == "_summary":
        assert run.stdout.startswith("wrote out.nc: 3 points in ")
        assert run.stdout.endswith("\n1 task (1 point chunk): 1 computed\n")
    xr.testing.assert_identical(reference, data_of(tmp_path / "out.nc"))
    assert not (tmp_path / ".out.nc.partial").exists()
