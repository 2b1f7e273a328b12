"""Where tasks run: in this process, or on a dask cluster (local, existing, or batch jobs).

Every executor yields results as they complete with a bounded number in flight, so the
memory of a run does not grow with the sweep.
"""

import logging
import os
import time
from collections import deque
from contextlib import contextmanager

from .tasks import located_error_text, task_error_text

#: ``distributed.scheduler.allowed-failures`` of the clusters started here: a task is
#: given up (KilledWorker -> task_error points) after its worker died this many times + 1.
#: Three is dask's default: a crash of the machine's worker is retried, a task that kills
#: every worker it runs on (memory) is not retried for ever.
ALLOWED_FAILURES = 3
#: How long to wait for an existing dask scheduler to answer: a running one answers in
#: milliseconds, a wrong address should fail fast (it took 21.5 s at 20 s).
CONNECT_TIMEOUT = "5s"
#: ``distributed.admin.low-level-log-length`` of the clients and clusters made here (dask:
#: 1000).  Their logs of recent messages keep the messages themselves, and a task's
#: message holds its inputs: the last 1000 tasks' inputs stayed in memory, and the
#: resident size of a threads sweep grew with it (1e6 points: 200 MiB peak, 166 MiB at
#: 20; ``python -m granflow_cli.bench.memory``).
LOW_LEVEL_LOG_LENGTH = 20
#: dask settings of the clusters granflow starts (not of a scheduler it is given).  Each
#: server's periodic callbacks cost the 2-core machine CPU the solves then lack: an idle
#: LocalCluster of 2 worker processes used 12.7 % of a core with dask's defaults, 10.3 %
#: without the profiler, 8.3 % also with the monitors at 1 h, and 2.1 % with the event
#: loop's tick at 1 s too (10 s of each, one run).  So: no worker profiler (it samples
#: every thread's stack every 10 ms for the dashboard's profile page, and its line cache
#: held 2 MiB of the heap's peak of a 3e6-point threads sweep, memray); the tick (a
#: health measure of the event loop, 20 ms) at 1 s; the system monitor (the dashboard's
#: CPU and memory plots) at 10 s; the memory monitor, which pauses or restarts a worker
#: over its memory limit, at 1 s instead of 0.1 s.
CLUSTER_CONFIG = {"distributed.admin.low-level-log-length": LOW_LEVEL_LOG_LENGTH,
                  "distributed.worker.profile.enabled": False,
                  "distributed.admin.tick.interval": "1s",
                  "distributed.admin.system-monitor.interval": "10s",
                  "distributed.worker.memory.monitor-interval": "1s"}
#: How long closing may take when a signal stops the run [s] (the target: stopped in 2 s).
STOP_TIMEOUT = 0.5
#: Estimated work [s] up to which short tasks travel to a worker together, as one dask
#: task.  Each dask task costs milliseconds of the scheduler's, the client's and the
#: worker's time, which on a 2-core machine is taken from the solves: a 30 x 20 map with
#: the full velocity (600 tasks) ran at 66 % parallel efficiency one task at a time and
#: 70-80 % in batches of up to 0.2 s (processes, two runs of 3 rounds; 0.4 s was no
#: better beyond the noise); 40 phi solves at 62 % alone and 67-79 % batched
#: (docs/report.md has the latest).  Short enough that an interrupt loses at most this
#: much finished work per worker.
BATCH_SECONDS = 0.2
#: Batches shrink as the work left does (guided self-scheduling): at most this fraction
#: of the estimated work left per slot, so that the last batches are short and the
#: workers finish together.
BATCH_SHARE = 0.25


class SynchronousExecutor:
    """Runs each task in this process, in order: for debugging and tracebacks."""

    slots = 1

    def results(self, items, total_cost=None):
        """Yield ``(tag, result, error_text)`` for ``items`` of ``(tag, function, arg)``."""
        for tag, function, arg in items:
            try:
                yield tag, function(arg), None
            except Exception as error:
                yield tag, None, located_error_text(error)

    def close(self, interrupted=False):
        pass


