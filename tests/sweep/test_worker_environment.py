"""The worker processes of a local cluster keep glibc's own malloc tuning unless the user
sets ``MALLOC_TRIM_THRESHOLD_``: dask's value made every solve fault its arrays' pages in
again (7-20 % more CPU)."""

import os

from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.executors import executor_for

CONFIG = "[sweep]\ntheta = [24.0]\n[compute]\nscheduler = \"processes\"\nworkers = 1\n"


def _workers_value(name):
    compute = parse_config(CONFIG).compute
    with executor_for(compute, n_tasks=2) as executor:
        # a lambda travels by value and reads the worker's own os.environ (the bound
        # method os.environ.get would carry this process's environment with it)
        return set(executor.client.run(lambda: os.environ.get(name)).values())


def test_local_workers_keep_glibcs_malloc_thresholds(monkeypatch):
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    assert _workers_value("MALLOC_TRIM_THRESHOLD_") == {None}


def test_a_users_own_malloc_setting_reaches_the_workers(monkeypatch):
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "1048576")
    assert _workers_value("MALLOC_TRIM_THRESHOLD_") == {"1048576"}
