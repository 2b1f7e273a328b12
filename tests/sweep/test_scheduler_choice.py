"""Without a chosen scheduler, a sweep runs where its kind of work runs fastest: threads
for numpy (which releases the GIL), processes or this process for the numerical solves
(which hold it)."""

from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.executors import (PROCESSES_ABOVE_SECONDS, SYNCHRONOUS_BELOW_SECONDS,
                                          scheduler_for)
from granflow_cli.sweep.plan import make_plan

MAP = """
[sweep]
theta = {start = 21.0, stop = 35.0, num = 12}
l = {start = 0.01, stop = 10.0, num = 8, spacing = "log"}
[material]
mu_s = 0.38
[velocity]
model = "full"
[phi_bvp]
solver = "scipy"
"""
PHI = "[sweep]\ntheta = [22.0, 25.0, 28.0]\n[phi_bvp]\nsolver = \"scipy\"\n"
POINTS = "[sweep]\ntheta = [22.0, 25.0]\neta = [3.0, 7.3]\nratio = [-1.0, -10.0]\n" \
    "[compute]\nchunk_size = 2\n"


def _choice(text):
    config = parse_config(text)
    return scheduler_for(config.compute, make_plan(config))


def test_many_numerical_solves_run_on_processes():
    plan = make_plan(parse_config(MAP))
    assert plan.gil_seconds() > PROCESSES_ABOVE_SECONDS
    scheduler, why = _choice(MAP)
    assert scheduler == "processes" and "holds the GIL" in why


def test_a_few_numerical_solves_alone_run_in_this_process():
    plan = make_plan(parse_config(PHI))
    assert 0 < plan.gil_seconds() < PROCESSES_ABOVE_SECONDS
    scheduler, why = _choice(PHI)
    assert scheduler == "synchronous" and "hold the GIL" in why


def test_numpy_work_stays_on_threads_and_a_few_solves_with_it_too():
    assert _choice(POINTS) == ("threads", "")
    assert make_plan(parse_config(POINTS)).gil_seconds() == 0
    mixed = POINTS.replace("[compute]", "[phi_bvp]\n[compute]")
    assert _choice(mixed) == ("threads", "")  # the points are numpy work


def test_a_chosen_scheduler_is_kept():
    for scheduler in ("threads", "processes"):
        assert _choice(MAP + f'[compute]\nscheduler = "{scheduler}"\n') == (scheduler, "")


def test_a_large_map_of_fast_solves_runs_on_processes():
    # the compiled kernels release the GIL, but the Python around them holds it for a
    # share of each solve: a map of ~20 s of them runs on processes
    config = parse_config(MAP.replace('solver = "scipy"\n', "")
                          .replace("num = 12", "num = 60").replace("num = 8", "num = 100"))
    plan = make_plan(config)
    assert 0 < plan.gil_seconds() < 0.5 * plan.seconds()
    assert plan.gil_seconds() > PROCESSES_ABOVE_SECONDS
    scheduler, why = scheduler_for(config.compute, plan)
    assert scheduler == "processes" and "holds the GIL" in why


def test_a_middling_map_of_fast_solves_stays_on_threads():
    # more than the synchronous threshold, too little GIL-bound time for processes
    config = parse_config(MAP.replace('solver = "scipy"\n', "")
                          .replace("num = 12", "num = 40").replace("num = 8", "num = 50"))
    plan = make_plan(config)
    assert plan.seconds() > SYNCHRONOUS_BELOW_SECONDS
    assert plan.gil_seconds() < PROCESSES_ABOVE_SECONDS
    assert scheduler_for(config.compute, plan) == ("threads", "")


def test_a_short_sweep_of_fast_numerical_solves_runs_in_this_process():
    # a few seconds of compiled solves do not pay back the threads' start-up
    config = parse_config(MAP.replace('solver = "scipy"\n', ""))
    plan = make_plan(config)
    assert 0 < plan.seconds() < SYNCHRONOUS_BELOW_SECONDS
    scheduler, why = scheduler_for(config.compute, plan)
    assert scheduler == "synchronous" and "start-up" in why
