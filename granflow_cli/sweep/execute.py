"""Run a plan: dask computes the tasks, the main process caches and writes the results.

The flow of :func:`run_sweep`::

    preflight (paths, size)  ->  open the output under a temporary name
    -> write the per-theta closures (computed in the plan)
    -> for every task of this run (numerical phi groups, then point chunks):
         cached?  yes: read the cache entry              no: submit to dask
       as results complete (at most a window of tasks in flight, so memory does not grow
       with the sweep): save the cache entry, write the slab into the output
    -> diagnostics and timings -> rename the output into place -> remove the cache

Schedulers: ``synchronous`` (a plain loop in this process, for debugging), ``threads``
and ``processes`` (a :class:`distributed.LocalCluster` on 127.0.0.1), ``distributed``
(an existing scheduler at ``address``), ``slurm`` and ``pbs`` (dask-jobqueue).  A task
that raises becomes ``task_error`` points with its error text; the sweep goes on.

Lost workers: when a worker process dies (killed, out of memory, a lost node), the
scheduler reruns its tasks on the other workers (and a nanny restarts the worker), so the
sweep completes with the same data.  A task whose workers died ``allowed-failures + 1``
times (:data:`ALLOWED_FAILURES` on the clusters started here; the scheduler's own setting
on an external one) comes back as ``KilledWorker``: its points are flagged ``task_error``
with that text, the cache is kept, and a rerun computes only them.
"""

import ctypes
import ctypes.util
import logging
import math
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np

from granflow_cli import __version__
from granflow_cli.io.cache import ChunkCache, cache_dir_for
from granflow_cli.io.paths import check_output_paths, check_size
from granflow_cli.io.writer import ResultWriter
from granflow_cli.model.status import MESSAGES, Status

from . import tasks
from .config import BVP_VARIABLES
from .plan import (bvp_inputs, bvp_key, first_axis_values, make_plan, point_chunk_inputs,
                   point_chunk_key)

#: ``distributed.scheduler.allowed-failures`` of the clusters started here: a task is
#: given up (KilledWorker -> task_error points) after its worker died this many times + 1.
#: Three is dask's default: a crash of the machine's worker is retried, a task that kills
#: every worker it runs on (memory) is not retried for ever.
ALLOWED_FAILURES = 3

#: The global ``references`` attribute: the paper, and granflow's own documents of what
#: it computes (in the granflow repository).
REFERENCES = ("Revisiting dense granular flow dynamics: Compressibility and nonlocality on "
              "inclined surfaces (the paper; equation numbers are its own). granflow's account "
              "of the model, with its corrections to the paper: docs/model.md; the numerical "
              "volume fraction phi_bvp: docs/bvp.md (both in the granflow repository).")

POINT_RESULT_NAMES = ("C", "C_sensitivity", "n_roots", "ratio_limit", "status")
#: What a numerical-phi task writes per theta: the glossary's numerical-phi results and H.
BVP_RESULT_NAMES = BVP_VARIABLES + ("depth",)


class SweepInterrupted(Exception):
    """SIGINT/SIGTERM during a run: what was finished is in the cache."""

    def __init__(self, done, total, cache_dir, signum=signal.SIGINT):
        self.done, self.total, self.cache_dir = done, total, cache_dir
        #: the signal that stopped the run (the CLI exits with 128 + signum)
        self.signum = int(signum)
        super().__init__(f"interrupted after {done} of {total} tasks; the finished ones are "
                         f"kept in {cache_dir}; rerun the same command to resume")


