"""``granflow sweep CONFIG``: compute a sweep and write its files."""

import signal
import sys

import click

from .options import (address_option, format_option, formats_from, output_option, quiet_option,
                      scheduler_option, workers_option)


@click.command("sweep")
@click.argument("config", type=click.Path(dir_okay=False))
@output_option
@format_option
@scheduler_option
@workers_option
@address_option
@click.option("--overwrite", is_flag=True,
              help="Replace existing output files (atomically, once the new ones are complete).")
@click.option("--resume/--no-resume", default=True, show_default=True,
              help="Reuse the tasks finished by an earlier, interrupted run of the same sweep "
                   "(kept in <output>.cache); --no-resume recomputes everything.")
@click.option("--keep-cache", is_flag=True,
              help="Keep <output>.cache after a successful run.")
@click.option("--shard", default=None, metavar="K/N",
              help="Compute only the K-th of N disjoint parts of the sweep (job arrays); the "
                   "output defaults to <stem>.shard-K-of-N.nc.")
@click.option("-y", "--yes", is_flag=True,
              help="Write an output above the size limit (2 GiB estimated) without asking.")
@quiet_option
@click.pass_context
def sweep(ctx, config, output, format_, scheduler, workers, address, overwrite, resume,
          keep_cache, shard, yes, quiet):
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
      granflow sweep configs/large.toml --scheduler distributed --address tcp://10.0.0.5:8786
    """
    from pathlib import Path

    from granflow_cli.io.errors import UserError
    from granflow_cli.sweep.config import load_config, with_overrides
    from granflow_cli.sweep.execute import SweepInterrupted, run_sweep
    from granflow_cli.sweep.plan import parse_shard

    parsed = load_config(config)
    parsed = with_overrides(parsed, output_path=output, formats=formats_from(format_),
                            scheduler=scheduler, workers=workers, address=address)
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

    import logging

    # distributed's event loop can log a stray callback traceback while a cluster shuts
    # down after Ctrl-C; the interruption itself is reported in one line below.
    logging.getLogger("tornado.application").setLevel(logging.CRITICAL)
    previous = signal.getsignal(signal.SIGTERM)

    def terminate(signum, frame):  # SIGTERM (batch systems, kill): stop like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    try:
        stats = run_sweep(parsed, shard=shard_parts, overwrite=overwrite, resume=resume,
                          keep_cache=keep_cache, yes=yes, progress=not quiet,
                          command_line=ctx.find_root().command.command_line(),
                          path_key=path_key, create_folder=create_folder,
                          interrupt_signals=(signal.SIGINT, signal.SIGTERM))
    except SweepInterrupted as interrupted:
        click.echo(f"granflow: {interrupted}", err=True)
        ctx.exit(128 + interrupted.signum)  # 130 after Ctrl-C, 143 after SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)
    if not quiet:
        _summary(stats)


def _summary(stats):
    paths = " and ".join(str(p) for p in stats.paths)
    cached = f", {stats.tasks_from_cache} from the cache" if stats.tasks_from_cache else ""
    click.echo(f"wrote {paths}: {stats.n_points} points, {stats.c_solves} C solves, "
               f"{stats.bvp_solves} numerical phi solves in {stats.wall_time:.2f} s "
               f"({stats.tasks_computed} tasks computed{cached}, scheduler {stats.scheduler})")
    if stats.task_errors:
        click.echo(f"warning: {stats.task_errors} tasks raised; their points are flagged "
                   f"task_error (see `granflow info`); the cache is kept in {stats.cache_dir}",
                   err=True)
    elif stats.cache_kept:
        click.echo(f"cache kept in {stats.cache_dir}")
    sys.stdout.flush()
