"""Batch jobs of a SLURM or PBS cluster (dask-jobqueue), each tracked by its job id.

The jobs are submitted here one at a time, not by dask-jobqueue's ``scale()``, which
submits in the background: a job the batch system refuses is then reported at once, in
one line with the batch system's own message, before anything is computed (through
``scale()`` it was a traceback in the log, and the sweep waited for ever).  While the
sweep runs, :meth:`BatchJobs.check` asks the batch system which jobs are still queued or
running: a job that ended (cancelled, past its walltime, failed) is replaced, up to
:data:`REPLACEMENTS_PER_JOB` per job asked for; when no job is left and none may be
replaced the sweep stops (:class:`JobsLost`), with every finished task in its cache.
SLURM and PBS take the same path; only the commands differ (:data:`COMMANDS`).
"""

import logging
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .config import ConfigError

log = logging.getLogger(__name__)

#: Per batch system: submit, cancel, and list the given jobs' states.
COMMANDS = {"slurm": {"submit": "sbatch", "cancel": "scancel",
                      # --states=all: the jobs that ended too (CANCELLED, TIMEOUT, FAILED),
                      # while SLURM remembers them; squeue shows only live ones otherwise
                      "status": ["squeue", "--noheader", "--format=%i %T", "--states=all",
                                 "--jobs"]},
            "pbs": {"submit": "qsub", "cancel": "qdel", "status": ["qstat"]}}
#: States after which a job runs no worker any more (SLURM's names; PBS's letters: E
#: exiting, F finished, C completed by Torque).  A job the batch system no longer lists
#: has ended too (SLURM forgets a finished job after MinJobAge, 300 s by default).
ENDED = {"BOOT_FAIL", "CANCELLED", "COMPLETED", "COMPLETING", "DEADLINE", "FAILED",
         "NODE_FAIL", "OUT_OF_MEMORY", "PREEMPTED", "REVOKED", "SPECIAL_EXIT", "STOPPED",
         "TIMEOUT", "E", "F", "C"}
#: SLURM's state between a job's end and its final state (CANCELLED, TIMEOUT, ...): it
#: is asked again each second, for up to this long [s], to say why the job ended.
COMPLETING_SECONDS = 30.0
#: What the status command says of a job it no longer knows (it has ended).
FORGOTTEN = ("Invalid job id", "Unknown Job Id", "Job has finished")
#: How often [s] the batch system is asked about the jobs while the sweep waits for a
#: result: a lost job is replaced (or the sweep stopped) this long after the batch
#: system reports it ended.  One squeue call took 10-20 ms.
CHECK_SECONDS = 5.0
#: How long ``sbatch --test-only`` may take before the check is left to the submission.
TEST_ONLY_SECONDS = 30
#: Lost jobs replaced per job asked for: a sweep outlives a walltime or a cancelled job
#: this many times over, but a job that fails at once (a bad prologue, a python that is
#: not there on the nodes) is not resubmitted for ever.
REPLACEMENTS_PER_JOB = 2
#: The job name the batch system shows (squeue, qstat) and the logs are named after.
JOB_NAME = "granflow-worker"


class JobRefused(ConfigError):
    """The batch system refused a job at submission (exit 2: the config must change)."""


class WorkersLost(Exception):
    """Every worker is gone and none is coming: the sweep stops (exit 1), the finished
    tasks kept in its cache.  ``progress``: ``(tasks done, tasks, cache folder)``, set by
    the run."""

    progress = None


class JobsLost(WorkersLost):
    """Every batch job is gone and none may be replaced."""


def job_class(scheduler):
    """dask-jobqueue's job class of ``scheduler`` ("slurm" or "pbs")."""
    if scheduler == "slurm":
        from dask_jobqueue.slurm import SLURMJob

        return SLURMJob
    from dask_jobqueue.pbs import PBSJob

    return PBSJob


