"""granflow: parameter sweeps of the compressible nonlocal model of dense granular flow.

The physics lives in :mod:`granflow_cli.model` (analytic solution) and
:mod:`granflow_cli.bvp` (numerical volume fraction); neither imports dask, xarray,
click or any file I/O.  Orchestration is in :mod:`granflow_cli.sweep`, files in
:mod:`granflow_cli.io`, the command line in :mod:`granflow_cli.cli`.

From Python (:mod:`granflow_cli.api`, docs/api.md)::

    import granflow_cli as gf
    ds = gf.run("configs/fig7_u.toml")      # an xarray.Dataset, nothing written
"""

from granflow_cli.version import __version__


#: The Python API, imported on first use (``granflow --help`` stays instant).
_API = ("run", "load", "open_result", "normalized", "GranflowError")


def __getattr__(name):
    if name in _API:
        from granflow_cli import api  # lazy, for start-up time (the API loads xarray)

        return getattr(api, name)
    raise AttributeError(f"module 'granflow_cli' has no attribute {name!r}")


__all__ = ["__version__", *_API]
