"""``granflow merge PARTS... -o OUT``: join the shards of one sweep."""

import click

from .options import format_option


@click.command("merge")
@click.argument("parts", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False),
              help="The merged file.")
@format_option
@click.option("--overwrite", is_flag=True, help="Replace an existing output file.")
@click.pass_context
def merge(ctx, parts, output, format_, overwrite):
    """Join the N shard files of one sweep (`granflow sweep --shard K/N`) into the file a
    single run would have written.  Parts of different configs are refused.

    \b
    Example (a job array of 4 with task ids 1..4; configs/batch/ has SLURM and PBS
    scripts for 0-based arrays):
      granflow sweep configs/large.toml --shard $SLURM_ARRAY_TASK_ID/4
      granflow merge outputs/large.shard-*-of-4.nc -o outputs/large.nc
    """
    from pathlib import Path

    from granflow_cli.io.merge import merge_parts
    from granflow_cli.io.paths import check_output_paths

    from .options import formats_from
    from .words import plural

    path = Path(output)
    formats = formats_from(format_) or ("netcdf",)
    targets = [(f, path if f == "netcdf" else path.with_suffix(".h5")) for f in formats]
    check_output_paths([p for _, p in targets], key="--output", overwrite=overwrite)
    written = merge_parts(parts, targets, command_line=ctx.find_root().command.command_line())
    click.echo(f"merged {plural(len(parts), 'part')} into {' and '.join(str(p) for p in written)}")
