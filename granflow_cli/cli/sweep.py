"""``granflow sweep CONFIG``: compute a sweep and write its files."""

import logging
import os
import signal
import sys

import click

from .options import (address_option, config_options, format_option, output_option, quiet_option,
                      scheduler_option, set_option, workers_option)
from .words import own_task_counts, plural, seconds, signal_name

#: What stops a sweep: Ctrl-C, and SIGTERM (kill, a batch system at the walltime).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Exit status of ``--strict`` when the result holds values flagged not valid.
EXIT_INVALID = 3
#: Exit status when every worker is gone and none is coming (the finished tasks are
#: cached: rerun to resume).
EXIT_WORKERS_LOST = 1


@click.command("sweep")
@click.argument("config", type=click.Path(dir_okay=False))
@output_option
@format_option
@scheduler_option
@workers_option
@address_option
@set_option
@click.option("--overwrite", is_flag=True,
              help="Replace existing output files (atomically, once the new ones are complete).")
@click.option("--resume/--no-resume", default=True, show_default=True,
              help="Reuse the tasks finished by an earlier, interrupted run of the same sweep "
                   "(kept in <output>.cache); --no-resume recomputes everything.")
@click.option("--keep-cache", is_flag=True,
              help="Keep <output>.cache after a successful run, as [output] cache = \"keep\" "
                   "(within [output] cache_limit, 1 GiB by default): a changed config then "
                   "recomputes only what it changes.  Remove the folder to clear it.")
@click.option("--shard", default=None, metavar="K/N",
              help="Compute only the K-th of N disjoint parts of the sweep (job arrays); the "
                   "output defaults to <stem>.shard-K-of-N.nc.")
@click.option("-y", "--yes", is_flag=True,
              help="Write an output above the size limit (2 GiB estimated); without it such a "
                   "sweep is refused before anything is computed.")
@click.option("--strict", is_flag=True,
              help="Exit with status 3 if any value of the result is flagged not valid (the "
                   "file is still written): for batch jobs that must fail loudly.")
@click.option("--skip-complete", is_flag=True,
              help="If the output exists and holds this very sweep (the same sweep_hash and "
                   "shard), leave it and exit 0: a rerun job array skips its finished "
                   "shards.  An output of another sweep is still refused.")