class DaskExecutor:
    """A :class:`distributed.Client` streaming results with ``as_completed``."""

    def __init__(self, client, cluster=None, window=None):
        self.client = client
        self.cluster = cluster
        try:
            self.slots = max(1, sum(client.nthreads().values()))
        except Exception:  # a batch cluster may have no worker yet
            self.slots = 1
        # Enough in flight to keep every thread busy while the main process writes; few
        # enough that results waiting to be written stay a bounded amount of memory.
        self.window = window or max(4, 2 * self.slots)

    def results(self, items, total_cost=None):
        """Yield ``(tag, result, error_text)`` for ``items`` of ``(tag, function, arg)``,
        as they complete.

        Items whose ``tag.cost`` (estimated seconds) is short are sent in batches of up to
        :data:`BATCH_SECONDS` of work, fewer as the ``total_cost`` left falls
        (:func:`batch_target`); each still yields its own result or error.  A batch that
        fails as a whole (its worker died) is sent again item by item, so that only the
        item that killed it is given up.
        """
        from distributed import as_completed

        from .tasks import run_batch

        items = iter(items)
        retry = deque()
        pending = {}
        completed = as_completed()
        left = total_cost or 0.0  # estimated seconds not yet sent

        def next_batch():
            nonlocal left
            if retry:
                return [retry.popleft()]
            batch, cost = [], 0.0
            target = batch_target(left, self.slots)
            while cost < target or not batch:
                try:
                    item = next(items)
                except StopIteration:
                    break
                batch.append(item)
                item_cost = getattr(item[0], "cost", 0.0) or 0.0
                cost += item_cost if item_cost > 0 else target  # unknown cost: alone
            left -= cost
            return batch

        def submit_next():
            batch = next_batch()
            if not batch:
                return False
            tag = batch[0][0]
            key = (f"{getattr(tag, 'kind', 'task')}-{getattr(tag, 'index', 0)}-{os.getpid()}-"
                   f"{time.monotonic_ns()}")
            if len(batch) == 1:
                future = self.client.submit(batch[0][1], batch[0][2], pure=False, key=key)
            else:
                future = self.client.submit(run_batch, [(f, a) for _, f, a in batch],
                                            pure=False, key=key)
            pending[future.key] = batch
            completed.add(future)
            return True

        for _ in range(self.window):
            if not submit_next():
                break
        for future in completed:
            batch = pending.pop(future.key)
            try:
                # A task that raised re-raises here; one whose workers all died raises
                # KilledWorker; a cancelled one CancelledError: each flags its points.
                outcome = future.result()
            except Exception as error:
                if len(batch) > 1 and type(error).__name__ == "KilledWorker":
                    retry.extend(batch)
                    outcome = None
                else:
                    outcome = [(None, task_error_text(error))] * len(batch)
            else:
                outcome = outcome if len(batch) > 1 else [(outcome, None)]
            future.release()
            del future
            while outcome:
                result, error = outcome.pop(0)
                yield batch.pop(0)[0], result, error
                result = None
            submit_next()  # a batch given up is resent item by item from here on

    def close(self, interrupted=False):
        """Close the client and the cluster started here.  ``interrupted`` (a signal is
        stopping the run): without waiting for running tasks (a thread in the middle of a
        solve cannot be stopped, and waiting for it took 38-40 s), and a close that times
        out is not an error -- the process is about to exit."""
        timeout = STOP_TIMEOUT if interrupted else 5
        if interrupted:  # tasks cancelled mid-run log tracebacks: the CLI says it in one line
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            # before the scheduler goes: workers left without one log tracebacks to the
            # terminal (they share its stderr)
            kill_local_workers()
        try:
            if interrupted:
                self.client.cancel(list(self.client.futures.values()), force=True)
            self.client.close(timeout=timeout)
        except Exception:
            if not interrupted:
                raise
        finally:
            STARTED_WORKERS.clear()
            if self.cluster is not None:
                try:
                    self.cluster.close(timeout=timeout)
                except Exception:
                    if not interrupted:
                        raise


#: What every task imports: loaded in each worker process before the first task (part of
#: the set-up time, not of the tasks'), so that a short solve does not wait 0.5-1 s for
#: scipy and the solvers to import in a fresh process.
WARM_MODULES = ("granflow_cli.sweep.tasks", "granflow_cli.bvp", "granflow_cli.bvp.velocity",
                # the phi solvers, imported by mode on first use (scipy.interpolate with
                # them: 30-50 ms of a worker's first 15 ms solve)
                "granflow_cli.bvp.regular", "granflow_cli.bvp.fixed", "granflow_cli.bvp.paper",
                "granflow_cli.model.ratio", "granflow_cli.model.velocity",
                "granflow_cli.model.full_velocity", "granflow_cli.io.writer")


