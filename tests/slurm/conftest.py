"""The tests of tests/slurm/ submit real jobs to a SLURM cluster on this machine
(``.ci/slurm-up`` brings one up).  Where none is running they skip, saying why; with
GRANFLOW_SLURM=required (``.ci/run`` sets it once its cluster is up) they fail instead, so
that CI cannot pass without running them."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

#: The granflow command of this environment (the job scripts run it on the node).
GRANFLOW = str(Path(sys.executable).parent / "granflow")


def cluster_problem():
    """Why no SLURM job can run here, or None."""
    if shutil.which("sbatch") is None or shutil.which("sinfo") is None:
        return "no SLURM here (sbatch not on PATH): run .ci/slurm-up as root"
    try:
        run = subprocess.run(["sinfo", "--noheader", "--format=%T"], capture_output=True,
                             text=True, timeout=20)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 20 s: is slurmctld running? (.ci/slurm-up)"
    states = run.stdout.split()
    if run.returncode != 0 or not any(s.rstrip("*") in ("idle", "mixed", "allocated")
                                      for s in states):
        text = " ".join((run.stderr or run.stdout).split())[:200] or "no node"
        return f"no SLURM node is up (sinfo: {text}): run .ci/slurm-up as root"
    return None


@pytest.fixture(scope="session")
def slurm_cluster():
    problem = cluster_problem()
    if problem is not None:
        if os.environ.get("GRANFLOW_SLURM") == "required":
            pytest.fail(f"GRANFLOW_SLURM=required, but {problem}")
        pytest.skip(problem)


def job_ids(name):
    """The ids of this cluster's jobs named ``name`` still queued or running."""
    run = subprocess.run(["squeue", "--noheader", f"--name={name}", "--format=%i",
                          "--states=PENDING,CONFIGURING,RUNNING"],
                         capture_output=True, text=True, timeout=20)
    return run.stdout.split()


@pytest.fixture(autouse=True)
def no_jobs_left(request):
    """Every test starts with no granflow job on the cluster and leaves none."""
    if "slurm_cluster" not in request.fixturenames:
        yield
        return
    yield
    for name in ("granflow-worker", "granflow", "granflow-merge"):
        ids = job_ids(name)
        if ids:
            subprocess.run(["scancel"] + ids, capture_output=True, timeout=20)


def wait_for(condition, timeout, what, process=None):
    """Poll ``condition()`` every 50 ms until it is true; fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        if process is not None and process.poll() is not None:
            raise AssertionError(f"the sweep ended before {what}: "
                                 f"{process.stderr.read() if process.stderr else ''}")
        time.sleep(0.05)
    raise AssertionError(f"not {what} after {timeout} s")


def cached(cache):
    """Finished entries in a sweep's cache folder."""
    return len(list(cache.glob("*.npz"))) if cache.is_dir() else 0