@quiet_option
@click.pass_context
def sweep(ctx, config, output, format_, scheduler, workers, address, sets, overwrite, resume,
          keep_cache, shard, yes, strict, skip_complete, quiet):
    """Compute the sweep described by the TOML file CONFIG and write NetCDF/HDF5 files.

    Every config error and refused output path is reported before anything is computed.
    Finished tasks are kept in a cache next to the output while the sweep runs; after an
    interruption (Ctrl-C, SIGTERM, a killed job) rerun the same command to compute only
    what is missing.

    \b
    Examples:
      granflow sweep configs/default.toml
      granflow sweep configs/fig7_u.toml -o fig7.nc --format both --overwrite
      granflow sweep configs/large.toml --scheduler processes --workers 2 --quiet
      granflow sweep configs/default.toml --set phi_bvp.tol=1e-9 --set 'sweep.eta=[3, 7.3]'
      granflow sweep configs/large.toml --scheduler distributed --address tcp://10.0.0.5:8786
      granflow sweep configs/fig6_C.toml --strict --quiet     # exit 3 on any invalid value
    """
    from granflow_cli.io.cache import cache_dir_for
    from granflow_cli.sweep.batch import WorkersLost
    from granflow_cli.sweep.execute import run_sweep
    from granflow_cli.sweep.interrupts import Interrupts, SweepInterrupted
    from granflow_cli.sweep.plan import make_plan

    # distributed's event loop can log a stray callback traceback while a cluster shuts
    # down after Ctrl-C; the interruption itself is reported in one line below.
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    _worker_lines_to_stderr()
    # One owner of SIGINT and SIGTERM for the whole command: `stop` (an Interrupts)
    # turns either into KeyboardInterrupt outside the run; run_sweep, given the same
    # signals, handles them during the run (never inside a write) and raises
    # SweepInterrupted.  Either way the exit status is 128 + the signal, in one line.
    stop = Interrupts(STOP_SIGNALS)
    outputs, before, stats = (), (), None
    try:
        with stop:
            parsed, shard_parts, path_key, create_folder = prepared(
                config, config_options(output, format_, scheduler, workers, address, sets),
                shard)
            outputs = parsed.output.paths()
            before = _file_ids(outputs)
            plan = make_plan(parsed, shard=shard_parts)
            if skip_complete and not overwrite and _complete(outputs, plan):
                click.echo(f"{' and '.join(map(str, outputs))} already holds this sweep"
                           f"{' (shard %d/%d)' % plan.shard if plan.shard else ''}; "
                           "left alone (--skip-complete)")
                return
            stats = run_sweep(parsed, plan=plan, shard=shard_parts, overwrite=overwrite,
                              resume=resume, keep_cache=keep_cache, yes=yes,
                              progress=not quiet,
                              command_line=ctx.find_root().command.command_line(),
                              path_key=path_key, create_folder=create_folder,
                              interrupt_signals=STOP_SIGNALS)
            with stop.deferred():  # the summary is printed whole, then the signal acts
                invalid = _health(stats, plan, quiet)
            if strict and invalid:
                click.echo(f"granflow: --strict: {invalid}", err=True)
                ctx.exit(EXIT_INVALID)
    except WorkersLost as lost:
        # the process ends here: results it waited for on workers that are gone leave
        # gathers behind that log AllExit tracebacks as they are collected
        logging.disable(logging.CRITICAL)
        done, total, cache = lost.progress or (0, 0, "")
        click.echo(f"granflow: {lost}; {done} of {total} tasks are finished and kept in "
                   f"{cache}; rerun the same command to resume", err=True)
        ctx.exit(EXIT_WORKERS_LOST)
    except SweepInterrupted as interrupted:
        signum = interrupted.signum
        message = (f"stopped by {signal_name(signum)} after {interrupted.done} of "
                   f"{own_task_counts(plan)}; the finished ones are kept in "
                   f"{interrupted.cache_dir}; rerun the same command to resume")
    except KeyboardInterrupt:
        signum = stop.pending or signal.SIGINT
        written = [str(p) for p, old in zip(outputs, before) if _file_id(p) not in (None, old)]
        if outputs and len(written) == len(outputs):  # published atomically: complete
            # Stopped while run_sweep removed the cache, or while the summary was printed.
            cache = cache_dir_for(parsed.output.path)
            left = f"; its cache {cache} may be left, partly removed" \
                if stats is None and not keep_cache and cache.is_dir() else ""
            message = (f"stopped by {signal_name(signum)} after the sweep was written: "
                       f"{' and '.join(written)} complete{left}")
        else:
            message = (f"stopped by {signal_name(signum)} before the sweep started; nothing "
                       "was computed")
    else:
        return
    click.echo(f"granflow: {message}", err=True)
    _exit_now_if_solves_run(128 + int(signum))
    ctx.exit(128 + int(signum))  # 130 after Ctrl-C, 143 after SIGTERM


def _worker_lines_to_stderr():
    """The executor's lines on lost workers and batch jobs (logger ``granflow_cli``), on
    stderr as they happen, even with --quiet: a batch job's log should say them."""
    logger = logging.getLogger("granflow_cli")
    if not any(getattr(h, "granflow", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("granflow: %(message)s"))
        handler.granflow = True
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False


def _exit_now_if_solves_run(status):
    """Exit at once when workers of this run are still inside a solve after a signal.

    A thread cannot be stopped, and the interpreter would wait at exit for its solve to
    end (17-35 s with a fixed_alpha solve at tol 1e-9, the threads scheduler); worker
    processes would be waited for too (11 s, processes).  Nothing is lost: tasks only
    return arrays, the files were never renamed into place, and every finished task's
    cache entry is complete (written under a temporary name, then renamed).  So the
    worker processes started here are killed, and the process exits without waiting for
    dask's worker threads."""
    import threading

    from granflow_cli.sweep.executors import kill_local_workers

    # dask's threads of a cluster or client of this run (worker threads, its IO loop)
    dask = any(t.is_alive() and (t.name.startswith("Dask-") or "-Dask-" in t.name
                                 or t.name == "IO loop") for t in threading.enumerate())
    if dask:
        # the run has said its one line: killing the workers would have the scheduler log
        # its failed broadcasts to them ("CommClosedError") after it, on a loaded machine
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        kill_local_workers(trackers_too=True)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)


