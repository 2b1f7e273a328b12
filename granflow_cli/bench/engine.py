"""Benchmark of the sweep engine: what a resume costs, and the write path's codecs.

Cases (each prints one table; every number comes from runs made here, in one process):

* ``resume``: an analytic sweep (y_m 10 values, eta 50, ratio 200 log-spaced, n_y 201:
  1e5 points; ``quick``: 1e4) run whole with its cache kept, then half of its cached
  tasks removed (an interruption at half time: the first half finished) and the same
  sweep run again.  ``resume / full`` is the ratio of the two wall times (target <= 0.6),
  the median of 3 such pairs (``ratio_range`` over them; ``quick``: 1 pair), and
  ``identical`` says whether the two files of every pair hold the same bytes in every
  variable.
* ``codecs``: the profile variable ``u`` of such a sweep (4096-point chunks, as the
  tasks hand them over) compressed with each filter pipeline that NetCDF-4 and HDF5
  readers have without plugins (none, zlib levels 1, 4, 9, each with and without
  shuffle): bytes against the raw size, and microseconds per point to encode.

Run: ``python -m granflow_cli.bench.engine [--quick] [--case resume|codecs]``.
"""

import argparse
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from .measure import median_run

RESUME = """\
[sweep]
y_m = {{ start = 0.88, stop = 0.95, num = 10 }}
eta = {{ start = 2.0, stop = 9.0, num = {n_eta} }}
ratio = {{ start = -0.1, stop = -1000.0, num = 200, spacing = "log" }}
[grid]
n_y = 201
"""


def _config(text, path):
    from granflow_cli.sweep.config import parse_config

    return parse_config(text, output_path=str(path))


def _same_bytes(a, b):
    import xarray as xr

    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        return all(np.array_equal(x[n].values, y[n].values, equal_nan=x[n].dtype.kind == "f")
                   for n in x.data_vars)


def resume_case(quick=False, repeat=3):
    """One row: full and resumed wall times of the same sweep, and whether they agree.

    ``repeat`` pairs (a whole run, then its resume) in turn, each in a folder of its own;
    the row is the pair of median ``resume / full``, with the range over the pairs: the
    machine's speed varies by tens of percent from one minute to the next."""
    pairs = [_resume_pair(quick) for _ in range(max(1, repeat))]
    ratios = sorted(p["resume/full"] for p in pairs)
    row = median_run(pairs, "resume/full")
    row["identical"] = all(p["identical"] for p in pairs)
    row["ratio_range"] = f"{ratios[0]:.2f}-{ratios[-1]:.2f}"
    return row


def _resume_pair(quick):
    from granflow_cli.io.cache import ChunkCache, cache_dir_for
    from granflow_cli.sweep.execute import run_sweep

    text = RESUME.format(n_eta=5 if quick else 50)
    with tempfile.TemporaryDirectory(prefix="granflow-bench-") as folder:
        full_path = Path(folder) / "full.nc"
        config = _config(text, full_path)
        t0 = time.perf_counter()
        stats = run_sweep(config, keep_cache=True)
        full = time.perf_counter() - t0
        reference = Path(folder) / "reference.nc"
        full_path.rename(reference)
        cache = ChunkCache(cache_dir_for(full_path))
        entries = sorted(cache.entries(), key=lambda p: p.stat().st_mtime_ns)
        for entry in entries[len(entries) // 2:]:  # the second half never finished
            entry.unlink()
        t0 = time.perf_counter()
        again = run_sweep(config)
        resumed = time.perf_counter() - t0
        return {"case": "resume", "points": stats.n_points, "tasks": stats.n_tasks,
                "from_cache": again.tasks_from_cache, "full_s": round(full, 2),
                "resume_s": round(resumed, 2), "resume/full": round(resumed / full, 3),
                "identical": _same_bytes(reference, full_path)}


def _profiles(n_points=4096, n_y=201, seed=0):
    """u of (12) at random sweep points, as a task computes them."""
    from granflow_cli.model.ratio import solve_c
    from granflow_cli.model.velocity import u_profile

    rng = np.random.default_rng(seed)
    eta = rng.uniform(2.0, 9.0, n_points)
    y_m = rng.uniform(0.88, 0.95, n_points)
    ratio = -np.exp(rng.uniform(np.log(0.1), np.log(1000.0), n_points))
    y = np.linspace(0.0, 1.0, n_y)
    C = solve_c(eta, y_m, ratio).C
    return u_profile(y, C, eta, y_m, ratio=ratio)


def codec_rows(quick=False):
    """Bytes and encode time of ``u`` per filter pipeline (shuffle, then deflate)."""
    u = _profiles(1024 if quick else 4096)
    raw = np.ascontiguousarray(u).reshape(-1)
    rows = []
    for shuffle in (False, True):
        for level in (None, 1, 4, 9):
            if level is None and shuffle:
                continue
            repeats = 3
            t0 = time.perf_counter()
            for _ in range(repeats):
                data = raw.view(np.uint8).reshape(-1, 8).T.copy() if shuffle else raw
                data = data.tobytes()
                if level is not None:
                    data = zlib.compress(data, level)
            per_point = (time.perf_counter() - t0) / repeats / u.shape[0] * 1e6
            rows.append({"case": "codecs", "filters": ("shuffle+" if shuffle else "")
                         + (f"zlib{level}" if level is not None else "none"),
                         "ratio": round(raw.nbytes / len(data), 3),
                         "us_per_point": round(per_point, 2)})
    return rows


def run(quick=False, cases=("resume", "codecs")):
    rows = []
    if "codecs" in cases:
        rows += codec_rows(quick)
    if "resume" in cases:
        rows.append(resume_case(quick, repeat=1 if quick else 3))
    return rows


def format_rows(rows):
    lines = []
    for case in dict.fromkeys(r["case"] for r in rows):
        group = [r for r in rows if r["case"] == case]
        keys = list(group[0])
        lines.append("  ".join(f"{k:>12}" for k in keys))
        lines.extend("  ".join(f"{str(r[k]):>12}" for k in keys) for r in group)
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--case", choices=("resume", "codecs"), action="append")
    args = parser.parse_args(argv)
    print(format_rows(run(args.quick, tuple(args.case or ("resume", "codecs")))))


if __name__ == "__main__":
    main()