def cluster_class(scheduler):
    """dask-jobqueue's cluster class of ``scheduler`` (it runs the dask scheduler here)."""
    if scheduler == "slurm":
        from dask_jobqueue import SLURMCluster

        return SLURMCluster
    from dask_jobqueue import PBSCluster

    return PBSCluster


#: The first line of every worker job's script: its nanny leaves glibc's malloc tuning to
#: glibc, as on a local cluster (``executors.CLUSTER_CONFIG``: dask's
#: ``MALLOC_TRIM_THRESHOLD_=65536`` cost the solves 7-20 % more CPU).  dask reads a
#: ``DASK_*`` variable as config and merges the dict into its defaults; a user's own
#: ``MALLOC_TRIM_THRESHOLD_``, exported to the job, still wins, as do their prologue's
#: lines, which come after.
KEEP_MALLOC_TUNING = \
    "export DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON=\"{'MALLOC_TRIM_THRESHOLD_': None}\""


def job_options(compute, default_workers, log_directory=None):
    """The keyword arguments of a dask-jobqueue job (and cluster) from [compute].

    ``cores`` per job (default: ``workers``, else ``default_workers``), ``memory`` (2 GB a
    core), ``processes`` = ``workers`` (1), ``walltime``, ``queue``, ``account``,
    ``job_extra_directives``, ``job_script_prologue`` (after :data:`KEEP_MALLOC_TUNING`),
    ``interface``, and the logs in ``log_directory`` (None: where the batch system puts
    them).
    """
    cores = compute.cores or compute.workers or default_workers
    options = {"cores": cores, "memory": compute.memory or f"{2 * cores}GB",
               "processes": compute.workers or 1, "job_name": JOB_NAME,
               "job_extra_directives": list(compute.job_extra_directives),
               "job_script_prologue": [KEEP_MALLOC_TUNING, *compute.job_script_prologue],
               "interface": compute.interface, "log_directory": log_directory}
    for key in ("walltime", "queue", "account"):
        if getattr(compute, key) is not None:
            options[key] = getattr(compute, key)
    return options


