"""What a run did (counts and timings), for the file, the summary and the benchmark."""

import math
from dataclasses import dataclass, field


@dataclass
class SweepStats:
    """What a run did, for the file's attributes, the CLI's summary and the benchmark."""

    n_points: int = 0
    n_tasks: int = 0
    tasks_computed: int = 0
    tasks_from_cache: int = 0
    task_errors: int = 0
    c_solves: int = 0
    bvp_solves: int = 0
    compute_time_points: float = 0.0  #: summed inside the tasks [s]
    compute_time_bvp: float = 0.0
    compute_phase_time: float = 0.0   #: wall time of the loop over the tasks [s]
    wait_time: float = 0.0            #: main process: waiting for the next result [s]
    write_time: float = 0.0           #: main process: cache + output writes [s]
    lost_tasks: int = 0               #: tasks given up because their workers died
    lost_workers: int = 0             #: workers that left the scheduler unexpectedly
    rerun_tasks: int = 0              #: tasks held by a lost worker, then finished elsewhere
    lost_jobs: int = 0                #: batch jobs that ended while the sweep ran
    replaced_jobs: int = 0            #: batch jobs submitted in their place
    worker_events: list = field(default_factory=list)  #: one line per loss or replacement
    wall_time: float = 0.0
    setup_time: float = 0.0           #: cluster start-up [s]
    slots: int = 1                    #: threads asked for (a batch cluster) or connected
    scheduler: str = ""
    paths: tuple = ()
    cache_dir: str = ""
    cache_kept: bool = False
    errors: list = field(default_factory=list)


def dask_overhead(busy, phase_time, slots):
    """Share of the workers' time in the compute phase not spent inside the tasks.

    ``1 - (busy / slots) / phase_time``: ``busy`` the seconds summed inside the tasks,
    ``slots`` the worker threads, ``phase_time`` the wall time of the loop over the tasks
    (from the first submission to the last result; the cluster's start-up and the final
    rename are outside).  What it includes: scheduling, serialisation and transfer of the
    results, and workers idle because the bounded window is full while the single writer
    catches up.  The writer's own time is reported separately (``run_write_time``).
    """
    if phase_time <= 0 or slots < 1:
        return math.nan
    return 1.0 - (busy / slots) / phase_time