@dataclass
class SweepStats:
    """What a run did, for the file's attributes, the CLI's summary and the benchmark."""

    n_points: int = 0
    n_tasks: int = 0
    tasks_computed: int = 0
    tasks_from_cache: int = 0
    task_errors: int = 0
    c_solves: int = 0
    bvp_solves: int = 0
    compute_time_points: float = 0.0  #: summed inside the tasks [s]
    compute_time_bvp: float = 0.0
    compute_phase_time: float = 0.0   #: wall time of the loop over the tasks [s]
    wait_time: float = 0.0            #: main process: waiting for the next result [s]
    write_time: float = 0.0           #: main process: cache + output writes [s]
    lost_tasks: int = 0               #: tasks given up because their workers died
    wall_time: float = 0.0
    setup_time: float = 0.0           #: cluster start-up [s]
    slots: int = 1                    #: threads across all workers
    scheduler: str = ""
    paths: tuple = ()
    cache_dir: str = ""
    cache_kept: bool = False
    errors: list = field(default_factory=list)


# ---------------------------------------------------------------------------------------
# Interruption: acted on between writes, never lost inside one
# ---------------------------------------------------------------------------------------
class Interrupts:
    """SIGINT (and whatever other ``signums``) during a run, turned into KeyboardInterrupt.

    Why not Python's default handler: a KeyboardInterrupt raised while the main thread is
    inside netCDF4 (a slab written, a cache entry saved) can be lost there -- netCDF4
    1.7.5 swallows it silently, and the run went on to complete with exit status 0 (2 of
    15 SIGINTs in the setting of tests/cli/test_interrupt.py, where most of the main
    thread's time is writing).  So the handler records the signal; it raises at once when
    the main thread is outside a write (waiting for results: the usual, prompt case), and
    otherwise when that write ends (:meth:`deferred`); :meth:`check` raises for a recorded
    signal whatever swallowed the exception.  Installed only from the main thread (the only
    one Python delivers signals to); elsewhere the process's handlers are left alone.
    """

    def __init__(self, signums=(signal.SIGINT,)):
        self.signums = tuple(signums)
        self.pending = None   #: the signal received and not yet acted on
        self.depth = 0        #: nesting of :meth:`deferred`
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in self.signums:
                self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous = {}
        return False

    def _handler(self, signum, frame):
        self.pending = signum
        if not self.depth:
            raise KeyboardInterrupt

    @contextmanager
    def deferred(self):
        """A block (a write) that a signal does not cut: it raises when the block ends."""
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if not self.depth:
                self.check()

    def check(self):
        """Raise KeyboardInterrupt if a signal was received."""
        if self.pending is not None and not self.depth:
            raise KeyboardInterrupt


class _Deferring:
    """``target`` (the writer, the cache) with each method call in :meth:`Interrupts.deferred`."""

    def __init__(self, target, interrupts):
        self._target, self._interrupts = target, interrupts

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if not callable(attr):
            return attr

        def call(*args, **kwargs):
            with self._interrupts.deferred():
                return attr(*args, **kwargs)

        return call


# ---------------------------------------------------------------------------------------
# Executors: iterate over results as they complete, with a bounded number in flight
# ---------------------------------------------------------------------------------------
class SynchronousExecutor:
    """Runs each task in this process, in order: for debugging and tracebacks."""

    slots = 1

    def results(self, items):
        """Yield ``(tag, result, error_text)`` for ``items`` of ``(tag, function, arg)``."""
        for tag, function, arg in items:
            try:
                yield tag, function(arg), None
            except Exception as error:
                yield tag, None, tasks._error_text(error)

    def close(self):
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

    def results(self, items):
        from distributed import as_completed

        items = iter(items)
        pending = {}
        completed = as_completed()

        def submit_next():
            try:
                tag, function, arg = next(items)
            except StopIteration:
                return False
            future = self.client.submit(function, arg, pure=False, key=f"{tag[0]}-{tag[1]}-"
                                        f"{os.getpid()}-{time.monotonic_ns()}")
            pending[future.key] = tag
            completed.add(future)
            return True

        for _ in range(self.window):
            if not submit_next():
                break
        for future in completed:
            tag = pending.pop(future.key)
            try:
                # A task that raised re-raises here; one whose workers all died raises
                # KilledWorker; a cancelled one CancelledError: each flags its points.
                result = future.result()
            except Exception as error:
                yield tag, None, " ".join(f"{type(error).__name__}: {error}".split())
            else:
                yield tag, result, None
            future.release()
            del future
            result = None
            submit_next()

    def close(self):
        try:
            self.client.close(timeout=5)
        finally:
            if self.cluster is not None:
                self.cluster.close(timeout=5)


