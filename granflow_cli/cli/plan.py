"""``granflow plan CONFIG``: validate a sweep and print what it would compute."""

import click

from .options import format_option, formats_from, output_option, scheduler_option, workers_option


@click.command("plan")
@click.argument("config", type=click.Path(dir_okay=False))
@output_option
@format_option
@scheduler_option
@workers_option
def plan(config, output, format_, scheduler, workers):
    """Validate CONFIG and print its axes, points, distinct solves, chunks and output size.

    Nothing is computed and nothing is written.

    \b
    Example:
      granflow plan configs/large.toml
    """
    from granflow_cli.io.paths import SIZE_LIMIT_BYTES, human_bytes
    from granflow_cli.sweep.config import load_config, with_overrides
    from granflow_cli.sweep.plan import make_plan

    parsed = with_overrides(load_config(config), output_path=output,
                            formats=formats_from(format_), scheduler=scheduler, workers=workers)
    p = make_plan(parsed)
    lines = [f"{parsed.source}: {parsed.title}".rstrip(": "), "axes:"]
    for axis in (parsed.first, parsed.eta, parsed.ratio):
        if axis is None:
            continue
        values = axis.array()
        lines.append(f"  {axis.name:<6} {len(axis):>6} values  {values.min():.6g} .. "
                     f"{values.max():.6g}  ({axis.given_as})")
    if parsed.eta_from_material:
        lines.append("  eta    from [material] by (10b), one value per theta")
    lines.append(f"  y      {parsed.n_y:>6} nodes   0 .. 1")
    lines.append(f"points: {p.n_points} ({' x '.join(map(str, p.point_shape)) or 'none'})")
    lines.append("distinct solves:")
    if p.n_theta_closures:
        lines.append(f"  phi closures (8a, 8b, 7)   {p.n_theta_closures:>8}  (one per theta)")
    if parsed.phi_bvp is not None:
        lines.append(f"  numerical phi (BVP)        {p.n_bvp_solves:>8}  (one per theta with a "
                     f"compressible solution, in {len(p.bvp_groups)} tasks)")
    if p.computes_points:
        lines.append(f"  C (13)                     {p.n_c_solves:>8}  (one per (y_m, eta, ratio) "
                     "with valid y_m and eta)")
        lines.append(f"  u (12)                     {p.n_c_solves if p.computes_u else 0:>8}")
        lines.append(f"chunks: {len(p.chunks)} of up to {p.chunk_size} points")
    lines.append("variables: " + ", ".join(parsed.output.variables))
    size = p.output_bytes
    note = "" if size <= SIZE_LIMIT_BYTES else "  (above the limit: sweep needs --yes)"
    lines.append(f"output: {', '.join(str(x) for x in parsed.output.paths())}, about "
                 f"{human_bytes(size)} uncompressed{note}")
    compute = parsed.compute
    lines.append(f"scheduler: {compute.scheduler}"
                 + (f" at {compute.address}" if compute.address else "")
                 + (f", {compute.workers} workers" if compute.workers else ""))
    click.echo("\n".join(lines))
