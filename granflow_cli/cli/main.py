"""The ``granflow`` click group.  Commands are registered from their own modules."""

import click

from granflow_cli import __version__


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granflow")
def main():
    """granflow: parameter sweeps of the compressible nonlocal incline-flow model."""


if __name__ == "__main__":  # pragma: no cover
    main()