def _glibc_malloc_trim():
    """glibc's ``malloc_trim`` (a ctypes function), or None where there is none.

    Why: with the ``threads`` scheduler the tasks run in this process, in dask's worker
    threads, and every result (megabytes of profiles) is allocated in one thread's malloc
    arena and freed in another's after it is written.  glibc returns the freed memory of
    those arenas to the system only at their top, and raises its mmap threshold after
    each large free, so the resident size of a long run crept up with the number of
    chunks (fragmentation, measured: 1.37x less peak growth from 1e4 to 1e5 points with
    ``MALLOC_TRIM_THRESHOLD_``/``MALLOC_MMAP_THRESHOLD_`` set).  ``malloc_trim(0)`` gives
    back the free pages of every arena, including those inside a heap (glibc >= 2.8).
    Not glibc (macOS, musl): None, and nothing is done.
    """
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):
        return None
    trim.argtypes = [ctypes.c_size_t]
    trim.restype = ctypes.c_int
    return trim


_MALLOC_TRIM = _glibc_malloc_trim()


def release_freed_memory():
    """Give the heap's free pages back to the system (glibc); after each written chunk."""
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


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


def runs_in_process(compute, n_tasks=None):
    """Whether the tasks run in this process, one by one, rather than on ``compute.scheduler``.

    ``synchronous`` asked for, or the default scheduler (not given) and at most one task
    (``n_tasks``: point chunks plus groups of numerical phi solves): a cluster's start-up
    (seconds) would cost more than it can save.
    """
    return compute.scheduler == "synchronous" or (
        not compute.scheduler_given and n_tasks is not None and n_tasks <= 1)


@contextmanager
def executor_for(compute, n_tasks=None):
    """The executor of ``compute.scheduler`` (see :func:`runs_in_process`), closed (cluster
    included) on exit."""
    if runs_in_process(compute, n_tasks):
        executor = SynchronousExecutor()
    else:
        from distributed import Client

        if compute.scheduler == "distributed":
            from .config import ConfigError

            try:
                client = Client(compute.address, timeout="20s")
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
            try:
                client = Client(cluster)
            except BaseException:
                cluster.close()
                raise
            executor = DaskExecutor(client, cluster)
    try:
        yield executor
    finally:
        executor.close()


# ---------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------
def output_targets(config):
    """``[(format, path), ...]`` of the files a run writes."""
    return [(fmt, path) for fmt, path in zip(config.output.formats, config.output.paths())]


def preflight(config, plan, *, overwrite=False, yes=False, path_key="output.path",
              create_folder=False):
    """Every check on the output that can fail, before any solve (raises OutputError)."""
    check_size(plan.output_bytes, yes=yes)
    check_output_paths(config.output.paths(), key=path_key, overwrite=overwrite,
                       create_folder=create_folder)


def global_attrs(config, plan, command_line):
    """Attributes known at the start: CF conventions, provenance, the config text."""
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    attrs = {
        "Conventions": "CF-1.10",
        "title": config.title or f"granflow sweep {os.path.basename(config.source)}",
        "history": f"{stamp}: {command_line or 'granflow sweep ' + config.source}",
        "source": f"granflow {__version__}",
        "references": REFERENCES,
        "config": config.text,
        "sweep_hash": plan.sweep_hash,
    }
    attrs.update(plan.schema.attrs)
    if plan.shard is not None:
        attrs["shard"] = f"{plan.shard[0]}/{plan.shard[1]}"
    return attrs


