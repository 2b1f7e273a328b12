"""What keeps the memory of a sweep independent of its size, checked without
timing: the executor keeps a bounded window of tasks in flight and pulls no task ahead of
it; a task's result is bounded whatever the sweep; the plan of a huge sweep holds no
per-point arrays; the writer's chunk caches are bounded."""

import math
import tracemalloc

import pytest
from distributed import Client, LocalCluster

from granflow_cli.io import writer as writer_module
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import output_targets, run_sweep
from granflow_cli.sweep.executors import DaskExecutor
from granflow_cli.sweep.kinds.chunks import MAX_CHUNK_BYTES, MAX_CHUNK_POINTS
from granflow_cli.sweep.plan import make_plan, unit_inputs


def sweep_text(n_theta, n_eta=100, n_ratio=100, n_y=201):
    return f"""
[sweep]
theta = {{start = 20.0, stop = 32.0, num = {n_theta}}}
eta = {{start = 2.0, stop = 10.0, num = {n_eta}}}
ratio = {{start = -0.1, stop = -1000.0, num = {n_ratio}, spacing = "log"}}
[grid]
n_y = {n_y}
"""


def square(x):
    return x * x


def test_the_executor_keeps_at_most_a_window_of_tasks_in_flight():
    pulled = []

    def items():
        for i in range(40):
            pulled.append(i)
            yield ("points", i, None), square, i

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        executor = DaskExecutor(client, window=3)
        seen, in_flight = [], []
        for tag, result, error in executor.results(items()):
            assert error is None and result == tag[1] ** 2
            seen.append(tag[1])
            in_flight.append(len(pulled) - (len(seen) - 1))  # pulled, not yet handed over
        assert sorted(seen) == list(range(40))
        assert max(in_flight) <= 3  # never more than the window, whatever the sweep's size
        assert executor.window == 3 and DaskExecutor(client).window == max(4, 2 * 2)


@pytest.mark.parametrize("n_theta", [10, 1000, 10_000])  # 1e5 .. 1e8 points
def test_a_task_result_is_bounded_whatever_the_size(n_theta):
    plan = make_plan(parse_config(sweep_text(n_theta)))
    per_point = 64 + 2 * 8 * 201  # C, flags, ... and u, u_normalized
    assert plan.chunk_size <= MAX_CHUNK_POINTS
    assert plan.chunk_size * per_point <= MAX_CHUNK_BYTES
    assert len(plan.chunks) == math.ceil(plan.n_points / plan.chunk_size)


def test_the_chunk_size_does_not_depend_on_the_number_of_points():
    plans = [make_plan(parse_config(sweep_text(n_theta))) for n_theta in (1, 10, 1000, 10_000)]
    assert [p.n_points for p in plans] == [10**4, 10**5, 10**7, 10**8]
    assert len({p.chunk_size for p in plans}) == 1  # what is in flight: the same at any size
    assert len({p.schema.variable("u").chunks for p in plans}) == 1


def test_the_plan_of_1e8_points_holds_no_per_point_arrays():
    config = parse_config(sweep_text(10_000))
    tracemalloc.start()
    try:
        plan = make_plan(config)
        inputs = unit_inputs(plan, "points", len(plan.chunks) - 1)  # built on demand, one chunk
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert plan.n_points == 10**8
    # 1e8 points: one per-point float64 array would be 800 MB; the plan is its chunk table
    # (ranges) and the axes.
    assert peak < 32 << 20, peak
    assert len(inputs["ratio"]) == plan.chunks[-1][1] - plan.chunks[-1][0]


def test_writer_chunk_caches_are_bounded(tmp_path, monkeypatch):
    config = parse_config(sweep_text(2, n_eta=3, n_ratio=10, n_y=21) +
                          '[compute]\nscheduler = "synchronous"\n[output]\n'
                          'formats = ["netcdf", "hdf5"]\n', output_path=tmp_path / "o.nc")
    opened = []
    real = writer_module._Sink

    class Recording(real):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            opened.append(self)

        def create(self, *args, **kwargs):
            var = super().create(*args, **kwargs)
            if var.chunking() != "contiguous":
                opened.append(var.get_var_chunk_cache()[0])
            return var

    monkeypatch.setattr(writer_module, "_Sink", Recording)
    run_sweep(config)
    sinks = [o for o in opened if isinstance(o, Recording)]
    caches = [o for o in opened if not isinstance(o, Recording)]
    assert len(sinks) == 1 and len(output_targets(config)) == 2  # one file written, one copy
    assert caches and max(caches) <= writer_module.CHUNK_CACHE_BYTES