def slots_of(options, jobs):
    """Worker threads of ``jobs`` jobs of ``options``: dask-jobqueue gives each job
    ``processes`` workers of ``cores // processes`` threads."""
    processes = options["processes"]
    return jobs * processes * max(1, options["cores"] // processes)


def one_line(error):
    """The batch system's own message in a failed submission's error: its stderr, on one
    line (dask-jobqueue's text around it names the command and the exit code)."""
    text = str(error)
    if "stderr:" in text:
        text = text.split("stderr:", 1)[1]
    lines = str(error).splitlines()
    return " ".join(text.split()) or (lines[0] if lines else "no message")


def check_submission(compute, default_workers):
    """What can be checked of a batch job before a run: the submit command is on PATH and,
    with SLURM, ``sbatch --test-only`` accepts the job script (the partition, account,
    cores, memory, walltime and extra directives); raises :class:`JobRefused`."""
    submit = COMMANDS[compute.scheduler]["submit"]
    if shutil.which(submit) is None:
        # dask-jobqueue would otherwise retry the submission forever, logging tracebacks
        raise ConfigError("compute.scheduler", compute.scheduler,
                          f"needs {submit} on PATH: run on the cluster's login node, or "
                          "choose threads or processes")
    if compute.interface is not None:
        import psutil

        names = sorted(psutil.net_if_addrs())
        if compute.interface not in names:
            raise ConfigError("compute.interface", compute.interface,
                              f"no such network interface on this machine (it has "
                              f"{', '.join(names)}); name one the scheduler and the "
                              "workers share")
    if compute.scheduler != "slurm":
        return  # qsub has no dry run: a refusal is reported at the submission
    options = job_options(compute, default_workers)
    # the folder of the logs is not made for a dry run
    options["log_directory"] = None
    job = job_class("slurm")("tcp://127.0.0.1:1", name="granflow-check", **options)
    with tempfile.NamedTemporaryFile("w", suffix=".sh") as script:
        script.write(job.job_script())
        script.flush()
        try:
            run = subprocess.run([submit, "--test-only", script.name], capture_output=True,
                                 text=True, timeout=TEST_ONLY_SECONDS)
        except subprocess.TimeoutExpired:
            return  # a busy controller: the submission itself will tell
    if run.returncode != 0:
        raise _refused(compute, f"{submit} refused the job: {one_line(run.stderr)}")


def _refused(compute, message):
    return JobRefused("compute.scheduler", compute.scheduler,
                      f"{message}; check [compute] queue, account, cores, memory, walltime "
                      "and job_extra_directives")


@dataclass
class Job:
    """One batch job: the dask-jobqueue job object and what became of it."""

    name: str
    job: object
    submitted: float
    state: str = "PENDING"
    connected: bool = False
    ended: str = ""  #: why it is gone ("" while it is queued or running)
    completing_since: float = 0.0

    @property
    def id(self):
        return self.job.job_id


class BatchJobs:
    """The worker jobs of one sweep on a dask-jobqueue cluster (its dask scheduler).

    ``slots``: the worker threads asked for, whether or not the jobs have started.
    ``lost``: the jobs that ended while the sweep ran, each ``(job id, why)``;
    ``replaced``: how many were resubmitted.
    """

    def __init__(self, cluster, scheduler, options, jobs):
        self.cluster = cluster
        self.scheduler = scheduler
        self.options = options
        self.asked = jobs
        self.slots = slots_of(options, jobs)
        self.jobs = []
        self.lost = []
        self.replaced = 0
        self.replacements_left = REPLACEMENTS_PER_JOB * jobs
        self.refusal = ""
        #: a job is COMPLETING: ask again at the next watch, for its final state
        self.settling = False
        self._unreplaced = []  #: lines of lost jobs not yet replaced (found at a stage's end)
        self._count = 0
        self._checked = 0.0
        self._commands = COMMANDS[scheduler]

    def submit_all(self, compute):
        """Submit the jobs asked for; a refusal raises :class:`JobRefused` (the jobs
        already submitted are cancelled)."""
        try:
            for _ in range(self.asked):
                self._submit()
        except RuntimeError as error:
            self.close()
            raise _refused(compute, f"{self._commands['submit']} refused the job: "
                                    f"{one_line(error)}") from None

    def _submit(self):
        name = f"granflow-{self._count}"
        self._count += 1
        job = job_class(self.scheduler)(self.cluster.scheduler_address, name=name,
                                        **self.options)
        self.cluster.sync(job.start)  # runs the submit command; raises if it is refused
        self.jobs.append(Job(name, job, time.monotonic()))
        return self.jobs[-1]

    def log_of(self, job):
        """The batch system's log files of ``job`` (dask-jobqueue's names), if known."""
        folder = self.options.get("log_directory")
        if not folder:
            return ""
        return str(Path(folder) / f"{JOB_NAME}-{job.id}.err")

    def seen(self, worker_names):
        """Mark the jobs whose dask workers (by name) have connected."""
        names = list(worker_names)
        for job in self.jobs:
            if not job.connected and any(w == job.name or w.startswith(job.name + "-")
                                         for w in names):
                job.connected = True

    def check(self, now=None, force=False, replace=True):
        """Compare the jobs with the batch system (every :data:`CHECK_SECONDS`, or now
        with ``force``: a worker was lost): replace those that ended (with ``replace``),
        while replacements are left; raise :class:`JobsLost` when none is queued or
        running any more.  Returns the lines that say what happened (one per lost job,
        with its replacement)."""
        now = time.monotonic() if now is None else now
        if not force and now - self._checked < CHECK_SECONDS:
            return []
        self._checked = now
        live = [job for job in self.jobs if not job.ended]
        states = self._states([job.id for job in live])
        if states is None:  # the batch system did not answer: ask again next time
            return []
        lines, found = [], []
        self.settling = False
        for job in live:
            state = states.get(job.id)
            if state == "COMPLETING" and job.state != "COMPLETING":
                job.completing_since = now
            if state == "COMPLETING" and now - job.completing_since < COMPLETING_SECONDS:
                job.state, self.settling = state, True  # its final state is coming
                continue
            if state is not None and state not in ENDED:
                job.state = state
                continue
            job.ended = state or "no longer in the queue"
            when = "" if job.connected else ", before its worker connected"
            log_file = self.log_of(job)
            self.lost.append((job.id, job.ended))
            line = f"batch job {job.id} ended ({job.ended}{when})"
            if log_file:
                line += f"; its log: {log_file}"
            found.append(line)
        if not replace:  # said now, replaced if the sweep goes on (another stage)
            self._unreplaced += found
            for line in found:
                log.warning(line)
            return found
        for line in self._unreplaced + found:
            lines.append(self._replace(line))
            log.warning(lines[-1])
        self._unreplaced = []
        if not any(not job.ended for job in self.jobs):
            gone = ", ".join(f"{job_id}: {why}" for job_id, why in self.lost[-3:])
            more = f" and {len(self.lost) - 3} more" if len(self.lost) > 3 else ""
            refused = f" (the last was refused: {self.refusal})" if self.refusal else ""
            raise JobsLost(f"every batch job is gone (job {gone}{more}); {self.replaced} of "
                           f"the {REPLACEMENTS_PER_JOB * self.asked} replacements allowed "
                           f"were made{refused}")
        return lines

    def _replace(self, line):
        """Submit a job in place of a lost one, if replacements are left; ``line`` (the
        loss) with what was done."""
        if self.replacements_left <= 0:
            return (f"{line}; not replaced (the {REPLACEMENTS_PER_JOB * self.asked} "
                    "replacements allowed are used)")
        self.replacements_left -= 1
        try:
            new = self._submit()
        except RuntimeError as error:
            self.refusal = one_line(error)
            return f"{line}; its replacement was refused: {self.refusal}"
        self.replaced += 1
        return f"{line}; replaced by batch job {new.id}"

    def _states(self, ids):
        """``{job id: state}`` of the jobs the batch system lists; None if it failed."""
        if not ids:
            return {}
        command = list(self._commands["status"])
        command += [",".join(ids)] if self.scheduler == "slurm" else ids
        try:
            run = subprocess.run(command, capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        # a job the batch system has forgotten is an error of its own ("Invalid job id" in
        # squeue, "Unknown Job Id" in qstat): ended; any other failure is no answer
        if run.returncode != 0 and not any(m in run.stderr for m in FORGOTTEN):
            return None
        states = {}
        for line in run.stdout.splitlines():
            parts = line.split()
            if self.scheduler == "slurm" and len(parts) >= 2:
                states[parts[0]] = parts[1]
            elif self.scheduler == "pbs" and len(parts) >= 5:
                # "Job id  Name  User  Time Use  S  Queue": the state is the fifth column
                job_id = next((i for i in ids
                               if parts[0].split(".")[0] == i.split(".")[0]), None)
                if job_id is not None:
                    states[job_id] = parts[4]
        return states

    def waiting(self):
        """One line on the jobs that have not started yet (None if a worker connected)."""
        if any(job.connected for job in self.jobs):
            return None
        queued = [job for job in self.jobs if not job.ended]
        return ", ".join(f"{job.id} {job.state}" for job in queued) or None

    def close(self):
        """Cancel every job still queued or running (one cancel command)."""
        ids = [job.id for job in self.jobs if job.id and not job.ended]
        if not ids:
            return
        try:
            subprocess.run([self._commands["cancel"]] + ids, capture_output=True,
                           timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            print(f"granflow: could not cancel batch jobs {' '.join(ids)}", file=sys.stderr)
