"""Memory benchmark of ``granflow sweep``: peak RSS against the number of points.

Each case runs the real command (``python -m granflow_cli.cli.main sweep --yes``) in a
subprocess on a generated config of ``N`` analytic points (C and u, n_y = 201; theta x
10 eta x 100 ratios, ``N / 1000`` thetas) in a temporary folder, with the default
scheduler, chunk size and formats (NetCDF and HDF5), as a user would run it.  Peak memory
is measured three ways:

* ``peak_rss_main_MiB``: the kernel's high-water mark of the command's own address space
  (``VmHWM`` of /proc/<pid>/status, read every 50 ms; it is monotone, so it misses at most
  the last 50 ms).  ``ru_maxrss_MiB`` from ``os.wait4`` is kept beside it, but it is not
  the command's peak: across fork + exec Linux keeps the pre-exec high-water mark, so
  a child of a large parent (``granflow report``) reads at least the parent's RSS;
* ``sampled_main_MiB`` and ``sampled_tree_MiB``: the largest RSS of the process, and the
  largest sum of the RSS of the process and all its descendants (worker processes, if
  any), sampled every 50 ms with psutil.

``vs_smallest`` is each case's ``peak_rss_main_MiB`` over the smallest case's; the target
is the largest within 1.2x of the smallest (1e4 to 3e6 points: ``--sizes 10000
3000000``).  The output is larger than the streaming window by orders of magnitude (1e6
points: ~3 GiB uncompressed), so a run that held its results would show it here.

Run: ``python -m granflow_cli.bench.memory [--quick] [--sizes 10000 100000 1000000]``
(the 1e6 case takes several minutes on 2 cores).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .measure import RssSampler

SIZES = (10_000, 100_000, 1_000_000)
QUICK_SIZES = (1_000, 10_000, 30_000)
N_Y = 201
POINTS_PER_THETA = 1000  # 10 eta x 100 ratios

CONFIG = """\
title = "memory benchmark: {n_points} points"
[sweep]
theta = {{ start = 20.0, stop = 32.0, num = {n_theta} }}
eta = {{ start = 2.0, stop = 10.0, num = 10 }}
ratio = {{ start = -0.1, stop = -1000.0, num = 100, spacing = "log" }}
[grid]
n_y = {n_y}
[output]
path = "out.nc"
formats = ["netcdf", "hdf5"]
"""


def config_text(n_points, n_y=N_Y):
    """The config of a case: ``n_points`` (a multiple of 1000) analytic points."""
    if n_points % POINTS_PER_THETA:
        raise ValueError(f"n_points must be a multiple of {POINTS_PER_THETA}, not {n_points}")
    return CONFIG.format(n_points=n_points, n_theta=n_points // POINTS_PER_THETA, n_y=n_y)


def run_case(n_points, n_y=N_Y):
    """Run one size through the CLI; a row of measurements."""
    import xarray as xr

    with tempfile.TemporaryDirectory(prefix="granflow-memory-") as folder:
        folder = Path(folder)
        (folder / "bench.toml").write_text(config_text(n_points, n_y))
        with open(folder / "stderr.txt", "w") as err:
            started = time.perf_counter()
            process = subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main",
                                        "sweep", "bench.toml", "--quiet", "--yes"],
                                       cwd=folder, stdout=subprocess.DEVNULL, stderr=err)
            sampler = RssSampler(process.pid)
            sampler.start()
            _, status, usage = os.wait4(process.pid, 0)
            process.returncode = os.waitstatus_to_exitcode(status)
            elapsed = time.perf_counter() - started
            sampler.stop()
        if process.returncode != 0:
            raise RuntimeError(f"{n_points} points: granflow sweep failed: "
                               f"{(folder / 'stderr.txt').read_text().strip()}")
        with xr.open_dataset(folder / "out.nc") as ds:
            attrs = dict(ds.attrs)
            chunk = ds["u"].encoding.get("chunksizes")
        sizes = [(folder / name).stat().st_size for name in ("out.nc", "out.h5")]
    return {
        "points": n_points, "n_y": n_y, "tasks": attrs["run_tasks"],
        "scheduler": attrs["run_scheduler"], "wall_s": round(elapsed, 1),
        "write_s": attrs["run_write_time"],
        # VmHWM, not wait4's ru_maxrss: the latter carries the parent's RSS at fork time
        # (it read 260 MiB at every size when run inside `granflow report`).
        "peak_rss_main_MiB": round((sampler.hwm_main or usage.ru_maxrss * 1024) / 2**20, 1),
        "ru_maxrss_MiB": round(usage.ru_maxrss / 1024, 1),  # ru_maxrss is in KiB
        "sampled_main_MiB": round(sampler.peak_main / 2**20, 1),
        "sampled_tree_MiB": round(sampler.peak_tree / 2**20, 1),
        "files_MiB": round(sum(sizes) / 2**20, 1),
        "uncompressed_MiB": round(n_points * n_y * 8 * 2 / 2**20, 1),  # u and u_normalized
        "u_chunks": "x".join(map(str, chunk)) if chunk else "",
    }


def run(quick=False, sizes=None):
    """Rows for ``sizes`` (default 1e4, 1e5, 1e6 points; ``quick``: 1e3, 1e4, 3e4)."""
    rows = [run_case(n) for n in (sizes or (QUICK_SIZES if quick else SIZES))]
    smallest = min(rows, key=lambda r: r["points"])["peak_rss_main_MiB"]
    for row in rows:
        row["vs_smallest"] = round(row["peak_rss_main_MiB"] / smallest, 2)
    return rows


def format_rows(rows):
    """The table: one column per size, one line per measurement (side by side)."""
    keys = [k for k in rows[0] if k != "points"]
    head = ["points"] + [f"{r['points']:.0e}".replace("+0", "") for r in rows]
    lines = [head] + [[k] + [str(r[k]) for r in rows] for k in keys]
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    return "\n".join("  ".join(cell.rjust(w) if i else cell.ljust(w)
                               for i, (cell, w) in enumerate(zip(line, widths)))
                     for line in lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1e3, 1e4 and 3e4 points")
    parser.add_argument("--sizes", type=int, nargs="*", default=None,
                        help="numbers of points (multiples of 1000)")
    args = parser.parse_args(argv)
    print(f"granflow sweep memory benchmark on {os.cpu_count()} cores, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}", flush=True)
    rows = run(quick=args.quick, sizes=args.sizes)
    print(format_rows(rows))
    largest = max(rows, key=lambda r: r["points"])
    # the target: at most 1.2x from 1e4 to 3e6 points (README, "Long runs")
    verdict = "within" if largest["vs_smallest"] <= 1.2 else "NOT within"
    print(f"largest/smallest peak RSS (main process): {largest['vs_smallest']} "
          f"({verdict} the 1.2x target)")


if __name__ == "__main__":
    main()
