"""Benchmark of ``granflow sweep``: throughput, dask overhead, peak memory, schedulers.

Each case runs the real command (``python -m granflow_cli.cli.main sweep``) in a
subprocess on a generated config in a temporary folder, while a sampler sums the resident
memory of the command and its worker processes.  The numbers come from the file's own
``run_*`` attributes (wall time, time inside the tasks, cluster start-up) and the sampler.

Cases:

* ``analytic``: C (13) and u (12) at many points, n_y = 201 (``configs/large.toml``, 1.2e5
  points; ``quick``: 1.2e4 points);
* ``bvp``: the numerical phi at many inclinations and no points (40 thetas; ``quick``: 12);
* ``map``: a 30 x 20 (theta, l*) map with the full velocity on the fast solver;
  ``map_scipy``: the same on solve_bvp and DOP853 (synchronous and processes);
  ``map_large``: 80 x 80, over 10 s of solving on one worker (the parallel efficiency of
  short solves);
* each with the ``threads`` and the ``processes`` local scheduler, two workers, and once
  ``synchronous`` (one task after the other in the command's own process), the reference
  of the parallel efficiency;
* ``memory``: peak RSS against the number of points, from :mod:`granflow_cli.bench.memory`
  (its ``run(quick)``: 1e4, 1e5, 1e6 points; ``quick``: 1e3, 1e4, 3e4), ``memory=False``
  to leave it out.

Columns: points/s and distinct solves/s over the whole command (start-up and writing
included); ``phase_s`` the wall time of the loop over the tasks (first submission to last
result); ``overhead_%`` = 1 - (time inside tasks / slots) / phase_s, the share of the
workers' time in that phase not spent in the physics (scheduling, transfers, and workers
idle while the single writer catches up) -- the "dask overhead", aimed below 5 %;
``write_s`` the main process's time caching and writing results, and ``wait_s`` its time
waiting for the next result, reported separately.

``efficiency_%`` = synchronous phase_s / (slots x phase_s): the speed-up over one task
after the other, per slot (100 % is a perfect use of both cores).  ``overhead_%`` cannot
see threads that wait for the GIL, since their waiting counts as time inside the task:
a map of numerical solves on threads showed 4 % overhead while it took twice as long as
on processes.  ``efficiency_%`` sees it.

The analytic cases run ``--repeat`` times (default 3), each after its own measure of the
floor, and report the median of wall_s and of x_floor: the machine's speed varies by
tens of percent from one minute to the next.  The solve cases run ``--repeat`` rounds of
every scheduler in turn and report each scheduler's run of median phase_s, with
``efficiency_range`` over the rounds.  A row "multiprocessing, no dask" runs the bvp
case's solves in a plain process pool: the efficiency the machine itself allows, which
the sweep's can approach but not pass; a row "thread pool, no dask" runs them in a plain
thread pool, the ceiling of a threads scheduler (the solves hold the GIL).

Run: ``python -m granflow_cli.bench.sweep [--quick]``.
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import memory as memory_bench
from .measure import RssSampler, median_run

REPO = Path(__file__).resolve().parents[2]

ANALYTIC = """\
[sweep]
theta = {{ start = 20.0, stop = 32.0, num = {n_theta} }}
eta = {{ start = 2.0, stop = 10.0, num = 30 }}
ratio = {{ start = -0.1, stop = -1000.0, num = 100, spacing = "log" }}
[grid]
n_y = 201
[compute]
scheduler = "{scheduler}"
workers = {workers}
{chunk}
[output]
path = "out.nc"
"""

BVP = """\
[sweep]
theta = {{ start = 19.0, stop = 33.0, num = {n_theta} }}
[grid]
n_y = 201
[phi_bvp]
[compute]
scheduler = "{scheduler}"
workers = {workers}
[output]
path = "out.nc"
"""


def run_case(name, text, kind):
    """Run one config through the CLI; a row of measurements."""
    import xarray as xr

    with tempfile.TemporaryDirectory(prefix="granflow-bench-") as folder:
        folder = Path(folder)
        (folder / "bench.toml").write_text(text)
        started = time.perf_counter()
        process = subprocess.Popen([sys.executable, "-m", "granflow_cli.cli.main", "sweep",
                                    "bench.toml", "--quiet"], cwd=folder,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        sampler = RssSampler(process.pid)
        sampler.start()
        _, stderr = process.communicate()
        sampler.stop()
        elapsed = time.perf_counter() - started
        if process.returncode != 0:
            raise RuntimeError(f"{name}: granflow sweep failed: {stderr.strip()}")
        with xr.open_dataset(folder / "out.nc") as ds:
            attrs = dict(ds.attrs)
            n_points = int(ds["status"].size) if "status" in ds else 0
            n_solves = int(ds["phi_bvp_status"].size) if "phi_bvp_status" in ds else 0
        size = (folder / "out.nc").stat().st_size
    from granflow_cli.sweep.stats import dask_overhead

    busy = attrs["run_compute_time_points"] + attrs["run_compute_time_bvp"]
    phase = attrs.get("run_compute_phase_time", float("nan"))  # absent in files of older versions
    overhead = dask_overhead(busy, phase, attrs["run_slots"])
    solves = n_points if kind == "analytic" else n_solves
    return {
        "case": name, "scheduler": attrs["run_scheduler"], "slots": attrs["run_slots"],
        "points": n_points, "distinct_solves": solves, "tasks": attrs["run_tasks"],
        "wall_s": round(elapsed, 2), "sweep_wall_s": attrs["run_wall_time"],
        "setup_s": attrs["run_setup_time"], "phase_s": phase, "busy_s": round(busy, 2),
        "write_s": attrs["run_write_time"], "wait_s": attrs.get("run_wait_time", float("nan")),
        "points_per_s": round(n_points / elapsed, 1),
        "solves_per_s": round(solves / elapsed, 1),
        "overhead_%": round(100.0 * overhead, 1),
        # VmHWM, the same measure as bench/memory.py (exact peak, not a sampled RSS)
        "peak_rss_main_MiB": round((sampler.hwm_main or sampler.peak_main) / 2**20, 1),
        "peak_rss_tree_MiB": round(sampler.peak_tree / 2**20, 1),
        "file_MiB": round(size / 2**20, 1),
    }


MAP = """\
[sweep]
theta = {{ start = 21.0, stop = 35.0, num = {n_theta} }}
l = {{ start = 0.01, stop = 10.0, num = {n_l}, spacing = "log" }}
[grid]
n_y = 201
spacing = "surface"
[material]
mu_s = 0.38
[velocity]
model = "full"
[phi_bvp]
solver = "{solver}"
[compute]
scheduler = "{scheduler}"
workers = {workers}
[output]
path = "out.nc"
"""


def bessel_floor(n_points, n_y=201, block=2048):
    """Seconds per point of evaluating I0 and K0 once per y node (scaled, scipy): the floor
    of any u(y) of (12), which needs both at every node."""
    import numpy as np
    from scipy.special import i0e, k0e

    rng = np.random.default_rng(0)
    s = rng.uniform(0.05, 30.0, (min(block, n_points), n_y))
    started = time.perf_counter()
    done = 0
    while done < n_points:
        i0e(s)
        k0e(s)
        done += s.shape[0]
    return (time.perf_counter() - started) / done


def _config(template, scheduler, workers, **fields):
    text = template.format(scheduler=scheduler, workers=workers, **fields)
    if scheduler == "synchronous":  # one process, one thread: workers would be refused
        text = text.replace(f"workers = {workers}\n", "")
    return text


def _efficiency(reference_s, slots, phase_s):
    """``efficiency_%``: the one-after-the-other time over ``slots`` x the parallel one."""
    return 100.0 * reference_s / (slots * phase_s)


def _spread(values):
    """``"low-high"`` of percentages over the rounds of a case."""
    return f"{min(values):.0f}-{max(values):.0f}"


def _with_efficiency(rows):
    """Add ``efficiency_%`` to the parallel rows of one case (the first row is its
    synchronous run)."""
    reference = rows[0]["phase_s"]
    for row in rows[1:]:
        row["efficiency_%"] = round(_efficiency(reference, row["slots"], row["phase_s"]), 1)
    return rows


def _solve_case(name, template, schedulers, workers, repeat, **fields):
    """Rows of a solve case: each scheduler ``repeat`` times, in turn (a change of the
    machine's speed hits every scheduler alike); each row is the run of median phase_s,
    its ``efficiency_%`` from the median synchronous phase_s, and ``efficiency_range``
    the spread over the rounds (each against its own round's synchronous run)."""
    runs = {s: [] for s in schedulers}
    for _ in range(repeat):
        for scheduler in schedulers:
            text = _config(template, scheduler, workers, **fields)
            runs[scheduler].append(run_case(name, text, "bvp"))
    rows = _with_efficiency([median_run(runs[s], "phase_s") for s in schedulers])
    reference = runs[schedulers[0]]
    for row, scheduler in zip(rows[1:], schedulers[1:]):
        row["efficiency_range"] = _spread([
            _efficiency(sync["phase_s"], par["slots"], par["phase_s"])
            for sync, par in zip(reference, runs[scheduler])])
    return rows


def _pool_works(text):
    """The task arguments of a config's phi solves (with the kinds that run inside them,
    the full velocity), built as the run loop builds them: ``tasks.run_chain``'s work."""
    from granflow_cli.sweep import tasks
    from granflow_cli.sweep.config import parse_config
    from granflow_cli.sweep.plan import make_plan, unit_inputs

    plan = make_plan(parse_config(text))
    kinds = [k for k in plan.kinds if k.key == "phi_bvp" or k.inside == "phi_bvp"]
    return [{"members": [(k.key, getattr(tasks, k.solve), unit_inputs(plan, k.key, i))
                         for k in kinds]}
            for i in range(len(plan.ranges["phi_bvp"]))]


def _pool_solves(text, workers, pool_kind="processes"):
    """Seconds of a config's solves without dask (:func:`_pool_works`), nothing written:
    one after the other in this process, and in a pool of ``workers``: ``"processes"``,
    fresh ``multiprocessing`` processes (each, and this one, warmed by one task), or
    ``"threads"``, a ``concurrent.futures`` thread pool in this process."""
    from concurrent.futures import ThreadPoolExecutor
    from multiprocessing import get_context

    works = _pool_works(text)
    parts = [works[i::workers] for i in range(workers)]
    pool = get_context("spawn").Pool(workers) if pool_kind == "processes" \
        else ThreadPoolExecutor(workers)
    with pool:
        list(pool.map(_solve_all, [works[:1]] * workers))
        _solve_all(works[:1])  # warmed as the pool's workers are
        started = time.perf_counter()
        _solve_all(works)
        alone = time.perf_counter() - started
        started = time.perf_counter()
        list(pool.map(_solve_all, parts))
        return alone, time.perf_counter() - started, _n_solves(works)


def _n_solves(works):
    """The phi solves of :func:`_pool_works`' tasks."""
    return sum(w["members"][0][2]["stop"] - w["members"][0][2]["start"] for w in works)


def _solve_all(works):
    from granflow_cli.sweep.tasks import run_chain

    for work in works:
        run_chain(work)


#: The rows of :func:`_pool_row`: the pool, and its name in the table.
POOLS = {"processes": "multiprocessing, no dask", "threads": "thread pool, no dask"}


def _pool_row(name, text, workers, repeat, pool_kind="processes"):
    """The machine's own ceiling for a solve case (``text``, its config): the solves in a
    plain pool of ``pool_kind`` (:data:`POOLS`), median of ``repeat``, efficiency as the
    sweep's.  The thread pool's is the ceiling of any threads scheduler where the solves
    hold the GIL."""
    runs = sorted((_pool_solves(text, workers, pool_kind) for _ in range(repeat)),
                  key=lambda r: r[1])
    alone, pooled, n_solves = runs[len(runs) // 2]
    return {"case": name, "scheduler": POOLS[pool_kind], "slots": workers,
            "distinct_solves": n_solves, "phase_s": round(pooled, 3), "runs": repeat,
            "efficiency_%": round(_efficiency(alone, workers, pooled), 1),
            "efficiency_range": _spread([_efficiency(a, workers, p) for a, p, _ in runs])}


def _median_row(rows):
    """The row of the median x_floor among repeats of one case, with the spread of
    x_floor."""
    row = median_run(rows, "x_floor")
    values = sorted(r["x_floor"] for r in rows)
    row["x_floor_range"] = f"{values[0]}-{values[-1]}"
    return row


#: The cases of :func:`run`, in the order they run.
CASES = ("analytic", "bvp", "map", "map_scipy", "map_large", "memory")


def run(quick=False, workers=2, sizes=None, memory=True, repeat=3, cases=CASES):
    """The ``cases`` (default: all); ``quick`` shrinks them ~10x.  Returns a list of dict
    rows.

    ``sizes``: the numbers of points of the memory cases (default: those of
    :func:`granflow_cli.bench.memory.run`); ``memory=False`` leaves them out.  ``repeat``:
    runs of each analytic and each solve case (the median is reported).
    """
    rows = []
    solve_repeat = 1 if quick else repeat
    schedulers = ("synchronous", "threads", "processes")
    if "analytic" in cases:
        n_theta = 4 if quick else 40
        analytic = []
        for scheduler in schedulers:
            runs = []
            for _ in range(1 if quick else repeat):
                floor = bessel_floor(n_theta * 3000)
                text = _config(ANALYTIC, scheduler, workers, n_theta=n_theta, chunk="")
                row = run_case(f"analytic {n_theta * 3000} pts", text, "analytic")
                # end to end (writing included), aimed at <= 3x this floor
                row["floor_us_per_pt"] = round(1e6 * floor, 2)
                row["x_floor"] = round(row["wall_s"] / row["points"] / floor, 2)
                runs.append(row)
            analytic.append(_median_row(runs))
        rows += _with_efficiency(analytic)
    n_bvp = 12 if quick else 40
    if "bvp" in cases:
        rows += _solve_case(f"bvp {n_bvp} theta", BVP, schedulers, workers, solve_repeat,
                            n_theta=n_bvp)
        text = _config(BVP, "synchronous", workers, n_theta=n_bvp)
        rows += [_pool_row(f"bvp {n_bvp} theta", text, workers, solve_repeat, kind)
                 for kind in POOLS]
    n_map = (6, 4) if quick else (30, 20)
    if "map" in cases:
        rows += _solve_case(f"map {n_map[0]}x{n_map[1]} full", MAP, schedulers, workers,
                            solve_repeat, n_theta=n_map[0], n_l=n_map[1], solver="fast")
    if "map_scipy" in cases:
        # the same map with solve_bvp and DOP853: the speed-up of the fast solver, measured
        # in the same run (synchronous and processes: threads share its GIL-bound solves)
        rows += _solve_case(f"map {n_map[0]}x{n_map[1]} full, scipy", MAP,
                            ("synchronous", "processes"), workers, 1, n_theta=n_map[0],
                            n_l=n_map[1], solver="scipy")
    if "map_large" in cases:
        # enough solves for >= 10 s on one worker, so that start-up does not decide the
        # parallel efficiency of the fast solves (60 x 60 took 7.5 s at 2.1 ms an entry)
        n_large = (20, 10) if quick else (80, 80)
        name = f"map {n_large[0]}x{n_large[1]} full"
        rows += _solve_case(name, MAP, schedulers, workers, solve_repeat, n_theta=n_large[0],
                            n_l=n_large[1], solver="fast")
        # what the machine allows these solves on 2 processes, nothing written
        text = _config(MAP, "synchronous", workers, n_theta=n_large[0], n_l=n_large[1],
                       solver="fast")
        rows.append(_pool_row(name, text, workers, solve_repeat))
    if memory and "memory" in cases:
        for row in memory_bench.run(quick=quick, sizes=sizes):
            rows.append({"case": f"memory {row['points']} pts", "scheduler": row["scheduler"],
                         "points": row["points"], "tasks": row["tasks"],
                         "wall_s": row["wall_s"], "write_s": row["write_s"],
                         "peak_rss_main_MiB": row["peak_rss_main_MiB"],
                         "peak_rss_tree_MiB": row["sampled_tree_MiB"],
                         "file_MiB": row["files_MiB"], "vs_smallest": row["vs_smallest"]})
    return rows


def format_rows(rows):
    """A plain-text table of the rows."""
    columns = ["case", "scheduler", "slots", "points", "distinct_solves", "tasks", "wall_s",
               "setup_s", "phase_s", "busy_s", "write_s", "wait_s", "points_per_s",
               "x_floor", "x_floor_range", "runs", "solves_per_s", "overhead_%", "efficiency_%",
               "efficiency_range",
               "peak_rss_main_MiB", "peak_rss_tree_MiB",
               "file_MiB", "vs_smallest"]
    columns = [c for c in columns if any(c in r for r in rows)]
    widths = {c: max(len(c), *(len(str(r.get(c, ""))) for r in rows)) for c in columns}
    lines = ["  ".join(c.rjust(widths[c]) for c in columns)]
    lines += ["  ".join(str(r.get(c, "")).rjust(widths[c]) for c in columns) for r in rows]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="~10x smaller cases")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--sizes", type=int, nargs="*", default=None,
                        help="points of the memory cases (multiples of 1000)")
    parser.add_argument("--no-memory", action="store_true", help="leave out the memory cases")
    parser.add_argument("--cases", nargs="*", choices=CASES, default=list(CASES),
                        help="the cases to run (default: all)")
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs of each analytic and solve case (the median is reported)")
    args = parser.parse_args(argv)
    print(f"granflow sweep benchmark on {os.cpu_count()} cores, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    cases = [c for c in args.cases if not (args.no_memory and c == "memory")]
    print(format_rows(run(quick=args.quick, workers=args.workers, sizes=args.sizes,
                          repeat=args.repeat, cases=cases)))


if __name__ == "__main__":
    main()
