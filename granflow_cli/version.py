"""The installed version of granflow, in a module of its own: the package's ``__init__``
imports the API on first use, and everything that records the version (the file's
provenance, ``--version``, the report) imports it from here, below every other module."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("granflow")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"
