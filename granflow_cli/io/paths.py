"""Checks on output paths, made before any solve so a bad path costs nothing."""

import os
import tempfile
from pathlib import Path

from .errors import OutputError

#: Estimated (uncompressed) output size above which ``--yes`` is required [bytes].
SIZE_LIMIT_BYTES = 2 << 30


def human_bytes(n):
    """``1536`` -> ``"1.5 KiB"``."""
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024


def check_output_paths(paths, *, key="output.path", overwrite=False, create_folder=False,
                       overwrite_hint="pass --overwrite", dry_run=False):
    """Refuse output paths that cannot be written as asked.

    Parameters
    ----------
    paths : sequence of Path -- the files the run would write
    key : str -- how the user named the path (``output.path`` or ``--output``), for messages
    overwrite : bool -- an existing file may be replaced (only once the new one is complete)
    overwrite_hint : str -- how the caller asks for that (``overwrite=True`` from Python)
    dry_run : bool -- check only (``granflow plan``): a folder that would be created is
        not, its nearest existing parent must be writable
    create_folder : bool -- create a missing folder (the default ``outputs/``) instead of
        refusing it

    Raises
    ------
    OutputError
    """
    for path in paths:
        path = Path(path)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.exists():
            if create_folder and dry_run:
                parent = next(p for p in folder.parents if p.exists())
                _probe_writable(parent, key, path)
                continue
            if create_folder:
                folder.mkdir(parents=True, exist_ok=True)
            else:
                raise OutputError(key, str(path), f"the folder {folder} does not exist; create "
                                  "it or choose another path")
        if not folder.is_dir():
            raise OutputError(key, str(path), f"{folder} is not a folder")
        if path.is_dir():
            raise OutputError(key, str(path), "is a folder; give a file name such as out.nc")
        if path.exists() and not path.is_file():
            raise OutputError(key, str(path), "exists and is not a regular file (a device, "
                              "socket or pipe); choose another path")
        if path.exists() and not overwrite:
            raise OutputError(key, str(path), f"exists; {overwrite_hint} to replace it (the old "
                              "file stays until the new one is complete)")
        _probe_writable(folder, key, path)


def _probe_writable(folder, key, path):
    # os.access says yes to root even on a read-only mount: try it instead.
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".granflow-probe-"):
            pass
    except OSError as error:
        raise OutputError(key, str(path), f"the folder {folder} is not writable "
                          f"({error.strerror or error})") from None
    if not os.access(folder, os.W_OK):
        raise OutputError(key, str(path), f"the folder {folder} is not writable")


def check_size(nbytes, *, yes=False, limit=None):
    """Refuse an output estimated above ``limit`` (default :data:`SIZE_LIMIT_BYTES`) unless
    ``yes``."""
    limit = SIZE_LIMIT_BYTES if limit is None else limit
    if nbytes > limit and not yes:
        raise OutputError("output", human_bytes(nbytes),
                          f"the estimated size exceeds the limit of {human_bytes(limit)}; pass "
                          "--yes to write it anyway, or shrink the sweep (fewer points, smaller "
                          "grid.n_y, or fewer output.variables)")
