"""granflow from Python: run a sweep and get its :class:`xarray.Dataset`.

The documented interface for notebooks and scripts (docs/api.md has a worked example)::

    import granflow_cli as gf

    ds = gf.run("configs/fig7_u.toml")                 # a path, TOML text, or a dict
    ds = gf.run({"sweep": {"y_m": 0.92, "eta": 7.3, "ratio": [-0.1, -1.0]}})
    gf.normalized(ds).sel(ratio=-1.0).plot()          # u / u(1)
    ds = gf.open_result("outputs/fig7_u.nc")

:func:`run` validates the config exactly as ``granflow sweep`` does (the same one-line
messages, raised as :class:`GranflowError`), computes with the same dask schedulers, and
returns the Dataset that ``xarray.open_dataset`` gives for the file ``granflow sweep``
writes for that config: it is that file, written by the same writer into a temporary
folder, loaded into memory and deleted.  Nothing is left on disk unless ``output=`` is
given.  The physics functions are in :mod:`granflow_cli.model` and :mod:`granflow_cli.bvp`.
"""

import tempfile
from pathlib import Path

from granflow_cli.io.errors import UserError

#: The one exception class of every refusal a user can fix (a bad config key, an output
#: path that cannot be written, a file that is not a result): its message is one line
#: naming the key, the value and the fix.
GranflowError = UserError


def load(config, *, sets=(), **options):
    """The validated :class:`~granflow_cli.sweep.config.Config` of ``config``.

    Parameters
    ----------
    config : str, pathlib.Path, dict or Config -- a TOML file, TOML text (a string with a
        newline or a ``[table]``), or the parsed table as a dict
    sets : sequence of "KEY=VALUE" -- overrides, as ``granflow sweep --set``
    options : ``output_path``, ``formats``, ``scheduler``, ``workers``, ``address`` -- as
        the command-line options of the same names
    """
    from granflow_cli.sweep.config import Config, load_config, parse_config, with_overrides
    from granflow_cli.io.errors import dump_toml

    options = {k: v for k, v in options.items() if v is not None}
    if isinstance(config, Config):
        return with_overrides(config, sets=tuple(sets), **options) if sets or options \
            else config
    if isinstance(config, dict):
        return parse_config(dump_toml(config), source="<dict>", stem="sweep",
                            sets=tuple(sets), **options)
    if isinstance(config, Path) or (isinstance(config, str) and "\n" not in config
                                    and "[" not in config):
        return load_config(config, sets=tuple(sets), **options)
    if isinstance(config, str):
        return parse_config(config, source="<text>", stem="sweep", sets=tuple(sets), **options)
    raise TypeError(f"config must be a path, TOML text, a dict or a Config, not "
                    f"{type(config).__name__}")


def run(config, *, sets=(), scheduler=None, workers=None, address=None, output=None,
        formats=None, overwrite=False, progress=False, strict=False):
    """Compute the sweep ``config`` and return its labelled result.

    Parameters
    ----------
    config : path, TOML text, dict or Config -- see :func:`load`
    sets : sequence of "KEY=VALUE" -- overrides (``["phi_bvp.tol=1e-9"]``)
    scheduler, workers, address : as ``[compute]`` (threads by default)
    output : path or None -- also keep the file(s) there (as ``granflow sweep -o``);
        None: nothing is written outside a temporary folder
    formats : sequence of "netcdf", "hdf5" -- with ``output``
    overwrite : bool -- replace an existing ``output``
    progress : bool -- a progress bar on stderr
    strict : bool -- raise :class:`GranflowError` if any entry is not valid

    Returns
    -------
    xarray.Dataset -- in memory; equal to ``xarray.open_dataset`` of the file that
    ``granflow sweep`` writes for the same config (the ``run_*`` timings and the
    ``history`` line aside, which differ from run to run).
    """
    from granflow_cli.io.reader import open_result as _open
    from granflow_cli.sweep.execute import run_sweep
    from granflow_cli.sweep.health import check_strict

    with tempfile.TemporaryDirectory(prefix="granflow-") as folder:
        target = Path(output) if output is not None else Path(folder) / "result.nc"
        parsed = load(config, sets=sets, scheduler=scheduler, workers=workers,
                      address=address, output_path=str(target),
                      formats=tuple(formats) if formats else None)
        stats = run_sweep(parsed, overwrite=overwrite, progress=progress,
                          command_line="granflow_cli.run(...)",
                          path_key="output" if output is not None else "output.path",
                          overwrite_hint="pass overwrite=True",
                          create_folder=output is not None and Path(output).parent == Path("outputs"))
        with _open(stats.paths[0]) as ds:
            result = ds.load()
    if output is None:  # no file was kept: the config as given, not the temporary path
        result.attrs["config"] = load(config, sets=sets).text
    if strict:
        check_strict(result)
    return result


def open_result(path):
    """A result file (NetCDF or HDF5) as a lazy :class:`xarray.Dataset`;
    :class:`GranflowError` if it is missing or not readable."""
    from granflow_cli.io.reader import open_result as _open

    return _open(path)


def normalized(ds, name="u"):
    """A result's profile ``name`` over its value at the surface, ``u / u(1)``: the
    stored ``<name>_normalized`` when the sweep wrote it (``output.variables``), else
    computed from ``name`` (a sweep writes u_normalized only on request)."""
    from granflow_cli.io.reader import normalized as _normalized

    return _normalized(ds, name)


__all__ = ["GranflowError", "load", "normalized", "open_result", "run"]