def run_sweep(config, *, shard=None, overwrite=False, resume=True, keep_cache=False, yes=False,
              progress=False, command_line="", path_key="output.path", create_folder=False,
              plan=None, interrupt_signals=(signal.SIGINT,)):
    """Compute the sweep of ``config`` and write its files; returns :class:`SweepStats`.

    Parameters
    ----------
    config : Config
    shard : (K, N) or None -- compute only the K-th of N parts (the rest is not_computed)
    overwrite : bool -- replace existing outputs (atomically, at the end)
    resume : bool -- reuse finished tasks from the cache (False: clear the cache first)
    keep_cache : bool -- keep the cache after a clean run
    yes : bool -- accept an output above the size limit
    progress : bool -- show a progress bar on stderr
    command_line : str -- for the ``history`` attribute
    interrupt_signals : signals that interrupt the run like Ctrl-C (see :class:`Interrupts`;
        the CLI adds SIGTERM)

    Raises
    ------
    UserError -- a refused output (before any solve); SweepInterrupted -- on SIGINT.
    """
    started = time.perf_counter()
    plan = plan or make_plan(config, shard=shard)
    preflight(config, plan, overwrite=overwrite, yes=yes, path_key=path_key,
              create_folder=create_folder)
    stats = SweepStats(n_points=plan.n_points, scheduler=config.compute.scheduler)
    cache = ChunkCache(cache_dir_for(config.output.path))
    stats.cache_dir = str(cache.directory)
    if not resume:
        cache.clear()

    interrupts = Interrupts(interrupt_signals)
    raw_writer = None
    with interrupts:
        try:
            with interrupts.deferred():
                raw_writer = ResultWriter(output_targets(config),
                                          _schema_with_attrs(plan, command_line),
                                          point_dims=plan.point_dims)
            writer = _Deferring(raw_writer, interrupts)
            cache = _Deferring(cache, interrupts)
            _write_fixed(writer, plan)
            # The tasks compress whole storage chunks of the point variables themselves
            # (the writer would otherwise spend most of a large sweep compressing).
            with interrupts.deferred():
                direct = raw_writer.direct_chunk_specs(_point_variables(plan))
            stats.n_tasks = len(plan.own_chunks) + sum(len(g) for g in plan.own_bvp_groups)
            bar = _progress(progress, stats.n_tasks)
            work = _work_items(plan, cache, writer, stats, bar, direct)
            setup = time.perf_counter()
            try:
                n_task_units = len(plan.own_chunks) + len(plan.own_bvp_groups)
                with executor_for(config.compute, n_task_units) as executor:
                    stats.setup_time = time.perf_counter() - setup
                    stats.slots = executor.slots
                    if isinstance(executor, SynchronousExecutor):
                        stats.scheduler = "synchronous"
                    phase = time.perf_counter()
                    waited = phase
                    for tag, result, error in executor.results(work):
                        stats.wait_time += time.perf_counter() - waited
                        _handle(tag, result, error, plan, cache, writer, stats)
                        result = None  # the loop holds no result while it waits for the next
                        bar.update(len(tag[2]) if tag[0] == "bvp" else 1)
                        interrupts.check()
                        waited = time.perf_counter()
                    stats.compute_phase_time = time.perf_counter() - phase
            finally:
                bar.close()
            _write_errors(writer, stats)
            stats.wall_time = time.perf_counter() - started
            writer.set_attrs(_run_attrs(stats))
            interrupts.check()
            with interrupts.deferred():
                stats.paths = raw_writer.publish()
                # The files are in place: the run is complete, a signal from here on is
                # too late to interrupt it.
                interrupts.pending = None
        except KeyboardInterrupt:
            if raw_writer is not None:
                raw_writer.abort()
            raise SweepInterrupted(stats.tasks_computed + stats.tasks_from_cache,
                                   stats.n_tasks, cache.directory,
                                   interrupts.pending or signal.SIGINT) from None
        except BaseException:
            if raw_writer is not None:
                raw_writer.abort()
            raise
    if keep_cache or stats.task_errors:
        stats.cache_kept = cache.directory.is_dir()
    else:
        cache.clear()
    return stats


