"""``granflow plot FILE --figure NAME [--sel DIM=VALUES ...]``: the paper's figures."""

import click

from granflow_cli.plot import FIGURES, SUFFIXES

_FIGURE_HELP = "; ".join(f"{name}: {FIGURES.description(name)}" for name in FIGURES)


@click.command("plot")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--figure", "figure", type=click.Choice(list(FIGURES)), required=True,
              help=_FIGURE_HELP + ".")
@click.option("--sel", "selections", multiple=True, metavar="DIM=VALUES",
              help="Draw only these values of a dimension of FILE, the nearest ones in the "
                   "file (repeatable, like xarray's sel(..., method='nearest')): "
                   "--sel theta=25, --sel eta=3,7.3, or a range --sel ratio=-10:-0.1.")
@click.option("-o", "--output", "output", type=click.Path(dir_okay=False), default=None,
              help="Image to write, " + ", ".join(SUFFIXES[:-1]) + f" or {SUFFIXES[-1]} "
                   "[default: FILE's name with _<figure>.png].")
def plot(file, figure, selections, output):
    """Draw one of the paper's figures from a result FILE written by `granflow sweep`.

    Points flagged in the file (status not valid) are left out and named on the figure.
    A figure the file has no axes for (e.g. --figure C on a phi-only file) is refused.
    Beyond a few curves a figure uses small multiples or a colour scale instead of a
    long legend, and shows evenly spaced values of a long axis (said in its title);
    --sel picks the values to draw.  When a --sel value is not in the file, the nearest
    value is used and said on stderr.

    \b
    Examples:
      granflow sweep configs/fig6_C.toml
      granflow plot outputs/fig6_C.nc --figure C -o fig6.pdf
      granflow plot outputs/fig6_C.nc --figure C --sel eta=3,7.3 -o fig6_two.svg
      granflow plot outputs/large.nc --figure u --sel theta=25 --sel eta=3,7.3
      granflow plot outputs/fig4_5_phi.nc --figure phi --sel theta=20:30
      granflow plot outputs/fig4_5_phi.nc --figure closures
      granflow plot outputs/map.nc --figure regime --sel theta=21:24
      granflow plot outputs/map.nc --figure u_full --sel l=1,10

    (map.nc: a sweep with [sweep] theta and l = [...], [material] mu_s, [phi_bvp] and
    [velocity] model = "full" or "both".)
    """
    from pathlib import Path

    from granflow_cli.io.errors import UserError
    from granflow_cli.plot.selection import parse_selection

    out = Path(output) if output else Path(file).with_name(f"{Path(file).stem}_{figure}.png")
    if out.suffix.lower() not in SUFFIXES:
        raise UserError("--output", str(out), "must end in " + ", ".join(SUFFIXES[:-1]) +
                        f" or {SUFFIXES[-1]}")
    if not out.parent.is_dir():
        raise UserError("--output", str(out), f"folder {out.parent} does not exist")
    selection = parse_selection(selections)

    import matplotlib

    matplotlib.use("Agg")
    from granflow_cli.io.reader import open_result
    from granflow_cli.plot import save_figure, select

    with open_result(file) as ds:
        chosen, notes = select(ds, selection)
        for note in notes:
            click.echo(f"--sel: {note}", err=True)
        fig = FIGURES[figure](chosen)
    save_figure(fig, out)
    click.echo(f"wrote {out}")
