"""``granflow plot FILE --figure NAME``: the paper's figures from a result file."""

import click

FIGURE_CHOICES = ("phi", "C", "u", "closures")
SUFFIXES = (".png", ".pdf")


@click.command("plot")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--figure", "figure", type=click.Choice(FIGURE_CHOICES), required=True,
              help="closures: fits (8a), (8b) and y_m (paper fig. 2-3); phi: asymptotic and "
                   "numerical phi(y) (fig. 4-5); C: ratio against C (fig. 6); u: u/u(1) "
                   "(fig. 7).")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False), default=None,
              help="Image to write, .png or .pdf [default: FILE's name with _<figure>.png].")
def plot(file, figure, output):
    """Draw one of the paper's figures from a result FILE written by `granflow sweep`.

    Points flagged in the file (status not valid) are left out and named on the figure.
    A figure the file has no axes for (e.g. --figure C on a phi-only file) is refused.

    \b
    Examples:
      granflow sweep configs/fig6_C.toml
      granflow plot outputs/fig6_C.nc --figure C -o fig6.pdf
      granflow plot outputs/fig4_5_phi.nc --figure closures
    """
    from pathlib import Path

    from granflow_cli.io.errors import UserError

    out = Path(output) if output else Path(file).with_name(f"{Path(file).stem}_{figure}.png")
    if out.suffix.lower() not in SUFFIXES:
        raise UserError("--output", str(out), "must end in .png or .pdf")
    if not out.parent.is_dir():
        raise UserError("--output", str(out), f"folder {out.parent} does not exist")

    import matplotlib

    matplotlib.use("Agg")
    from granflow_cli.io.reader import open_result
    from granflow_cli.plot import FIGURES, save_figure

    with open_result(file) as ds:
        fig = FIGURES[figure](ds)
    save_figure(fig, out)
    click.echo(f"wrote {out}")
