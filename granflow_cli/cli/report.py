"""``granflow report``: the reproduction report (figures, bench, claims) as Markdown."""

import click


@click.command("report")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False),
              default="docs/report.md", show_default=True,
              help="Markdown file; the figures go to figures/ next to it.")
@click.option("--quick", is_flag=True, help="Run the benchmark with its --quick settings.")
@click.option("--configs", "configs_dir", type=click.Path(file_okay=False), default=None,
              help="Folder with fig4_5_phi.toml, fig6_C.toml, fig7_u.toml "
                   "[default: the repository's configs/].")
@click.option("--work-dir", type=click.Path(file_okay=False), default=None,
              help="Where the figure sweeps write their files [default: a temporary folder].")
@click.option("--no-bench", is_flag=True, help="Leave the benchmark out (says so in the report).")
@click.pass_context
def report(ctx, output, quick, configs_dir, work_dir, no_bench):
    """Run the figure configs, draw the paper's figures, run the benchmark and write a
    Markdown report with the table of the paper's claims against granflow's numbers.

    Every number in the claims table is computed when the command runs.

    \b
    Examples:
      granflow report                       # docs/report.md, full benchmark
      granflow report --quick -o /tmp/report.md
    """
    import matplotlib

    matplotlib.use("Agg")
    from granflow_cli.report.build import build_report

    command = ctx.find_root().command.command_line() if hasattr(
        ctx.find_root().command, "command_line") else "granflow report"
    path = build_report(output, quick=quick, configs_dir=configs_dir, work_dir=work_dir,
                        bench=not no_bench, command=command,
                        progress=lambda text: click.echo(text, err=True))
    click.echo(f"wrote {path}")