def _schema_with_attrs(plan, command_line):
    from dataclasses import replace

    return replace(plan.schema, attrs=global_attrs(plan.config, plan, command_line))


def _progress(enabled, total):
    """A tqdm bar on stderr when asked and stderr is a terminal; a no-op otherwise."""
    from tqdm import tqdm

    disable = not (enabled and sys.stderr.isatty())
    return tqdm(total=total, disable=disable, file=sys.stderr, unit="task",
                desc="granflow", leave=False, dynamic_ncols=True)


def _write_fixed(writer, plan):
    """Everything known before any task: closures, the status of unsolved points."""
    config = plan.config
    for name, value in first_axis_values(plan).items():
        writer.write(name, value)
    n_first = len(plan.first.values)
    if any(config.wants(name) for name in BVP_RESULT_NAMES):
        # Inclinations that get no numerical solve carry the closure regime as their flag;
        # those of other shards are not_computed.
        regime = np.array(plan.first.status)
        regime[regime == Status.ETA_UNDEFINED] = Status.VALID
        bvp_status = np.where(regime == Status.VALID, Status.NOT_COMPUTED, regime).astype(np.int8)
        owned = {i for group in plan.own_bvp_groups for i in group}
        defaults = {name: np.full(n_first, value) for name, value in tasks.BVP_SCALARS.items()}
        defaults["bvp_n_nodes"] = np.zeros(n_first, dtype=np.int32)
        defaults["bvp_status"] = bvp_status
        defaults["bvp_message"] = np.array([MESSAGES[Status(s)] if i not in owned else ""
                                            for i, s in enumerate(bvp_status)], dtype=object)
        for name, value in defaults.items():
            if config.wants(name):
                writer.write(name, value)
    if config.wants("depth") and config.phi_bvp is None:
        _write_depth_from_material(writer, plan)
    # Point chunks of other shards: not computed.  Written chunk by chunk (bounded memory).
    owned_chunks = set(plan.own_chunks)
    for index, (start, stop) in enumerate(plan.chunks):
        if index in owned_chunks:
            continue
        n = stop - start
        writer.write_points("status", start, stop, np.full(n, Status.NOT_COMPUTED, np.int8))
        if config.wants("n_roots"):
            writer.write_points("n_roots", start, stop, np.zeros(n, np.int8))


def _write_depth_from_material(writer, plan):
    """H from the dimensional data and material.alpha (no numerical phi asked for)."""
    from granflow_cli.bvp import implied_depth

    m = plan.config.material
    valid = plan.first.status != Status.NO_COMPRESSIBLE_SOLUTION
    depth = np.where(valid, implied_depth(m.alpha, m.alpha_pa, m.rho_s, m.g, plan.first.values),
                     np.nan)
    writer.write("depth", depth)


def _point_variables(plan):
    """The per-point variables whose chunks the tasks compress: the profiles (n_y values
    per point, nearly all of the bytes); the per-point scalars stay with the writer."""
    return [n for n in ("u", "u_normalized") if plan.config.wants(n)]


def _direct_for(direct, start, stop, n_points):
    """The chunk specs of ``direct`` whose chunks the range ``[start, stop)`` covers whole."""
    out = {}
    for name, spec in direct.items():
        per_chunk = math.prod(spec["chunk"][:len(spec["point_shape"])])
        if start % per_chunk == 0 and (stop % per_chunk == 0 or stop == n_points):
            out[name] = spec
    return out


