"""Option decorators shared by the commands (the xcube habit: one definition each)."""

import click

SCHEDULER_CHOICES = ("threads", "processes", "synchronous", "distributed", "slurm", "pbs")


def output_option(function):
    return click.option("-o", "--output", "output", type=click.Path(),
                        default=None, help="Output file (overrides [output] path).")(function)


def format_option(function):
    return click.option("--format", "format_", type=click.Choice(["netcdf", "hdf5", "both"]),
                        default=None,
                        help="File format(s) (overrides [output] formats); hdf5 goes next "
                             "to the output with the suffix .h5.")(function)


def scheduler_option(function):
    return click.option("--scheduler", type=click.Choice(SCHEDULER_CHOICES), default=None,
                        help="Where the solves run (overrides [compute] scheduler).")(function)


def workers_option(function):
    return click.option("--workers", type=click.IntRange(min=1), default=None,
                        help="Number of workers (overrides [compute] workers).")(function)


def address_option(function):
    return click.option("--address", default=None,
                        help="Address of a running dask scheduler (with --scheduler "
                             "distributed).")(function)


def quiet_option(function):
    return click.option("-q", "--quiet", is_flag=True,
                        help="No progress bar and no summary.")(function)


def formats_from(format_):
    """``--format`` value -> tuple of formats (None: keep the config's)."""
    if format_ is None:
        return None
    return ("netcdf", "hdf5") if format_ == "both" else (format_,)