def batch_target(cost_left, slots):
    """Estimated seconds of work to send as one batch when ``cost_left`` [s] is left for
    ``slots`` workers: :data:`BATCH_SECONDS`, or less near the end (0: one item)."""
    return min(BATCH_SECONDS, BATCH_SHARE * max(cost_left, 0.0) / max(slots, 1))


def _import_all(modules):
    import importlib

    for module in modules:
        importlib.import_module(module)


def _warm_up(client):
    """Import :data:`WARM_MODULES` in every worker now (batch jobs may have none yet)."""
    try:
        client.run(_import_all, WARM_MODULES)
    except Exception:  # a worker that cannot import fails its tasks visibly later
        pass


def _cmdline(process):
    import psutil

    try:
        return process.cmdline()
    except psutil.Error:
        return []


#: Process ids of the worker processes (nannies) of the clusters started here: the only
#: processes an interrupted run kills (a test's or a user's own cluster is left alone).
STARTED_WORKERS = set()


def _record_workers(cluster):
    for nanny in getattr(cluster, "workers", {}).values():
        pid = getattr(nanny, "pid", None)
        if pid:
            STARTED_WORKERS.add(int(pid))


def kill_local_workers(trackers_too=False):
    """Kill the worker processes of the clusters started here (nannies, workers); returns
    whether there were any.  With ``trackers_too`` (the process is about to exit),
    multiprocessing's resource tracker last: killed earlier it is relaunched (and warns),
    left alone at an abrupt exit it warns of the workers' semaphores."""
    import psutil

    workers = []
    for pid in sorted(STARTED_WORKERS):
        try:
            nanny = psutil.Process(pid)
            workers += [nanny] + nanny.children(recursive=True)
        except psutil.NoSuchProcess:
            pass
    STARTED_WORKERS.clear()
    _kill(workers)
    psutil.wait_procs(workers, timeout=1.0)
    if trackers_too:
        _kill([c for c in psutil.Process().children()
               if "resource_tracker" in " ".join(_cmdline(c))])
    return bool(workers)


def _kill(processes):
    import psutil

    for process in processes:
        try:
            process.kill()
        except psutil.NoSuchProcess:
            pass