def _work_items(plan, cache, writer, stats, bar, direct=None):
    """Yield the tasks still to compute; write the cached ones on the way (lazily)."""
    for group in plan.own_bvp_groups:
        todo = []
        for theta_index in group:
            inputs = bvp_inputs(plan, theta_index)
            key = bvp_key(inputs)
            entry = cache.load("bvp", key)
            one = None if entry is None else _bvp_from_entry(entry, theta_index)
            if one is not None:
                _write_bvp(writer, plan, one)
                stats.tasks_from_cache += 1
                bar.update(1)
            else:
                todo.append((inputs, key))
        if todo:
            yield (("bvp", todo[0][0]["theta_index"], todo), tasks.solve_bvp_group,
                   [inputs for inputs, _ in todo])
    for index in plan.own_chunks:
        inputs = point_chunk_inputs(plan, index)
        key = point_chunk_key(inputs)
        entry = cache.load("points", key)
        if entry is not None:
            _write_point_chunk(writer, plan, inputs["start"], inputs["stop"], entry[0])
            stats.tasks_from_cache += 1
            bar.update(1)
            continue
        if direct:
            inputs["direct_chunks"] = _direct_for(direct, inputs["start"], inputs["stop"],
                                                  plan.n_points)
        yield ("points", index, (inputs, key)), tasks.solve_point_chunk, inputs


def _handle(tag, result, error, plan, cache, writer, stats):
    """Cache and write one finished task (or flag it if it raised)."""
    t0 = time.perf_counter()
    # The previous task's arrays are free by now (the loop and the executor dropped them
    # before asking for this one): give their pages back before this one is written.
    release_freed_memory()
    kind = tag[0]
    if kind == "points":
        inputs, key = tag[2]
        if error is not None:
            result = tasks.failed_point_chunk(inputs, error)
            stats.task_errors += 1
            stats.lost_tasks += error.startswith("KilledWorker")
            stats.errors.append((inputs["start"], inputs["stop"] - 1, np.nan, error))
        else:
            # u_normalized is not cached: it is u / u(1), recomputed from u on a resume.
            arrays = {k: v for k, v in result.items()
                      if isinstance(v, np.ndarray) and k != "u_normalized"}
            cache.save("points", key, arrays)
            stats.compute_time_points += result["compute_time"]
            stats.c_solves += int(np.count_nonzero(inputs["status"] == Status.VALID))
        _write_point_chunk(writer, plan, inputs["start"], inputs["stop"], result)
    else:
        todo = tag[2]
        if error is not None:
            results = tasks.failed_bvp_group([inputs for inputs, _ in todo], error)
            stats.lost_tasks += error.startswith("KilledWorker")
        else:
            results = result
        for (inputs, key), one in zip(todo, results):
            if "error" in one:
                stats.task_errors += 1
                stats.errors.append((-1, -1, inputs["theta"], one["error"]))
            else:
                _save_bvp(cache, key, one)
                stats.compute_time_bvp += one["bvp_wall_time"]
                stats.bvp_solves += 1
            _write_bvp(writer, plan, one)
    stats.tasks_computed += len(tag[2]) if kind == "bvp" else 1
    stats.write_time += time.perf_counter() - t0


def _write_point_chunk(writer, plan, start, stop, result):
    config = plan.config
    encoded = result.get("chunks", {})  # compressed by the task: written as they are
    for name in POINT_RESULT_NAMES:
        if name in encoded:
            writer.write_chunks(name, encoded[name])
        elif config.wants(name):
            writer.write_points(name, start, stop, result[name])
    if "u" in encoded:
        writer.write_chunks("u", encoded["u"])
    elif config.wants("u"):
        writer.write_points("u", start, stop, result["u"])
    if "u_normalized" in encoded:
        writer.write_chunks("u_normalized", encoded["u_normalized"])
    elif config.wants("u_normalized"):
        if "u_normalized" in result:  # computed by the task
            normalized = result["u_normalized"]
        else:  # a cache entry holds u only
            normalized = tasks.normalized_profiles(result["u"])
        writer.write_points("u_normalized", start, stop, normalized)


