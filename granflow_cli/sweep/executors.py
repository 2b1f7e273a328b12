"""Where tasks run: in this process, or on a dask cluster (local, existing, or batch jobs).

Every executor yields results as they complete with a bounded number in flight, so the
memory of a run does not grow with the sweep.
"""

import logging
import os
import time
from collections import deque
from contextlib import contextmanager

from .batch import (BatchJobs, WorkersLost, check_submission, cluster_class, job_options)
from .tasks import located_error_text, task_error_text

LOG = logging.getLogger("granflow_cli")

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
#: over its memory limit, at 1 s instead of 0.1 s.  And the worker processes keep glibc's
#: own malloc tuning: dask sets ``MALLOC_TRIM_THRESHOLD_=65536`` in a nanny's worker, which
#: fixes the thresholds glibc otherwise raises after large frees, so the heap top is given
#: back and faulted in again around every solve's arrays: 300 phi and velocity solves took
#: 7-20 % more CPU (0.43-0.47 s against 0.39-0.40 s, 40 % more page faults, one process),
#: and the 80 x 80 map on 2 processes ran at 78-92 % efficiency (median ~85 %) with it,
#: 88-93 % (median ~91 %) without, in six interleaved rounds.  A value the user sets in
#: the environment is still passed on (dask's None means: not set by dask).
CLUSTER_CONFIG = {"distributed.admin.low-level-log-length": LOW_LEVEL_LOG_LENGTH,
                  "distributed.worker.profile.enabled": False,
                  "distributed.admin.tick.interval": "1s",
                  "distributed.admin.system-monitor.interval": "10s",
                  "distributed.worker.memory.monitor-interval": "1s",
                  "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
#: How long closing may take when a signal stops the run [s] (the target: stopped in 2 s).
STOP_TIMEOUT = 0.5
#: Estimated work [s] up to which short tasks travel to a worker together, as one dask
#: task.  Each dask task costs milliseconds of the scheduler's, the client's and the
#: worker's time, which on a 2-core machine is taken from the solves: a 30 x 20 map with
#: the full velocity (600 tasks) ran at 66 % parallel efficiency one task at a time and
#: 70-80 % in batches of up to 0.2 s (processes, two runs of 3 rounds; 0.4 s was no
#: better beyond the noise); 40 phi solves at 62 % alone and 67-79 % batched
#: (docs/report.md has the latest).  Once the solves got fast, the 80 x 80 map's 100
#: tasks of 0.13 s made 50 dask tasks at 0.2 s: its two-process phase took 7.14-7.27 s
#: at 0.2 s, 6.94-7.13 s at 0.5 s and 6.86-7.05 s at 1 s (88-90, 90-93 and 90-94 %
#: efficiency; six interleaved rounds in quiet minutes, each in this order; four more in
#: the reverse order: 6.82-7.13 s at 1 s against 7.08-7.31 s at 0.2 s).
#: Smaller maps do not reach it (the work left decides, :data:`BATCH_SHARE`).  Short
#: enough that an interrupt loses at most this much finished work per worker.
BATCH_SECONDS = 1.0
#: Batches shrink as the work left does (guided self-scheduling): at most this fraction
#: of the estimated work left per slot, so that the last batches are short and the
#: workers finish together.
BATCH_SHARE = 0.25
#: How often [s] a waiting executor asks the scheduler for its workers (one round trip;
#: the batch system is asked every :data:`~.batch.CHECK_SECONDS`).
WATCH_SECONDS = 1.0
#: With no batch jobs to ask about (an existing dask scheduler, a local cluster): the
#: sweep stops when its scheduler has had no worker this long [s] while tasks wait.  A
#: local worker that dies is restarted by its nanny in about a second; a user's own
#: cluster that lost every worker is not coming back by itself.
NO_WORKER_SECONDS = 60.0
#: While no batch job has started, a line says what the batch system reports, this
#: often [s] (a busy queue can hold a job for hours: that is no hang, but worth saying).
WAITING_NOTE_SECONDS = 60.0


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


class AbandonedGathers(logging.Filter):
    """Drops asyncio's "Task exception was never retrieved" for distributed's ``AllExit``.

    A result waited for with a timeout while its worker was lost leaves a gather behind;
    it ends with ``AllExit`` as the client closes, and asyncio says so whenever the task is
    collected -- on the client's own thread, after :meth:`DaskExecutor.close` has restored
    the logging it silenced (the every-job-lost test printed the traceback in 1 run of 3).
    The gather was given up on purpose: nothing is lost by not saying it.
    """

    def filter(self, record):
        error = record.exc_info[1] if record.exc_info else None
        return not (error is not None and type(error).__name__ == "AllExit")


#: Installed once, on the logger asyncio reports unretrieved task exceptions to.
_ABANDONED_GATHERS = AbandonedGathers()


class DaskExecutor:
    """A :class:`distributed.Client` streaming results with ``as_completed``.

    ``slots``: the worker threads the cluster was asked for (a batch cluster's jobs times
    their threads, counted before any job has started), else those connected at the
    start.  While it waits for results it follows the workers (:meth:`_watch`): the
    threads connected now size the batches and the window, a worker that leaves
    unexpectedly is counted (``lost_workers``) with the tasks it held
    (``rerun_tasks``: those that then finished elsewhere), and ``jobs``
    (:class:`~.batch.BatchJobs`) are checked against the batch system.
    """

    def __init__(self, client, cluster=None, window=None, jobs=None):
        logging.getLogger("asyncio").addFilter(_ABANDONED_GATHERS)  # addFilter keeps one copy
        self.client = client
        self.cluster = cluster
        self.jobs = jobs
        if jobs is not None:
            self.slots = jobs.slots
        else:
            try:
                self.slots = max(1, sum(client.nthreads().values()))
            except Exception:  # a scheduler without workers yet
                self.slots = 1
        self.live_slots = None if jobs is not None else self.slots
        self.fixed_window = window
        self.lost_workers = 0
        self.rerun_tasks = 0
        #: one line per lost worker or job, and per replacement, in order
        self.events = []
        self._lost_keys = set()
        self._event_queue = deque()
        self._watched = 0.0
        self._unchecked_loss = False
        self._no_worker_since = None
        self._names = {}  #: worker address -> name, of every worker seen
        self._keys = set()  #: the keys of this sweep's tasks in flight
        try:
            client.subscribe_topic("all", self._event_queue.append)
        except Exception:  # an old scheduler without events: losses go uncounted
            pass

    @property
    def window(self):
        """Tasks in flight: enough to keep every thread busy while the main process
        writes, few enough that results waiting to be written stay a bounded amount of
        memory (from the threads asked for, or connected if more)."""
        if self.fixed_window:
            return self.fixed_window
        return max(4, 2 * max(self.slots, self.live_slots or 0))

    def _slots_now(self):
        return self.live_slots or self.slots

    def _watch(self, waiting, final=False):
        """Follow the workers (every :data:`WATCH_SECONDS`): count the lost ones, refresh
        the threads connected, check the batch jobs; raise
        :class:`~.batch.WorkersLost` when none is left and none is coming."""
        changed = False
        while self._event_queue:
            _, message = self._event_queue.popleft()
            if not isinstance(message, dict):
                continue
            action = message.get("action")
            if action == "remove-worker" and not message.get("expected"):
                self.lost_workers += 1
                if self.jobs is not None:  # it had connected, however briefly
                    self.jobs.seen([self._names.get(message.get("worker"), "")])
                    self._unchecked_loss = True  # ask the batch system now
                held = set(message.get("processing-tasks", ())) & self._keys
                self._lost_keys |= held
                self.events.append(f"worker {message.get('worker', '?')} lost, with "
                                   f"{len(held)} task{'' if len(held) == 1 else 's'} of "
                                   f"this sweep")
                changed = True
            elif action in ("add-worker", "remove-worker"):
                changed = True
        now = time.monotonic()
        if not (changed or final or now - self._watched >= WATCH_SECONDS):
            return
        self._watched = now
        try:
            workers = self.client.scheduler_info(n_workers=-1)["workers"]
        except Exception:
            return
        self._names.update({address: str(w.get("name", "")) for address, w in workers.items()})
        threads = sum(int(w.get("nthreads", 0)) for w in workers.values())
        self.live_slots = threads or None
        if self.jobs is not None:
            self.jobs.seen(self._names[a] for a in workers)
            force = self._unchecked_loss or self.jobs.settling
            self._unchecked_loss = False
            # at the end, a lost job is reported but not replaced: nothing is left to do
            # (each line is logged as it happens, before a JobsLost that may follow it)
            self.events += self.jobs.check(now, force=force, replace=not final)
            if waiting and not threads and self._no_worker_since is not None and \
                    now - self._no_worker_since > WAITING_NOTE_SECONDS:
                note = self.jobs.waiting()
                if note:
                    LOG.warning(f"waiting for batch jobs to start: {note}")
                self._no_worker_since = now
        if threads:
            self._no_worker_since = None
        elif self._no_worker_since is None:
            self._no_worker_since = now
        elif self.jobs is None and waiting and now - self._no_worker_since > NO_WORKER_SECONDS:
            raise WorkersLost(f"no dask worker for {NO_WORKER_SECONDS:.0f} s (every worker "
                              f"is gone from the scheduler {self.client.scheduler.address})")

    def _completed(self, completed):
        """The futures of ``completed`` as they finish, following the workers while it
        waits (as_completed's own iteration would wait for ever with no worker left)."""
        while True:
            self._watch(waiting=False)
            while not completed.has_ready():
                if completed.is_empty():
                    return
                self._watch(waiting=True)
                with completed.thread_condition:
                    completed.thread_condition.wait(timeout=0.1)
            yield next(completed)

    def _result(self, future):
        """``future.result()``, following the workers while it waits: a result held by
        a worker that is then lost is computed again, and with no worker left the gather
        would wait for ever."""
        while True:
            try:
                return future.result(timeout=WATCH_SECONDS)
            except TimeoutError:
                if future.status == "error":  # the task's own TimeoutError
                    raise
                self._watch(waiting=True)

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
        self._keys = pending.keys()
        completed = as_completed()
        left = total_cost or 0.0  # estimated seconds not yet sent

        def next_batch():
            nonlocal left
            if retry:
                return [retry.popleft()]
            batch, cost = [], 0.0
            target = batch_target(left, self._slots_now())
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

        def fill():
            while len(pending) < self.window and submit_next():
                pass

        fill()
        for future in self._completed(completed):
            batch = pending.pop(future.key)
            # held by a worker that was lost: the scheduler sent it to another one
            rerun = future.key in self._lost_keys
            self._lost_keys.discard(future.key)
            try:
                # A task that raised re-raises here; one whose workers all died raises
                # KilledWorker; a cancelled one CancelledError: each flags its points.
                outcome = self._result(future)
            except Exception as error:
                if len(batch) > 1 and type(error).__name__ == "KilledWorker":
                    retry.extend(batch)  # each runs again, alone
                    rerun, outcome = True, None
                else:  # given up: counted as lost tasks (KilledWorker), not re-run
                    rerun, outcome = False, [(None, task_error_text(error))] * len(batch)
            else:
                outcome = outcome if len(batch) > 1 else [(outcome, None)]
            if rerun:
                self.rerun_tasks += len(batch)
            future.release()
            del future
            while outcome:
                result, error = outcome.pop(0)
                yield batch.pop(0)[0], result, error
                result = None
            fill()  # a batch given up is resent item by item from here on
        self._watch(waiting=False, final=True)  # the losses of the last moments count too

    def close(self, interrupted=False):
        """Close the client, the batch jobs and the cluster started here.  ``interrupted``
        (a signal is stopping the run, or every worker is gone): without waiting for running tasks (a thread in the middle of a
        solve cannot be stopped, and waiting for it took 38-40 s), and a close that times
        out is not an error -- the process is about to exit."""
        timeout = STOP_TIMEOUT if interrupted else 5
        if interrupted:  # tasks cancelled mid-run log tracebacks: the CLI says it in one line
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            # a result waited for with a timeout while its worker was lost leaves a gather
            # behind, which raises AllExit as the client closes: no logger says it while
            # this closes (the level before is restored after)
            disabled = logging.root.manager.disable
            logging.disable(logging.ERROR)
            # before the scheduler goes: workers left without one log tracebacks to the
            # terminal (they share its stderr)
            kill_local_workers()
        try:
            try:
                self.client.unsubscribe_topic("all")
            except Exception:
                pass
            if self.jobs is not None:
                self.jobs.close()
            if interrupted:
                self.client.cancel(list(self.client.futures.values()), force=True)
            self.client.close(timeout=timeout)
        except Exception:
            if not interrupted:
                raise
        finally:
            STARTED_WORKERS.clear()
            try:
                if self.cluster is not None:
                    self.cluster.close(timeout=timeout)
            except Exception:
                if not interrupted:
                    raise
            finally:
                if interrupted:
                    logging.disable(disabled)


#: What every task imports: loaded in each worker process before the first task (part of
#: the set-up time, not of the tasks'), so that a short solve does not wait 0.5-1 s for
#: scipy and the solvers to import in a fresh process.  The second methods' scipy
#: modules (solve_bvp, DOP853, brentq, PPoly) are not among them: they import where those
#: methods run, and a sweep of fast solves never loads them.
WARM_MODULES = ("granflow_cli.sweep.tasks", "granflow_cli.bvp", "granflow_cli.bvp.velocity",
                # the phi solvers of the other modes, imported by mode on first use
                "granflow_cli.bvp.regular", "granflow_cli.bvp.fixed", "granflow_cli.bvp.paper",
                "granflow_cli.model.ratio", "granflow_cli.model.velocity",
                "granflow_cli.model.full_velocity", "granflow_cli.model.accuracy",
                "granflow_cli.io.writer")


def batch_target(cost_left, slots):
    """Estimated seconds of work to send as one batch when ``cost_left`` [s] is left for
    ``slots`` workers: :data:`BATCH_SECONDS`, or less near the end (0: one item)."""
    return min(BATCH_SECONDS, BATCH_SHARE * max(cost_left, 0.0) / max(slots, 1))


def _import_all(modules):
    import importlib

    for module in modules:
        importlib.import_module(module)


def _warm_kernels():
    from granflow_cli.bvp import warm

    warm.compile_kernels()


def _warm_up(client, kernels=False):
    """Import :data:`WARM_MODULES` in every worker now (batch jobs may have none yet), and
    with ``kernels`` load the fast solver's compiled kernels there too: 0.4-0.5 s of a
    worker's first task otherwise, while the other worker was already solving."""
    try:
        client.run(_import_all, WARM_MODULES)
        if kernels:
            client.run(_warm_kernels)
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


def make_cluster(compute, log_directory=None):
    """The dask cluster object for ``compute`` (no worker job submitted yet).

    ``threads``/``processes``: a LocalCluster on 127.0.0.1 without dashboard.
    ``slurm``/``pbs``: a dask-jobqueue cluster (the dask scheduler, in this process)
    configured from [compute] (:func:`~.batch.job_options`); its jobs are submitted by
    :class:`~.batch.BatchJobs`.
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
        import dask

        options = job_options(compute, default_workers(), log_directory)
        with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
            # the dashboard on a free port: two sweeps on one login node do not collide
            return cluster_class(compute.scheduler)(
                scheduler_options={"dashboard_address": ":0"}, **options)
    raise ValueError(f"no cluster for scheduler {compute.scheduler!r}")


def check_scheduler(compute):
    """What can be checked of the scheduler before a run: a batch scheduler's submit
    command, network interface and (SLURM) job script (:func:`~.batch.check_submission`;
    the distributed address is checked when the client connects)."""
    if compute.scheduler in ("slurm", "pbs"):
        check_submission(compute, default_workers())


def runs_in_process(compute, n_tasks=None):
    """Whether the tasks run in this process, one by one, rather than on ``compute.scheduler``.

    ``synchronous`` asked for, or the default scheduler (not given) and at most one task
    (``n_tasks``: point chunks plus groups of numerical phi solves): a cluster's start-up
    (seconds) would cost more than it can save.
    """
    return compute.scheduler == "synchronous" or (
        not compute.scheduler_given and n_tasks is not None and n_tasks <= 1)


#: Estimated seconds of solving that hold the GIL
#: (:meth:`~granflow_cli.sweep.plan.Plan.gil_seconds`: all of solve_bvp's and DOP853's,
#: ``[phi_bvp] solver = "scipy"``, and the share of the fast solver's in Python,
#: :data:`~granflow_cli.sweep.kinds.phi_bvp.FAST_GIL_SHARE`) above which a sweep without a
#: chosen scheduler runs on processes: their start-up (1.5-4.5 s on the project's 2-core
#: machine, docs/report.md's ``setup_s`` column) is then paid back, as on the maps of the
#: benchmark rows ``map 30x20 full, scipy`` and ``map 60x60 full`` (~12 s of fast solves:
#: 10.1-10.5 s end to end on processes, 11.1-13.6 s on threads, 12.8-13.2 s in one
#: process, two rounds by hand).  Below it, a sweep of solves that hold the GIL all the
#: time runs in this process: two threads sharing it took longer than one after the other.
PROCESSES_ABOVE_SECONDS = 2.0


#: Estimated seconds of compiled numerical solves (the fast solver's, which release the
#: GIL) below which a sweep of them alone runs in this process: the threads' cluster
#: takes ~0.35 s to start and their Python shares the GIL (a 30 x 20 map, ~1.8 s by the
#: cost model: 1.77 s of solving in this process, 1.56 + 0.34 s on two threads).
SYNCHRONOUS_BELOW_SECONDS = 3.0


def scheduler_for(compute, plan):
    """The scheduler the tasks of ``plan`` run on, and why, in words ("" when ``compute``
    chose it or it is the default for numpy-bound work, threads: numpy releases the GIL).

    ``synchronous`` where :func:`runs_in_process`.  Without a chosen scheduler, solves
    whose time holds the GIL (:meth:`~granflow_cli.sweep.plan.Plan.gil_seconds`) for more
    than :data:`PROCESSES_ABOVE_SECONDS` run on processes; solves that hold it all the time
    (solve_bvp's) run in this process when they are all the sweep has and are worth less,
    and so do the fast solver's below :data:`SYNCHRONOUS_BELOW_SECONDS`.
    """
    if runs_in_process(compute, plan.n_tasks()):
        return "synchronous", ""
    if compute.scheduler_given or compute.scheduler != "threads":
        return compute.scheduler, ""
    gil = plan.gil_seconds()
    if gil > PROCESSES_ABOVE_SECONDS:
        return "processes", (f"no scheduler chosen, and ~{gil:.0f} s of the numerical "
                             f"solves' time holds the GIL, which threads share")
    if gil and all(plan.gil_share(k) == 1.0 for k in plan.task_kinds()):
        return "synchronous", (f"no scheduler chosen, and the numerical solves (~{gil:.1f} s) "
                               f"hold the GIL: threads would share it, processes take longer "
                               f"to start")
    kinds = plan.task_kinds()
    seconds = plan.seconds()
    if kinds and all(k.small for k in kinds) and seconds < SYNCHRONOUS_BELOW_SECONDS:
        return "synchronous", (f"no scheduler chosen, and the numerical solves (~{seconds:.1f} "
                               f"s) are too few to pay back the threads' start-up")
    return compute.scheduler, ""


def _dask_executor(compute, log_directory=None):
    """A :class:`DaskExecutor` on ``compute.scheduler``: a client of an existing scheduler,
    or of a cluster started here (local, or batch jobs submitted here one by one)."""
    from distributed import Client

    if compute.scheduler == "distributed":
        from .config import ConfigError

        try:
            client = Client(compute.address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise ConfigError("compute.address", compute.address,
                              f"no dask scheduler answered ({type(error).__name__}); "
                              "check the address and that the scheduler is running") from None
        return DaskExecutor(client)
    batch = compute.scheduler in ("slurm", "pbs")
    if batch:
        check_submission(compute, default_workers())
    cluster = make_cluster(compute, log_directory)
    jobs = None
    try:
        if batch:
            jobs = BatchJobs(cluster, compute.scheduler,
                             job_options(compute, default_workers(), log_directory),
                             compute.jobs)
            jobs.submit_all(compute)  # a refusal: one line, before anything is computed
        else:
            _record_workers(cluster)
        client = Client(cluster)
    except BaseException:
        if jobs is not None:
            jobs.close()
        cluster.close()
        raise
    return DaskExecutor(client, cluster, jobs=jobs)


@contextmanager
def executor_for(compute, n_tasks=None, log_directory=None, kernels=False):
    """The executor of ``compute.scheduler`` (see :func:`runs_in_process`), closed (cluster
    and batch jobs included) on exit.  ``log_directory``: where batch jobs write their
    logs, unless [compute] log_directory says.  ``kernels``: the tasks call the fast
    solver's kernels, loaded in every worker process before the first task."""
    if runs_in_process(compute, n_tasks):
        executor = SynchronousExecutor()
    else:
        import dask
        import distributed  # noqa: F401 -- its defaults first: set() restores what it found

        # set while the cluster, its workers and the client are made: they read it then
        with dask.config.set(CLUSTER_CONFIG):
            executor = _dask_executor(compute, compute.log_directory or log_directory)
    try:
        # inside the try: a signal during the warm-up (its broadcast to the workers takes
        # seconds on a loaded machine) closes the cluster as one during the run does,
        # instead of leaving its scheduler to log "broadcast to ... failed" once the
        # workers are killed
        if not isinstance(executor, SynchronousExecutor) and compute.scheduler != "threads":
            _warm_up(executor.client, kernels)
        yield executor
    except BaseException:
        executor.close(interrupted=True)
        raise
    executor.close()