def test_finished_tasks_inputs_are_not_kept_by_dask(tmp_path, monkeypatch):
    # distributed's logs of recent messages keep the messages, and a task's message holds
    # its inputs: with dask's default (1000) every input of a sweep of up to 1000 tasks
    # stayed alive, and a threads sweep's memory grew with its size.
    import weakref

    from granflow_cli.sweep import execute, executors
    from granflow_cli.sweep.executors import LOW_LEVEL_LOG_LENGTH
    from granflow_cli.sweep.kinds.points import Points

    n_tasks = 80
    text = (f"[sweep]\ntheta = {{start = 22.0, stop = 30.0, num = {n_tasks}}}\neta = 3.0\n"
            f"ratio = [-1.0, -10.0]\n[grid]\nn_y = 11\n[compute]\nscheduler = \"threads\"\n"
            f"chunk_size = 2\n[output]\npath = \"{tmp_path / 'o.nc'}\"\n")
    inputs, alive = [], []
    real_inputs, real_handle = Points.inputs, execute._handle

    def tracked_inputs(self, *args):
        out = real_inputs(self, *args)
        inputs.append(weakref.ref(out["ratio"]))  # an array of the task's own
        return out

    def handle(*args, **kwargs):
        real_handle(*args, **kwargs)
        alive.append(sum(ref() is not None for ref in inputs))

    monkeypatch.setattr(Points, "inputs", tracked_inputs)
    monkeypatch.setattr(execute, "_handle", handle)
    # one task per message: batches of short tasks would hide the log's length
    monkeypatch.setattr(executors, "BATCH_SECONDS", 0.0)
    stats = run_sweep(parse_config(text))
    assert stats.tasks_computed == n_tasks == len(inputs)
    # The window in flight (4) and the two logs of recent messages that carry a task's
    # inputs in this process (client -> scheduler, scheduler -> worker; 20 each), not
    # every finished task: measured 12-13 alive at 5 messages a log, 39-43 at 20, 70 at 40.
    assert LOW_LEVEL_LOG_LENGTH <= 20 and max(alive) <= 4 + 2 * LOW_LEVEL_LOG_LENGTH


@pytest.mark.parametrize("shard", [None, (1, 2)])
def test_large_float_variables_of_small_kinds_are_not_held_and_read_the_same(
        tmp_path, monkeypatch, shard):
    # The asymptotic phi (theta, y) grows with the inclinations: held until the end it was
    # 4.6 MiB of a 3e6-point sweep's peak.  Not held, it goes to the writer range by range;
    # a shard's file still reads NaN where another shard computes.
    from granflow_cli.sweep import results

    from ..results import assert_same_bytes, data_of

    text = sweep_text(6, n_eta=2, n_ratio=3, n_y=21) + "[phi_bvp]\nl = 1.0\n"
    held = []
    real_init = results.SmallKindsBuffer.__init__

    def init(self, *args):
        real_init(self, *args)
        held.append(set(self.arrays))

    monkeypatch.setattr(results.SmallKindsBuffer, "__init__", init)
    run_sweep(parse_config(text, output_path=tmp_path / "held.nc"), shard=shard)
    monkeypatch.setattr(results, "HELD_BYTES_MAX", 0)
    run_sweep(parse_config(text, output_path=tmp_path / "through.nc"), shard=shard)
    assert {"phi", "phi_bvp"} <= held[0] - held[1]
    held_ds, through = (data_of(tmp_path / n, without_wall_time=True)
                        for n in ("held.nc", "through.nc"))
    assert_same_bytes(through, held_ds)
