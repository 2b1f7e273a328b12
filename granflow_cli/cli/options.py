"""Option decorators shared by the commands (the xcube habit: one definition each).

The choices come from the config's own lists (:mod:`granflow_cli.sweep.config`, which
imports nothing heavy), and :func:`config_options` turns the options into the keyword
arguments of :func:`~granflow_cli.sweep.config.load_config`: the options are merged into
the TOML table and validated with it.
"""

import click

from granflow_cli.sweep.config import FORMATS, SCHEDULERS


def output_option(function):
    return click.option("-o", "--output", "output", type=click.Path(),
                        default=None, help="Output file (overrides [output] path).")(function)


def format_option(function):
    return click.option("--format", "format_", type=click.Choice(FORMATS + ("both",)),
                        default=None,
                        help="File format(s) (overrides [output] formats); hdf5 goes next "
                             "to the output with the suffix .h5.")(function)


def scheduler_option(function):
    return click.option("--scheduler", type=click.Choice(SCHEDULERS), default=None,
                        help="Where the solves run (overrides [compute] scheduler).")(function)


def workers_option(function):
    return click.option("--workers", type=click.IntRange(min=1), default=None,
                        help="Number of workers (overrides [compute] workers).")(function)


def address_option(function):
    return click.option("--address", default=None,
                        help="Address of a running dask scheduler (with --scheduler "
                             "distributed).")(function)


def set_option(function):
    return click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
                        help="Set one config key for this run, e.g. --set phi_bvp.tol=1e-9 "
                             "--set 'sweep.eta=[3, 7.3]' (VALUE is a TOML value, else a "
                             "string; repeatable).  Validated like the file; the file's "
                             "config attribute records the result.")(function)


def quiet_option(function):
    return click.option("-q", "--quiet", is_flag=True,
                        help="No progress bar and no summary.")(function)


def formats_from(format_):
    """``--format`` value -> tuple of formats (None: keep the config's)."""
    if format_ is None:
        return None
    return FORMATS if format_ == "both" else (format_,)


def config_options(output=None, format_=None, scheduler=None, workers=None, address=None,
                   sets=()):
    """The command-line options as keyword arguments of ``load_config``."""
    return dict(output_path=output, formats=formats_from(format_), scheduler=scheduler,
                workers=workers, address=address, sets=tuple(sets))
