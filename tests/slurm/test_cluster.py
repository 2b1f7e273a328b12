"""`--scheduler slurm` against a real SLURM cluster (dask-jobqueue worker jobs): the same
bytes as a synchronous run, every slot asked for counted, the [compute] job options in the
job, a cancelled worker job survived and reported, every job lost stopping the sweep in
bounded time with a resume of identical data, and a refused job reported at once."""

import os
import subprocess
import sys
import time

import pytest
import xarray as xr

from granflow_cli.sweep import batch
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.executors import default_workers, executor_for, make_cluster

from ..results import assert_same_bytes, data_of
from .conftest import cached, job_ids, wait_for

pytestmark = [pytest.mark.slurm, pytest.mark.usefixtures("slurm_cluster")]

#: Two worker jobs of one core: 120 numerical phi solves (and the full model on each) at
#: tol 1e-9, in 8 tasks of ~0.1 s, long enough to cancel a job part-way.  At tol 1e-6
#: and 60 solves (9 tasks of ~15 ms, once the solves got faster) the cancelled job's
#: worker could be idle by then, with no task to rerun (a CI run, 2026-12-24).
LONG = """\
[sweep]
theta = {start = 21.0, stop = 30.0, num = 30}
l = [0.005, 0.01, 0.02, 0.04]
ratio = -1.0
eta = 3.0
[grid]
n_y = 101
[phi_bvp]
tol = 1e-9
[material]
mu_s = 0.38
[velocity]
model = "both"
[compute]
scheduler = "slurm"
jobs = 2
cores = 1
memory = "500MB"
walltime = "00:10:00"
[output]
path = "long.nc"
"""


def same_data(a, b, *, same_config=True):
    """Every variable of the two files holds the same bytes (the attributes of the run
    and the solves' own wall times aside; the config text too unless ``same_config``)."""
    x, y = data_of(a, without_wall_time=True), data_of(b, without_wall_time=True)
    if not same_config:
        del x.attrs["config"], y.attrs["config"]
    assert_same_bytes(x, y)
    xr.testing.assert_identical(x, y)


def granflow(*args, cwd):
    """``granflow args`` in a process of its own (so that a test can cancel its jobs)."""
    return subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", *map(str, args)],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory):
    """LONG computed in this process, one task after the other."""
    folder = tmp_path_factory.mktemp("reference")
    (folder / "long.toml").write_text(LONG)
    run = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "long.toml",
                          "--scheduler", "synchronous", "-o", "ref.nc", "--quiet"],
                         cwd=folder, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return folder / "ref.nc"


def test_slurm_gives_the_bytes_of_a_synchronous_run_with_every_slot_counted(cli, tmp_path):
    """configs/default.toml on two worker jobs of two cores: identical data; 4 slots in
    `plan`, the summary and run_slots; the prologue ran in the job, and the logs are in
    [compute] log_directory (none in the working directory)."""
    from pathlib import Path

    config = (Path(__file__).parents[2] / "configs" / "default.toml").read_text()
    (tmp_path / "d.toml").write_text(config)
    (tmp_path / "s.toml").write_text(config + """
[compute]
scheduler = "slurm"
jobs = 2
cores = 2
memory = "1GB"
interface = "lo"
log_directory = "joblogs"
job_script_prologue = ["echo granflow-prologue-ran"]
job_extra_directives = ["--comment=granflow-test"]
""")
    plan = cli("plan", "s.toml", "-o", "s.nc")
    assert plan.exit_code == 0, plan.output
    assert "2 batch jobs of 2 cores" in plan.output and ": 4 slots)" in plan.output
    local = cli("sweep", "d.toml", "-o", "local.nc", "--scheduler", "synchronous", "--quiet")
    assert local.exit_code == 0, local.output
    remote = cli("sweep", "s.toml", "-o", "s.nc")
    assert remote.exit_code == 0, remote.output
    assert "scheduler slurm, 4 slots" in remote.output
    # the [compute] table is the only difference between the two configs
    same_data(tmp_path / "local.nc", tmp_path / "s.nc", same_config=False)
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert ds.attrs["run_slots"] == 4 and ds.attrs["run_lost_workers"] == 0
    outs = sorted((tmp_path / "joblogs").glob("granflow-worker-*.out"))
    assert len(outs) == 2, list((tmp_path / "joblogs").iterdir())
    assert all("granflow-prologue-ran" in p.read_text() for p in outs)
    assert not list(tmp_path.glob("slurm-*.out"))


def test_the_executor_counts_the_slots_asked_for_before_any_job_starts(tmp_path,
                                                                       monkeypatch):
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)  # sbatch exports it
    compute = parse_config(LONG.replace("cores = 1", "cores = 3"),
                           output_path=str(tmp_path / "x.nc")).compute
    with executor_for(compute, 10, log_directory=str(tmp_path / "logs")) as executor:
        assert executor.slots == 6  # 2 jobs x 3 cores, asked for: none has connected yet
        assert executor.window == 12
        executor.client.wait_for_workers(2, timeout=60)
        assert list(executor.results(iter([]))) == []
        # the job's nanny kept glibc's malloc tuning (batch.KEEP_MALLOC_TUNING); a lambda
        # reads the worker's own os.environ, not a pickled copy of this process's
        values = executor.client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
        assert set(values.values()) == {None}
    assert not job_ids("granflow-worker")  # closing cancelled the jobs


