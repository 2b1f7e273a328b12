"""``granflow info FILE``: what a result file holds."""

import click


@click.command("info")
@click.argument("file", type=click.Path(dir_okay=False))
def info(file):
    """Print the axes, variables, flag counts (with meanings) and timings of a result FILE.

    \b
    Example:
      granflow info outputs/default.nc
    """
    from granflow_cli.io.reader import format_summary, summarize

    click.echo(format_summary(summarize(file)))