def _save_bvp(cache, key, one):
    arrays = {"phi_bvp": one["phi_bvp"]}
    for name in tasks.BVP_SCALARS:
        arrays[name] = np.asarray(one[name])
    arrays["bvp_status"] = np.asarray(one["bvp_status"], dtype=np.int8)
    cache.save("bvp", key, arrays, texts={"bvp_message": one["bvp_message"]})


def _bvp_from_entry(entry, theta_index):
    """The result dict of a cached solve; None for an entry that lacks a result (written by
    a version with fewer of them): the solve is redone."""
    arrays, texts = entry
    out = {"theta_index": theta_index, "bvp_message": texts.get("bvp_message", "")}
    for name, value in arrays.items():
        out[name] = value if value.ndim else value.item()
    if any(name not in out for name in BVP_RESULT_NAMES):
        return None
    return out


def _write_bvp(writer, plan, one):
    config = plan.config
    i = one["theta_index"]
    for name in BVP_RESULT_NAMES:
        if not config.wants(name) or (name == "depth" and config.phi_bvp is None):
            continue
        if name == "phi_bvp":
            writer.write(name, one[name], index=(i, slice(None)))
        else:
            writer.write(name, np.asarray([one[name]], dtype=object if name == "bvp_message"
                                          else None), index=slice(i, i + 1))


def _write_errors(writer, stats):
    """The table of failed tasks, if any: their point range or inclination, and the text."""
    if not stats.errors:
        return
    first, last, theta, message = zip(*stats.errors)
    writer.add_table("task_error", {
        "task_error_first_point": ("i8", np.asarray(first, dtype=np.int64)),
        "task_error_last_point": ("i8", np.asarray(last, dtype=np.int64)),
        "task_error_theta": ("f8", np.asarray(theta, dtype=np.float64)),
        "task_error_message": ("str", np.asarray(message, dtype=object)),
    })


def _run_attrs(stats):
    """Attributes of this run (timings, scheduler): ``run_*``, they differ between runs.

    Global attributes have no attributes of their own, so ``run_time_units`` gives the
    units of every timing (the ``run_*`` names with ``_time``): seconds.
    """
    return {
        "run_time_units": "s",
        "run_scheduler": stats.scheduler,
        "run_slots": stats.slots,
        "run_wall_time": round(stats.wall_time, 3),
        "run_setup_time": round(stats.setup_time, 3),
        "run_compute_time_points": round(stats.compute_time_points, 3),
        "run_compute_time_bvp": round(stats.compute_time_bvp, 3),
        "run_compute_phase_time": round(stats.compute_phase_time, 3),
        "run_wait_time": round(stats.wait_time, 3),
        "run_write_time": round(stats.write_time, 3),
        "run_tasks": stats.n_tasks,
        "run_tasks_computed": stats.tasks_computed,
        "run_tasks_from_cache": stats.tasks_from_cache,
        "run_task_errors": stats.task_errors,
        "run_lost_tasks": stats.lost_tasks,
    }


def dask_overhead(busy, phase_time, slots):
    """Share of the workers' time in the compute phase not spent inside the tasks.

    ``1 - (busy / slots) / phase_time``: ``busy`` the seconds summed inside the tasks,
    ``slots`` the worker threads, ``phase_time`` the wall time of the loop over the tasks
    (from the first submission to the last result; the cluster's start-up and the final
    rename are outside).  What it includes: scheduling, serialisation and transfer of the
    results, and workers idle because the bounded window is full while the single writer
    catches up.  The writer's own time is reported separately (``run_write_time``).
    """
    if phase_time <= 0 or slots < 1:
        return math.nan
    return 1.0 - (busy / slots) / phase_time


def overhead_of(stats):
    """:func:`dask_overhead` of a run's :class:`SweepStats`."""
    return dask_overhead(stats.compute_time_points + stats.compute_time_bvp,
                         stats.compute_phase_time, stats.slots)