def test_a_cancelled_worker_job_is_survived_and_reported(tmp_path, long_reference):
    (tmp_path / "long.toml").write_text(LONG)
    process = granflow("sweep", "long.toml", cwd=tmp_path)
    try:
        wait_for(lambda: cached(tmp_path / "long.nc.cache") >= 6, 120,
                 "6 tasks were finished", process)
        first = job_ids("granflow-worker")[0]
        subprocess.run(["scancel", first], check=True, timeout=20)
        out, err = process.communicate(timeout=180)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert f"granflow: batch job {first} ended (CANCELLED" in err, err
    # replaced, unless the other worker finished the sweep before the replacement was due
    replaced = int("replaced by batch job" in err)
    assert f"1 worker lost, 1 batch job ended and {replaced} replaced" in err, err
    with xr.open_dataset(tmp_path / "long.nc") as ds:
        assert ds.attrs["run_lost_workers"] == 1 and ds.attrs["run_lost_jobs"] == 1
        assert ds.attrs["run_replaced_jobs"] == replaced and ds.attrs["run_lost_tasks"] == 0
        assert ds.attrs["run_task_errors"] == 0 and ds.attrs["run_rerun_tasks"] >= 1
    same_data(long_reference, tmp_path / "long.nc")


#: LONG whose worker jobs fail at their start once the file stop-workers is in the folder
#: the jobs run in (the sweep's): the replacements of cancelled jobs fail too.
STOPPABLE = LONG.replace('walltime = "00:10:00"\n', 'walltime = "00:10:00"\n'
                         'job_script_prologue = ["if [ -e stop-workers ]; then exit 1; fi"]\n')


def test_every_job_lost_stops_the_sweep_and_a_resume_gives_the_same_data(tmp_path,
                                                                        long_reference):
    """Both jobs cancelled part-way, and every replacement failing at its start: the
    sweep stops with exit 1 and one line naming the cause and the job ids, its finished
    tasks cached; the rerun computes the rest and writes the reference's bytes."""
    assert STOPPABLE != LONG
    (tmp_path / "long.toml").write_text(STOPPABLE)
    process = granflow("sweep", "long.toml", cwd=tmp_path)
    try:
        wait_for(lambda: cached(tmp_path / "long.nc.cache") >= 2, 120,
                 "2 tasks were finished", process)
        (tmp_path / "stop-workers").touch()
        first = job_ids("granflow-worker")
        subprocess.run(["scancel"] + first, check=True, timeout=20)
        # a hang guard, not a speed target
        out, err = process.communicate(timeout=150)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert all(f"granflow: batch job {i} ended (CANCELLED" in err for i in first), err
    failed = [line for line in lines if "(FAILED, before its worker connected)" in line]
    assert len(failed) == batch.REPLACEMENTS_PER_JOB * 2, err  # every replacement
    last = lines[-1]
    assert last.startswith("granflow: every batch job is gone (job ") and ": FAILED" in last
    assert "4 of the 4 replacements allowed were made" in last, last
    assert "rerun the same command to resume" in last and "long.nc.cache" in last
    done = cached(tmp_path / "long.nc.cache")
    assert done >= 2 and not (tmp_path / "long.nc").exists()
    assert not job_ids("granflow-worker")  # nothing left queued or running
    (tmp_path / "stop-workers").unlink()
    again = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep",
                            "long.toml"], cwd=tmp_path, capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    with xr.open_dataset(tmp_path / "long.nc") as ds:  # a task caches one entry a kind
        assert ds.attrs["run_tasks_from_cache"] >= 1
        assert ds.attrs["run_tasks_from_cache"] + ds.attrs["run_tasks_computed"] == \
            ds.attrs["run_tasks"]
    same_data(long_reference, tmp_path / "long.nc", same_config=False)


def test_a_refused_job_is_one_line_and_exit_2_before_anything_is_computed(cli, tmp_path):
    (tmp_path / "long.toml").write_text(LONG.replace('memory = "500MB"',
                                                     'memory = "500MB"\nqueue = "nosuch"'))
    result = cli("sweep", "long.toml")
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output, result.output
    assert lines[0].startswith('Error: compute.scheduler = "slurm": sbatch refused the job: ')
    assert "invalid partition specified: nosuch" in lines[0]
    assert not any(tmp_path.glob("long.nc*"))  # no cache, no file, no logs
    assert not job_ids("granflow-worker")


def test_a_job_refused_at_its_submission_is_reported_with_sbatchs_message(tmp_path):
    """Past the preflight (sbatch --test-only), the submission itself: the same line."""
    compute = parse_config(LONG.replace('memory = "500MB"', 'memory = "500MB"\n'
                                        'queue = "nosuch"')).compute
    cluster = make_cluster(compute)
    try:
        jobs = batch.BatchJobs(cluster, "slurm", batch.job_options(compute, default_workers()),
                               compute.jobs)
        with pytest.raises(batch.JobRefused, match="sbatch refused the job: sbatch: error: "
                                                   "invalid partition specified: nosuch"):
            jobs.submit_all(compute)
        assert jobs.jobs == []
    finally:
        cluster.close()
