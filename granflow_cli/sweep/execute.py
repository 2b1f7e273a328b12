"""Run a plan: dask computes the tasks, the main process caches and writes the results.

The flow of :func:`run_sweep`, the same for every solve kind of the registry
(:mod:`granflow_cli.sweep.kinds`)::

    preflight (paths, size)  ->  open the output under a temporary name
    -> write what no task computes (the closures, the flags of unsolved entries)
    -> stage by stage (a kind after the kinds whose results its inputs need):
         for every task of this run, the most expensive first:
           cached?  yes: read the cache entries             no: submit to dask
         as results complete (at most a window of tasks in flight, so memory does not
         grow with the sweep): save the cache entries, write the ranges into the output
    -> diagnostics and timings -> rename the output into place -> remove the cache

A task runs one kind's range and the kinds that run inside it (the full velocity on a
numerical phi runs in the phi solve's task, on its dense solution); each kind's result is
cached on its own, so a resume that finds the phi but not its velocity solves only the
velocity.  A task that raises becomes ``task_error`` entries with its error text; the
sweep goes on.  Schedulers and lost workers: :mod:`granflow_cli.sweep.executors`.
"""

import os
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from granflow_cli.io.cache import ChunkCache, cache_dir_for
from granflow_cli.io.paths import check_output_paths, check_size
from granflow_cli.io.writer import ResultWriter
from granflow_cli.model.status import Status

from . import tasks
from .batch import WorkersLost
from .executors import check_scheduler, executor_for, runs_in_process, scheduler_for
from .interrupts import Deferring, Interrupts, SweepInterrupted
from .kinds import BY_KEY
from .kinds.phi_bvp import uses_scipy
from .memory import release_freed_memory
from .results import (SmallKindsBuffer, entry_result, save_entry, share, write_errors,
                      write_initial, write_result)
from .plan import make_plan, unit_key
from .provenance import global_attrs, run_attrs
from .stats import SweepStats


@dataclass(frozen=True)
class Task:
    """One task: a range of a host kind and the kinds that run inside it."""

    kind: str            #: the host kind's key
    index: int           #: position in the plan's ranges of that kind
    start: int
    stop: int
    #: ((kind key, inputs, cache key, start, stop), ...) still to compute: the host's range,
    #: then the ranges of the kinds inside (several of one kind over an axis of its own)
    members: tuple
    cost: float = 0.0


def output_targets(config):
    """``[(format, path), ...]`` of the files a run writes."""
    return [(fmt, path) for fmt, path in zip(config.output.formats, config.output.paths())]


def preflight(config, plan, *, overwrite=False, yes=False, path_key="output.path",
              create_folder=False, overwrite_hint="pass --overwrite", dry_run=False):
    """Every check that can fail before any solve: the output's size and paths, and the
    scheduler's submit command (raises a UserError).

    The one check of ``granflow sweep``, ``granflow plan`` (``dry_run``: nothing is
    created) and :func:`granflow_cli.run`."""
    check_size(plan.output_bytes, yes=yes)
    check_output_paths(config.output.paths(), key=path_key, overwrite=overwrite,
                       create_folder=create_folder, overwrite_hint=overwrite_hint,
                       dry_run=dry_run)
    if not runs_in_process(config.compute, plan.n_tasks()):
        check_scheduler(config.compute)