def prepared(config, options, shard):
    """The config with its command-line ``options`` (merged into the TOML table before the
    one validation), the shard, the output key and create_folder."""
    from pathlib import Path

    from granflow_cli.io.errors import UserError
    from granflow_cli.sweep.config import load_config
    from granflow_cli.sweep.plan import parse_shard, surface_grid_warning

    parsed = load_config(config, **options)
    output = options["output_path"]
    shard_parts = None
    if shard is not None:
        try:
            shard_parts = parse_shard(shard)
        except ValueError as error:
            raise UserError("--shard", shard, str(error)) from None
        if output is None:
            from dataclasses import replace

            path = parsed.output.path
            k, n = shard_parts
            sharded = path.with_name(f"{path.stem}.shard-{k}-of-{n}{path.suffix}")
            parsed = replace(parsed, output=replace(parsed.output, path=sharded))
    path_key = {"--output": "--output", "output.path": "output.path"}.get(
        parsed.output.path_from, "output.path")
    # The default folder outputs/ is created when missing (a fresh clone has none); any
    # other missing folder is refused: it is more likely a typo than a wish.
    create_folder = parsed.output.path.parent == Path("outputs")
    warning = surface_grid_warning(parsed)
    if warning:  # sweep and plan alike, before anything runs
        click.echo(f"warning: {warning}", err=True)
    return parsed, shard_parts, path_key, create_folder


def _complete(outputs, plan):
    """Whether every output file exists and holds the sweep of ``plan`` (its sweep_hash
    and shard): published by an atomic rename, such a file is complete.  A file of
    another sweep raises the usual refusal, saying why."""
    from granflow_cli.io.errors import OutputError
    from granflow_cli.io.reader import global_attrs

    if not all(os.path.isfile(p) for p in outputs):
        return False
    attrs = global_attrs(outputs[0])
    shard = f"{plan.shard[0]}/{plan.shard[1]}" if plan.shard else None
    if attrs.get("sweep_hash") == plan.sweep_hash and attrs.get("shard") == shard:
        return True
    raise OutputError("--skip-complete", str(outputs[0]),
                      "exists and holds another sweep (its sweep_hash or shard differs: the "
                      "config or granflow changed); pass --overwrite to recompute it")


def _file_id(path):
    """``(device, inode, mtime)`` of a file, None if there is none (a new file: a new id)."""
    try:
        st = os.stat(path)
    except OSError:  # none there (or a file in place of a folder: refused later)
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns


def _file_ids(paths):
    return [_file_id(p) for p in paths]


def _health(stats, plan, quiet):
    """The summary (unless ``quiet``), the flag counts of what is not valid, and a warning
    with the likely cause when most of a flag is invalid; returns the counts in one line
    ("" when everything is valid)."""
    from granflow_cli.io.reader import read_flags
    from granflow_cli.sweep.health import likely_causes, regime_lines, summary_lines

    flags = read_flags(stats.paths[0])
    lines, causes = summary_lines(flags), likely_causes(flags)
    if not quiet:
        _summary(stats, plan)
        for line in lines + regime_lines(flags):
            click.echo(f"  {line}")
    for cause in causes:
        click.echo(f"warning: {cause}", err=True)
    sys.stdout.flush()
    return "; ".join(lines)


def _summary(stats, plan):
    paths = " and ".join(str(p) for p in stats.paths)
    shard = f" (shard {plan.shard[0]}/{plan.shard[1]})" if plan.shard else ""
    # a sweep over theta (or y_m) alone has per-theta results and no (eta, ratio) points
    what = (plural(stats.n_points, 'point') if stats.n_points or plan.computes_points else
            f"per-{plan.first.name} results for {plural(len(plan.first.values), 'value')}")
    slots = "" if stats.scheduler == "synchronous" else f", {plural(stats.slots, 'slot')}"
    click.echo(f"wrote {paths}{shard}: {what} in {seconds(stats.wall_time)}, "
               f"scheduler {stats.scheduler}{slots}")
    cached = f", {stats.tasks_from_cache} from the cache" if stats.tasks_from_cache else ""
    click.echo(f"{own_task_counts(plan)}: {stats.tasks_computed} computed{cached}")
    if stats.lost_workers or stats.lost_jobs:
        jobs = (f", {plural(stats.lost_jobs, 'batch job')} ended and "
                f"{stats.replaced_jobs} replaced") if stats.lost_jobs else ""
        click.echo(f"warning: {plural(stats.lost_workers, 'worker')} lost{jobs}; "
                   f"{plural(stats.rerun_tasks, 'task')} re-run elsewhere, "
                   f"{stats.lost_tasks} given up", err=True)
    if stats.task_errors:
        click.echo(f"warning: {plural(stats.task_errors, 'task')} raised; their points are "
                   f"flagged task_error (see `granflow info`); the cache is kept in "
                   f"{stats.cache_dir}", err=True)
    elif stats.cache_kept:
        click.echo(f"cache kept in {stats.cache_dir}")
    sys.stdout.flush()