def default_workers():
    """One worker (process or thread) per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def make_cluster(compute):
    """The dask cluster object for ``compute`` (not yet scaled, nothing submitted).

    ``threads``/``processes``: a LocalCluster on 127.0.0.1 without dashboard.
    ``slurm``/``pbs``: a dask-jobqueue cluster configured from [compute]: ``cores`` and
    ``memory`` per job, ``walltime``, ``queue``, ``account``, and ``workers`` worker
    processes per job; the caller scales it to ``jobs`` jobs.
    """
    workers = compute.workers or default_workers()
    if compute.scheduler in ("threads", "processes"):
        import dask
        from distributed import LocalCluster

        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
            if compute.scheduler == "threads":  # one in-process worker (inproc://)
                return LocalCluster(n_workers=1, threads_per_worker=workers, processes=False,
                                    dashboard_address=":0", silence_logs=logging.ERROR)
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                host="127.0.0.1", dashboard_address=":0",
                                silence_logs=logging.ERROR)
    if compute.scheduler in ("slurm", "pbs"):
        if compute.scheduler == "slurm":
            from dask_jobqueue import SLURMCluster as Cluster
        else:
            from dask_jobqueue import PBSCluster as Cluster
        cores = compute.cores or workers
        kwargs = {"cores": cores, "memory": compute.memory or f"{2 * cores}GB",
                  "processes": compute.workers or 1}
        for key in ("walltime", "queue", "account"):
            if getattr(compute, key) is not None:
                kwargs[key] = getattr(compute, key)
        return Cluster(**kwargs)
    raise ValueError(f"no cluster for scheduler {compute.scheduler!r}")


def _require_submit_command(scheduler):
    """Refuse a batch scheduler whose submit command is missing, before any job is made.

    dask-jobqueue would otherwise retry the submission forever, logging tracebacks.
    """
    import shutil

    from .config import ConfigError

    submit = {"slurm": "sbatch", "pbs": "qsub"}[scheduler]
    if shutil.which(submit) is None:
        raise ConfigError("compute.scheduler", scheduler,
                          f"needs {submit} on PATH: run on the cluster's login node, or "
                          "choose threads or processes")


def check_scheduler(compute):
    """What can be checked of the scheduler before a run: a batch scheduler's submit
    command (the distributed address is checked when the client connects)."""
    if compute.scheduler in ("slurm", "pbs"):
        _require_submit_command(compute.scheduler)


def runs_in_process(compute, n_tasks=None):
    """Whether the tasks run in this process, one by one, rather than on ``compute.scheduler``.

    ``synchronous`` asked for, or the default scheduler (not given) and at most one task
    (``n_tasks``: point chunks plus groups of numerical phi solves): a cluster's start-up
    (seconds) would cost more than it can save.
    """
    return compute.scheduler == "synchronous" or (
        not compute.scheduler_given and n_tasks is not None and n_tasks <= 1)


#: Estimated seconds of GIL-bound solves (:meth:`~granflow_cli.sweep.plan.Plan.gil_seconds`)
#: above which a sweep without a chosen scheduler runs on processes: their start-up
#: (1.2-1.5 s on the project's 2-core machine) is then paid back.  40 phi solves
#: (~0.8 s) ran as fast on either; a 30 x 20 map with the full velocity took 51 s on
#: threads and 30 s on processes (``python -m granflow_cli.bench.sweep``).  Below it, a
#: sweep of GIL-bound solves alone runs in this process: two threads ran 40 phi solves in
#: 2.0-2.2 s, one after the other in 0.85 s.
PROCESSES_ABOVE_SECONDS = 2.0


def scheduler_for(compute, plan):
    """The scheduler the tasks of ``plan`` run on, and why, in words ("" when ``compute``
    chose it or it is the default for numpy-bound work, threads: numpy releases the GIL).

    ``synchronous`` where :func:`runs_in_process`.  Without a chosen scheduler, solves that
    hold the GIL (:meth:`~granflow_cli.sweep.plan.Plan.gil_seconds`) run on processes when
    they are worth more than :data:`PROCESSES_ABOVE_SECONDS`, and in this process when
    they are all the sweep has and are worth less.
    """
    if runs_in_process(compute, plan.n_tasks()):
        return "synchronous", ""
    if compute.scheduler_given or compute.scheduler != "threads":
        return compute.scheduler, ""
    gil = plan.gil_seconds()
    if gil > PROCESSES_ABOVE_SECONDS:
        return "processes", (f"no scheduler chosen, and ~{gil:.0f} s of numerical solves "
                             f"hold the GIL, which threads share")
    if gil and all(plan.holds_gil(k) for k in plan.task_kinds()):
        return "synchronous", (f"no scheduler chosen, and the numerical solves (~{gil:.1f} s) "
                               f"hold the GIL: threads would share it, processes take longer "
                               f"to start")
    return compute.scheduler, ""


def _dask_executor(compute):
    """A :class:`DaskExecutor` on ``compute.scheduler``: a client of an existing scheduler,
    or of a cluster started here (local or batch jobs)."""
    from distributed import Client

    if compute.scheduler == "distributed":
        from .config import ConfigError

        try:
            client = Client(compute.address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise ConfigError("compute.address", compute.address,
                              f"no dask scheduler answered ({type(error).__name__}); "
                              "check the address and that the scheduler is running") from None
        executor = DaskExecutor(client)
    else:
        if compute.scheduler in ("slurm", "pbs"):
            _require_submit_command(compute.scheduler)
        cluster = make_cluster(compute)
        if compute.scheduler in ("slurm", "pbs"):
            cluster.scale(jobs=compute.jobs)
        else:
            _record_workers(cluster)
        try:
            client = Client(cluster)
        except BaseException:
            cluster.close()
            raise
        executor = DaskExecutor(client, cluster)
    return executor


@contextmanager
def executor_for(compute, n_tasks=None):
    """The executor of ``compute.scheduler`` (see :func:`runs_in_process`), closed (cluster
    included) on exit."""
    if runs_in_process(compute, n_tasks):
        executor = SynchronousExecutor()
    else:
        import dask
        import distributed  # noqa: F401 -- its defaults first: set() restores what it found

        # set while the cluster, its workers and the client are made: they read it then
        with dask.config.set(CLUSTER_CONFIG):
            executor = _dask_executor(compute)
        if compute.scheduler != "threads":
            _warm_up(executor.client)
    try:
        yield executor
    except BaseException:
        executor.close(interrupted=True)
        raise
    executor.close()


