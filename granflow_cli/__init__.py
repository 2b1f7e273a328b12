"""granflow: parameter sweeps of the compressible nonlocal model of dense granular flow.

The physics lives in :mod:`granflow_cli.model` (analytic solution) and
:mod:`granflow_cli.bvp` (numerical volume fraction); neither imports dask, xarray,
click or any file I/O.  Orchestration is in :mod:`granflow_cli.sweep`, files in
:mod:`granflow_cli.io`, the command line in :mod:`granflow_cli.cli`.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("granflow")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"
