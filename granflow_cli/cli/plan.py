"""``granflow plan CONFIG``: validate a sweep and print what it would compute."""

import click

from .options import (config_options, format_option, output_option, scheduler_option, set_option,
                      workers_option)

#: Units of the first axis in the axes table.
_UNITS = {"theta": " deg"}


@click.command("plan")
@click.argument("config", type=click.Path(dir_okay=False))
@output_option
@format_option
@scheduler_option
@workers_option
@set_option
@click.option("--overwrite", is_flag=True,
              help="Check as `granflow sweep --overwrite` would (an existing output is fine).")
@click.option("--shard", default=None, metavar="K/N",
              help="Check and count the K-th of N parts, as `granflow sweep --shard K/N`.")
@click.option("-y", "--yes", is_flag=True,
              help="Check as `granflow sweep --yes` would (an output above the size limit).")
def plan(config, output, format_, scheduler, workers, sets, overwrite, shard, yes):
    """Validate CONFIG and print its axes, points, distinct solves, tasks and output size.

    Nothing is computed and nothing is written.  Every check of `granflow sweep` is made
    (the config, the output paths, an existing output, the size, the scheduler), with the
    same one-line errors.  The tasks are counted as `granflow sweep` counts them (its
    progress bar, its summary, an interruption): one per numerical phi solve and one per
    point chunk.

    \b
    Example:
      granflow plan configs/large.toml
      granflow plan configs/default.toml --overwrite      # as 'sweep --overwrite' would run
      granflow plan configs/default.toml --set 'sweep.theta={start = 20, stop = 30, num = 11}'
    """
    from granflow_cli.io.paths import SIZE_LIMIT_BYTES, human_bytes
    from granflow_cli.sweep.execute import preflight
    from granflow_cli.sweep.plan import make_plan

    from .sweep import prepared
    from .words import plural, task_parts

    parsed, shard_parts, path_key, create_folder = prepared(
        config, config_options(output, format_, scheduler, workers, sets=sets), shard)
    p = make_plan(parsed, shard=shard_parts)
    preflight(parsed, p, overwrite=overwrite, yes=yes, path_key=path_key,
              create_folder=create_folder, dry_run=True)
    lines = [f"{parsed.source}: {parsed.title}".rstrip(": "), "axes:"]
    for axis in (parsed.first, parsed.eta, parsed.l, parsed.ratio):
        if axis is None:
            continue
        values = axis.array()
        span = f"{values[0]:.6g}" if len(axis) == 1 else \
            f"{values.min():.6g} .. {values.max():.6g}"
        lines.append(f"  {axis.name:<6} {plural(len(axis), 'value'):<11} "
                     f"{span}{_UNITS.get(axis.name, '')}  ({axis.given_as})")
    for table, key, axis in parsed.variants:  # scalar keys given as axes
        values = axis.array()
        lines.append(f"  {axis.name:<6} {plural(len(axis), 'value'):<11} "
                     f"{values.min():.6g} .. {values.max():.6g}  ([{table}] {key}, "
                     f"{axis.given_as})")
    if parsed.eta_from_material:
        lines.append("  eta    from [material] by (10b), one value per theta")
    if parsed.eta_bvp:
        lines.append("  eta    from (10b) with the alpha* of each numerical phi, per (theta, l*)")
    grid = "0 .. 1" if parsed.grid.spacing == "uniform" else \
        f"0 .. 1 ({parsed.grid.spacing}: nodes clustered toward the surface)" \
        if parsed.grid.spacing == "surface" else "0 .. 1 (as given)"
    lines.append(f"  {'y':<6} {plural(parsed.n_y, 'node'):<11} {grid}")
    lines.append(f"points: {p.n_points} ({' x '.join(map(str, p.point_shape)) or 'none'})")
    lines.append("distinct solves:")
    for kind in p.kinds:
        for label, count, note in kind.solves(p):
            lines.append(f"  {label:<26} {count:>8}" + (f"  ({note})" if note else ""))
    chunks = f", chunks of up to {plural(p.chunk_size, 'point')}" if p.chunks else ""
    lines.append(f"tasks: {p.n_tasks(own=False)} ({task_parts(p.task_counts(own=False))})"
                 f"{chunks}")
    # the file's own variables (a solver's messages are an attribute of its flag)
    lines.append("variables: " + ", ".join(v.name for v in p.schema.variables))
    size = p.output_bytes
    note = "" if size <= SIZE_LIMIT_BYTES else "  (above the limit: sweep needs --yes)"
    lines.append(f"output: {', '.join(str(x) for x in parsed.output.paths())}, about "
                 f"{human_bytes(size)} uncompressed{note}")
    lines.append(f"scheduler: {scheduler_description(parsed.compute, p)}")
    click.echo("\n".join(lines))


def runs_in_this_process(compute, plan):
    """Whether ``granflow sweep`` runs the tasks of ``plan`` in its own process, one by one:
    :func:`granflow_cli.sweep.executors.runs_in_process` on the plan's own tasks, as
    run_sweep applies it."""
    from granflow_cli.sweep.executors import runs_in_process

    return runs_in_process(compute, plan.n_tasks())


def scheduler_description(compute, plan):
    """What ``granflow sweep`` will run the tasks on, in words."""
    from granflow_cli.sweep.executors import default_workers, scheduler_for

    from .words import plural

    if runs_in_this_process(compute, plan):
        if compute.scheduler == "synchronous":
            return "synchronous (in this process, one task after the other)"
        return (f"synchronous (a single task runs in this process; the default, "
                f"{compute.scheduler}, is started for 2 tasks or more)")
    workers = compute.workers or default_workers()
    per_core = "" if compute.workers else ", one per core"
    scheduler, why = scheduler_for(compute, plan)
    if scheduler == "synchronous" and why:
        return f"synchronous (in this process, one task after the other; {why})"
    if scheduler == "processes" and why:
        return (f"processes ({plural(workers, 'worker process', 'worker processes')}"
                f"{per_core}; {why})")
    if compute.scheduler == "threads":
        return f"threads ({plural(workers, 'worker thread')} in this process{per_core})"
    if compute.scheduler == "processes":
        return f"processes ({plural(workers, 'worker process', 'worker processes')}{per_core})"
    if compute.scheduler == "distributed":
        return f"distributed (the dask scheduler at {compute.address})"
    from granflow_cli.sweep.batch import job_options, slots_of

    options = job_options(compute, default_workers())
    threads = options["cores"] // options["processes"]
    return (f"{compute.scheduler} ({plural(compute.jobs, 'batch job')} of "
            f"{plural(options['cores'], 'core')}, "
            f"{plural(options['processes'], 'worker process', 'worker processes')} of "
            f"{plural(threads, 'thread')} per job: "
            f"{plural(slots_of(options, compute.jobs), 'slot')})")