def run_sweep(config, *, shard=None, overwrite=False, resume=True, keep_cache=False, yes=False,
              progress=False, command_line="", path_key="output.path", create_folder=False,
              plan=None, interrupt_signals=(signal.SIGINT,), overwrite_hint="pass --overwrite"):
    """Compute the sweep of ``config`` and write its files; returns :class:`SweepStats`.

    Parameters
    ----------
    config : Config
    shard : (K, N) or None -- compute only the K-th of N parts (the rest is not_computed)
    overwrite : bool -- replace existing outputs (atomically, at the end)
    resume : bool -- reuse finished tasks from the cache (False: clear the cache first)
    keep_cache : bool -- keep the cache after a clean run (as ``[output] cache = "keep"``,
        within ``cache_limit``)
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
              create_folder=create_folder, overwrite_hint=overwrite_hint)
    prepare_kernels(plan)
    compute = replace(config.compute, scheduler=scheduler_for(config.compute, plan)[0])
    stats = SweepStats(n_points=plan.n_points, scheduler=compute.scheduler)
    cache = ChunkCache(cache_dir_for(config.output.path))
    stats.cache_dir = str(cache.directory)
    if not resume:
        cache.clear()

    interrupts = Interrupts(interrupt_signals)
    raw_writer = None
    with interrupts:
        try:
            with interrupts.deferred():
                schema = replace(plan.schema, attrs=global_attrs(config, plan, command_line))
                raw_writer = ResultWriter(output_targets(config), schema,
                                          point_dims=plan.point_dims)
            writer = Deferring(raw_writer, interrupts)
            cache = Deferring(cache, interrupts)
            # the small kinds' values are gathered here and written once at the end:
            # hundreds of tiny writes, alternating netCDF4 (text) and h5py, took 139 s of a
            # 148 s run of 600 (theta, l*) solves
            writer = SmallKindsBuffer(writer, plan)
            write_initial(writer, plan)
            # The tasks compress whole storage chunks of the profiles themselves (the
            # writer would otherwise spend most of a large sweep compressing).
            with interrupts.deferred():
                direct = raw_writer.direct_chunk_specs(_streamed_profiles(plan))
            stats.n_tasks = plan.n_tasks()
            bar = _progress(progress, stats.n_tasks)
            setup = time.perf_counter()
            upstream = {}
            try:
                with executor_for(compute, stats.n_tasks,
                                  log_directory=logs_dir_for(config.output.path),
                                  kernels=uses_kernels(plan)) as executor:
                    stats.setup_time = time.perf_counter() - setup
                    stats.slots = executor.slots
                    phase = time.perf_counter()
                    for stage in stages(plan):
                        order = _by_cost(plan, stage)
                        work = _work_items(plan, order, cache, writer, stats, bar, direct,
                                           upstream)
                        waited = time.perf_counter()
                        total = sum(cost for cost, _, _ in order)
                        for task, result, error in executor.results(work, total_cost=total):
                            stats.wait_time += time.perf_counter() - waited
                            _handle(task, result, error, plan, cache, writer, stats, upstream)
                            result = None  # the loop holds no result while it waits
                            bar.update(1)
                            interrupts.check()
                            waited = time.perf_counter()
                    stats.compute_phase_time = time.perf_counter() - phase
                    _worker_counts(executor, stats)
            finally:
                bar.close()
            writer.flush()
            write_errors(writer, stats)
            stats.wall_time = time.perf_counter() - started
            writer.set_attrs(run_attrs(stats))
            interrupts.check()
            with interrupts.deferred():
                stats.paths = raw_writer.publish()
                # The files are in place: the run is complete, a signal from here on is
                # too late to interrupt it.
                interrupts.pending = None
        except WorkersLost as lost:
            if raw_writer is not None:
                raw_writer.abort()
            lost.progress = (stats.tasks_computed + stats.tasks_from_cache, stats.n_tasks,
                             cache.directory)
            raise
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
    if stats.task_errors:
        stats.cache_kept = cache.directory.is_dir()
    elif keep_cache or config.output.cache == "keep":
        cache.prune(config.output.cache_limit)
        stats.cache_kept = cache.directory.is_dir()
    else:
        cache.clear()
    return stats


def logs_dir_for(output_path):
    """Where batch jobs write their logs by default: ``<output>.logs``, beside the output
    (as its cache, ``<output>.cache``), not the working directory."""
    return str(output_path) + ".logs"


def _worker_counts(executor, stats):
    """What the executor saw of its workers: lost ones, tasks re-run, jobs replaced."""
    stats.lost_workers = getattr(executor, "lost_workers", 0)
    stats.rerun_tasks = getattr(executor, "rerun_tasks", 0)
    jobs = getattr(executor, "jobs", None)
    stats.lost_jobs = len(jobs.lost) if jobs is not None else 0
    stats.replaced_jobs = jobs.replaced if jobs is not None else 0
    stats.worker_events = list(getattr(executor, "events", ()))


def stages(plan):
    """The host kinds in groups: each group after the groups whose results it needs."""
    host_of = {k.key: (k.inside or k.key) for k in plan.kinds}
    level = {}
    for kind in plan.task_kinds():
        needed = [host_of[n] for n in kind.needs_of(plan.config) if n in host_of]
        level[kind.key] = 1 + max((level[n] for n in needed), default=-1)
    groups = {}
    for kind in plan.task_kinds():
        groups.setdefault(level[kind.key], []).append(kind)
    return [groups[d] for d in sorted(groups)]


def _members(plan, host):
    """The host kind and the enabled kinds that run inside its tasks."""
    return [host] + [k for k in plan.kinds if k.inside == host.key]


def _progress(enabled, total):
    """A tqdm bar on stderr when asked and stderr is a terminal; a no-op otherwise."""
    from tqdm import tqdm

    disable = not (enabled and sys.stderr.isatty())
    return tqdm(total=total, disable=disable, file=sys.stderr, unit="task",
                desc="granflow", leave=False, dynamic_ncols=True)


def _streamed_profiles(plan):
    """Profiles of range kinds whose storage chunks the tasks compress themselves (n_y
    values per entry: nearly all of the bytes); everything else stays with the writer."""
    return [name for kind in plan.kinds if not kind.small
            for name in kind.wanted(plan.config) if kind.trailing.get(name)]


def _direct_for(direct, start, stop, names, n_total):
    """The chunk specs of ``direct`` among ``names`` whose chunks ``[start, stop)`` covers
    whole."""
    import math

    out = {}
    for name in names:
        spec = direct.get(name)
        if spec is None:
            continue
        per_chunk = math.prod(spec["chunk"][:len(spec["point_shape"])])
        if start % per_chunk == 0 and (stop % per_chunk == 0 or stop == n_total):
            out[name] = spec
    return out


def _by_cost(plan, stage):
    """``[(estimated cost [s], host kind, index of its range), ...]``: the ranges of this
    run of the host kinds of ``stage``, the most expensive first (ties in plan order)."""
    order = []
    for host in stage:
        ranges = plan.ranges[host.key]
        for index in plan.own[host.key]:
            start, stop = ranges[index]
            order.append((host.cost(plan, start, stop), len(order), host, index))
    order.sort(key=lambda item: (-item[0], item[1]))
    return [(cost, host, index) for cost, _, host, index in order]


def _work_items(plan, order, cache, writer, stats, bar, direct, upstream):
    """Yield the tasks of ``order`` (:func:`_by_cost`) still to compute.

    A range whose entries are all in the cache is not read at once: it waits in a backlog,
    and one backlog range is copied into the file each time the executor asks for the next
    task, so the copying of a resume overlaps the workers' computing (read first, a
    resume at half time left both workers idle while half the sweep was copied).  Only a
    range's position waits in the backlog, so memory stays bounded.
    """
    backlog = deque()
    for _, host, index in order:
        members = _unit(plan, host, index, upstream, direct)
        if all(cache.has(kind.key, key) for kind, _, key, _, _ in members):
            backlog.append((host, index))
            continue
        task = _task_or_cached(plan, host, index, members, cache, writer, stats, bar,
                               upstream)
        if task is None:
            continue
        yield task
        # the executor asked for another task: the window still holds queued ones, so
        # the workers compute while one cached range is copied
        if backlog:
            task = _from_backlog(plan, backlog, cache, writer, stats, bar, upstream, direct)
            if task is not None:
                yield task
    while backlog:
        task = _from_backlog(plan, backlog, cache, writer, stats, bar, upstream, direct)
        if task is not None:
            yield task


def _unit(plan, host, index, upstream, direct):
    """``[(kind, inputs, cache key, start, stop), ...]`` of a range of ``host`` and of the
    ranges of the kinds inside it (:meth:`~.variants.Varied.inside_ranges`)."""
    start, stop = plan.ranges[host.key][index]
    members, host_key = [], None
    for kind in _members(plan, host):
        spans = [(start, stop)] if kind is host else _inside_ranges(kind, host, start, stop)
        for begin, end in spans:
            inputs = kind.inputs(plan, begin, end, upstream)
            if kind is not host:
                inputs["host_key"] = host_key
            elif direct and not host.small:
                # the task compresses these chunks itself (part of the key: a cached entry
                # holds them as bytes, in the file's layout)
                inputs["direct_chunks"] = _direct_for(
                    direct, begin, end, host.wanted(plan.config),
                    int(np.prod(plan.spaces[host.key][1])))
            key = unit_key(kind, inputs)
            if kind is host:
                host_key = key
            members.append((kind, inputs, key, begin, end))
    return members


def _inside_ranges(kind, host, start, stop):
    """The ranges of ``kind`` (inside ``host``'s tasks) that a range of the host covers."""
    spans = getattr(kind, "inside_ranges", None)
    return spans(host, start, stop) if spans else [(start, stop)]


def _from_backlog(plan, backlog, cache, writer, stats, bar, upstream, direct):
    """Copy the oldest backlog range from the cache; its task if an entry proved unusable."""
    host, index = backlog.popleft()
    members = _unit(plan, host, index, upstream, direct)
    return _task_or_cached(plan, host, index, members, cache, writer, stats, bar, upstream)


def _task_or_cached(plan, host, index, members, cache, writer, stats, bar, upstream):
    """Write what the cache holds of a range; the work item of what it lacks, or None."""
    start, stop = plan.ranges[host.key][index]
    todo, cached, host_result = [], [], None
    for kind, inputs, key, begin, end in members:
        entry = entry_result(kind, cache.load(kind.key, key))
        if entry is None:
            todo.append((kind.key, inputs, key, begin, end))
        else:
            cached.append((kind, entry, begin, end))
            if kind is host:
                host_result = entry
    for kind, result, begin, end in cached:
        write_result(writer, plan, kind, begin, end, result)
        share(plan, kind, begin, end, result, upstream)
    if not todo:
        stats.tasks_from_cache += 1
        bar.update(1)
        return None
    cost = host.cost(plan, start, stop)
    task = Task(host.key, index, start, stop, tuple(todo), cost)
    work = {"members": [(k, getattr(tasks, BY_KEY[k].solve), i) for k, i, _, _, _ in todo],
            "host": host_result}
    if any(BY_KEY[k].stashed for k, _, _, _, _ in todo):
        # absolute: a worker of a cluster runs in another working folder
        work["stash"] = {"directory": os.path.abspath(cache.directory),
                         "keys": [key for _, _, key, _, _ in todo]}
    return task, tasks.run_chain, work


def _handle(task, result, error, plan, cache, writer, stats, upstream):
    """Cache and write one finished task (or flag it if it raised)."""
    t0 = time.perf_counter()
    # The previous task's arrays are free by now (the loop and the executor dropped them
    # before asking for this one): give their pages back before this one is written.
    # Not among the small kinds' tasks (kilobytes each), where each call was 0.3 ms of
    # the main thread (a 30 x 20 map: 0.18 s of 600 calls, cProfile).
    if not plan.kind(task.kind).small:
        release_freed_memory()
    for position, (key, inputs, cache_key, start, stop) in enumerate(task.members):
        kind = plan.kind(key)
        if error is not None:
            one = tasks.failed_result(kind, inputs, error, len(plan.y))
            stats.lost_tasks += error.startswith("KilledWorker")
        else:
            one = result[position]
        if "error" in one:
            stats.task_errors += 1
            stats.errors.append((key, start, stop - 1, kind.theta_of(plan, start),
                                 one["error"]))
        else:
            save_entry(cache, kind, cache_key, one)
            if kind.small:
                stats.compute_time_bvp += float(one.get("compute_time", 0.0))
                stats.bvp_solves += (stop - start) if key == "phi_bvp" else 0
            else:
                stats.compute_time_points += float(one.get("compute_time", 0.0))
                if key == "points":
                    stats.c_solves += int(np.count_nonzero(inputs["status"] == Status.VALID))
        write_result(writer, plan, kind, start, stop, one)
        share(plan, kind, start, stop, one, upstream)
    stats.tasks_computed += 1
    stats.write_time += time.perf_counter() - t0




def uses_kernels(plan):
    """Whether the tasks of ``plan`` call the fast solver's compiled kernels."""
    config = plan.config
    return config.phi_bvp is not None and not uses_scipy(config) and bool(plan.n_bvp_solves)


def prepare_kernels(plan):
    """Compile (or load) the fast solver's kernels here, before any task, where the plan
    has fast numerical solves: once after an install that takes 14-16 s (two processes
    side by side, :func:`granflow_cli.bvp.warm.compile_side_by_side`), and says so."""
    if not uses_kernels(plan):
        return
    # imported here for start-up time: numba loads in ~0.4 s, which a sweep without
    # numerical phi solves need not pay
    from granflow_cli.bvp import warm

    if not warm.cached():
        print("granflow: compiling the numerical kernels (once after an install, about "
              "20 s)", file=sys.stderr, flush=True)
    warm.compile_kernels(side_by_side=True)
