"""``granflow bench``: time per solve against error, per method and setting."""

import click


@click.command("bench")
@click.option("--quick", is_flag=True,
              help="Small cases (well under two minutes); the default settings take a few "
                   "minutes on 2 cores.")
@click.option("-o", "--output", "output_dir", type=click.Path(file_okay=False),
              default="outputs/bench", show_default=True,
              help="Folder for bench_<part>.csv, bench.png and bench.md (created if missing).")
@click.option("--part", "parts", multiple=True,
              type=click.Choice(["model", "bvp", "sweep"]),
              help="Run only this part (repeatable) [default: all three].")
def bench(quick, output_dir, parts):
    """Measure speed against error: C and u (float64, Meijer-G, mpmath), phi (BVP
    tolerances, the paper's method) and whole sweeps (threads, processes, dask overhead).

    Prints one table per part and writes them as CSV, a log-log plot of error against
    time per solve and a Markdown summary.  Timings are wall-clock on this machine:
    other processes make them noisy, so compare ratios from one run.

    \b
    Examples:
      granflow bench --quick
      granflow bench -o outputs/bench-full
      granflow bench --quick --part bvp --part model
    """
    import matplotlib

    matplotlib.use("Agg")
    from granflow_cli.bench.suite import run_suite, text_table, write_outputs

    from granflow_cli.bench.suite import PARTS

    result = run_suite(quick=quick, parts=parts or tuple(PARTS),
                       progress=lambda text: click.echo(text, err=True))
    for part in result.parts:
        click.echo(f"\n== {part.name}" + (f": {part.note}" if part.note else "")
                   + (f" ({part.seconds:.1f} s)" if part.rows else ""))
        if part.rows:
            click.echo(text_table(part.rows))
    paths = write_outputs(result, output_dir)
    click.echo("\nwrote " + ", ".join(str(p) for p in paths))
