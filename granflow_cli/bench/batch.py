"""Benchmark of a batch cluster: are all the slots it was asked for in use?

One row per scheduler: 16 tasks that each sleep 1 s, sent through the sweep's executor
(:func:`granflow_cli.sweep.executors.executor_for`, as ``granflow sweep`` makes it) to a
cluster of 8 slots: ``slurm`` (2 batch jobs of 4 cores; needs a running SLURM, e.g.
``.ci/slurm-up``, whose node may declare more CPUs than the machine has) and, for
comparison, ``processes`` (8 local worker processes).  The tasks sleep, so the machine's
own core count does not matter.  ``ideal`` is 16 / 8 x 1 s; ``ratio`` is the wall time of
the tasks (from the first submission, once every worker has connected, to the last
result) over it (target for slurm: <= 1.3).  ``startup`` is the time from the executor's
start to the last worker connected (the batch jobs queued, started, connected).

Run: ``python -m granflow_cli.bench.batch [--scheduler slurm|processes] [--repeat 3]``.
"""

import argparse
import shutil
import statistics
import tempfile
import time
from dataclasses import dataclass

TASKS = 16
SLOTS = 8
SLEEP = 1.0

CONFIG = """\
[sweep]
y_m = 0.9
eta = 3.0
ratio = -1.0
[compute]
scheduler = "{scheduler}"
{options}
"""
OPTIONS = {"slurm": 'jobs = 2\ncores = 4\nmemory = "1GB"\nwalltime = "00:10:00"',
           "processes": f"workers = {SLOTS}"}


@dataclass
class Tag:
    """What the executor reads of a task: its index, and no cost estimate (sent alone)."""

    index: int
    kind: str = "sleep"
    cost: float = 0.0


def sleep(seconds):
    time.sleep(seconds)
    return seconds


def one_run(scheduler, folder):
    """``(startup [s], tasks [s], slots)`` of one executor on ``scheduler``."""
    from granflow_cli.sweep.config import parse_config
    from granflow_cli.sweep.executors import executor_for

    compute = parse_config(CONFIG.format(scheduler=scheduler, options=OPTIONS[scheduler]),
                           output_path=f"{folder}/bench.nc").compute
    started = time.perf_counter()
    with executor_for(compute, TASKS, log_directory=f"{folder}/logs") as executor:
        executor.client.wait_for_workers(executor.slots // (4 if scheduler == "slurm" else 1),
                                         timeout=120)
        startup = time.perf_counter() - started
        t0 = time.perf_counter()
        items = [(Tag(i), sleep, SLEEP) for i in range(TASKS)]
        done = sum(1 for _ in executor.results(iter(items), total_cost=None))
        elapsed = time.perf_counter() - t0
        assert done == TASKS
        return startup, elapsed, executor.slots


def run(schedulers=("slurm", "processes"), repeat=3):
    rows = []
    ideal = TASKS / SLOTS * SLEEP
    for scheduler in schedulers:
        if scheduler == "slurm" and shutil.which("sbatch") is None:
            rows.append({"scheduler": scheduler, "note": "no sbatch here: run .ci/slurm-up"})
            continue
        runs = []
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as folder:
                runs.append(one_run(scheduler, folder))
        tasks = [r[1] for r in runs]
        rows.append({"scheduler": scheduler, "slots": runs[0][2], "tasks": TASKS,
                     "ideal_s": ideal, "median_s": statistics.median(tasks),
                     "max_s": max(tasks), "ratio": statistics.median(tasks) / ideal,
                     "worst_ratio": max(tasks) / ideal,
                     "startup_s": statistics.median(r[0] for r in runs)})
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scheduler", choices=("slurm", "processes"), action="append")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    rows = run(tuple(args.scheduler or ("slurm", "processes")), args.repeat)
    print(f"{'scheduler':<10} {'slots':>5} {'tasks':>5} {'ideal':>6} {'median':>7} "
          f"{'max':>6} {'ratio':>6} {'worst':>6} {'startup':>8}")
    for row in rows:
        if "note" in row:
            print(f"{row['scheduler']:<10} {row['note']}")
            continue
        print(f"{row['scheduler']:<10} {row['slots']:>5} {row['tasks']:>5} "
              f"{row['ideal_s']:>5.2f}s {row['median_s']:>6.2f}s {row['max_s']:>5.2f}s "
              f"{row['ratio']:>6.2f} {row['worst_ratio']:>6.2f} {row['startup_s']:>7.2f}s")


if __name__ == "__main__":
    main()
