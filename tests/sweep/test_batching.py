"""Short tasks travel to the workers in batches (each dask task costs the 2-core machine a
few ms of scheduling): every task still yields its own result or error, the batches
shrink to single tasks as the work left runs out, and a sweep's data do not depend on
the batching."""

from dataclasses import dataclass

import numpy as np
import pytest
from distributed import Client, LocalCluster

from granflow_cli.sweep import executors
from granflow_cli.sweep.config import parse_config, with_overrides
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.executors import BATCH_SECONDS, DaskExecutor, batch_target
from granflow_cli.sweep.tasks import run_batch

from ..results import assert_same_bytes, data_of, map_config


@dataclass
class Tag:
    index: int
    cost: float
    kind: str = "toy"


def square(x):
    if x == 13:
        raise ValueError("thirteen")
    return x * x


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def _run(client, costs, monkeypatch, total=None):
    submitted = []
    real_submit = client.submit

    def submit(function, arg, **kwargs):
        submitted.append(len(arg) if function is run_batch else 1)
        return real_submit(function, arg, **kwargs)

    monkeypatch.setattr(client, "submit", submit)
    executor = DaskExecutor(client, window=3)
    items = [(Tag(i, c), square, i) for i, c in enumerate(costs)]
    total = sum(costs) if total is None else total
    out = {tag.index: (result, error) for tag, result, error in
           executor.results(iter(items), total_cost=total)}
    return out, submitted


def test_batch_target_is_bounded_and_shrinks_to_one_task_at_the_end():
    assert batch_target(100.0, 2) == BATCH_SECONDS
    assert batch_target(0.4, 2) == pytest.approx(0.05)
    assert batch_target(0.0, 2) == 0.0 and batch_target(-1.0, 2) == 0.0
    assert batch_target(1.0, 1) >= batch_target(1.0, 4)


def test_short_tasks_are_batched_and_each_yields_its_own_result(client, monkeypatch):
    out, submitted = _run(client, [0.01] * 40, monkeypatch)
    assert sorted(out) == list(range(40)) and sum(submitted) == 40
    for i, (result, error) in out.items():
        if i == 13:  # its batch-mates are not harmed by its error
            assert result is None and error == "ValueError: thirteen"
        else:
            assert error is None and result == i * i
    assert len(submitted) < 40 and max(submitted) > 1
    # at most BATCH_SECONDS of estimated work per batch; single tasks at the end
    assert max(submitted) * 0.01 <= BATCH_SECONDS + 0.01 and submitted[-1] == 1


def test_long_tasks_and_tasks_of_unknown_cost_go_alone(client, monkeypatch):
    _, submitted = _run(client, [2 * BATCH_SECONDS] * 6 + [0.0] * 6, monkeypatch)
    assert submitted == [1] * 12


def test_an_error_reads_the_same_batched_or_not(client, monkeypatch):
    batched, sizes = _run(client, [0.01] * 20, monkeypatch)
    alone, single = _run(client, [1.0] * 20, monkeypatch)
    assert max(sizes) > 1 and max(single) == 1
    assert batched == alone


POINTS = """\
[sweep]
theta = {start = 20.0, stop = 30.0, num = 12}
eta = [3.0, 7.0]
ratio = {start = -0.1, stop = -100.0, num = 5, spacing = "log"}
[grid]
n_y = 41
[phi_bvp]
[compute]
scheduler = "threads"
chunk_size = 10
"""


def test_batching_does_not_change_a_byte(tmp_path, monkeypatch):
    sizes = []
    real_submit = Client.submit

    def submit(self, function, arg, **kwargs):
        sizes.append(len(arg) if function is run_batch else 1)
        return real_submit(self, function, arg, **kwargs)

    monkeypatch.setattr(Client, "submit", submit)
    config = parse_config(POINTS, output_path=tmp_path / "batched.nc")
    run_sweep(config)
    assert sizes and max(sizes) > 1
    monkeypatch.setattr(executors, "BATCH_SECONDS", 0.0)
    sizes.clear()
    run_sweep(with_overrides(config, output_path=tmp_path / "alone.nc"))
    assert sizes == [1] * 24
    batched, alone = (data_of(tmp_path / n, without_wall_time=True)
                      for n in ("batched.nc", "alone.nc"))
    assert_same_bytes(alone, batched)


MAP = map_config("{ start = 21.0, stop = 35.0, num = 5 }", "[0.01, 0.1, 1.0, 10.0]")


def test_blocks_of_numerical_solves_do_not_change_a_byte(tmp_path, monkeypatch):
    # A task of the fast solver solves a block of (theta, l*) entries, each on its own:
    # the file is the same, byte for byte, with one entry per task.
    from granflow_cli.sweep.kinds import phi_bvp
    from granflow_cli.sweep.plan import make_plan

    config = parse_config(MAP, output_path=tmp_path / "blocks.nc")
    plan = make_plan(config)
    sizes = {stop - start for start, stop in plan.ranges["phi_bvp"]}
    assert max(sizes) > 1 and plan.n_bvp_solves == 20
    run_sweep(config, keep_cache=True)
    # and again from the cache: every block's entries, their messages included
    stats = run_sweep(config, overwrite=True)
    assert stats.tasks_from_cache == len(plan.ranges["phi_bvp"]) and not stats.tasks_computed
    monkeypatch.setattr(phi_bvp, "MAX_BLOCK", 1)
    alone = with_overrides(config, output_path=tmp_path / "alone.nc")
    assert {stop - start for start, stop in make_plan(alone).ranges["phi_bvp"]} == {1}
    run_sweep(alone)
    blocks, single = (data_of(tmp_path / n, without_wall_time=True)
                      for n in ("blocks.nc", "alone.nc"))
    assert_same_bytes(single, blocks)
    for name in single.data_vars:
        assert blocks[name].attrs.get("messages") == single[name].attrs.get("messages"), name


def test_a_block_packs_each_entrys_dense_phi_and_unpacks_it_bit_for_bit():
    from granflow_cli.sweep.tasks import packed_dense, unpacked_dense

    rng = np.random.default_rng(3)

    def dense(m, ppoly=False):
        # the fast solver's nodes' values (m + 1, 6), or a PPoly's coefficients (4, m, 3)
        cubics = rng.normal(size=(4, m, 3) if ppoly else (m + 1, 6))
        return {"dense_cubics": cubics, "dense_t_nodes": rng.normal(size=m + 1),
                "dense_params": rng.normal(size=7)}

    entries = [dense(5), {}, dense(9, ppoly=True), dense(2), {}]
    back = unpacked_dense(packed_dense(entries), len(entries))
    assert [bool(b) for b in back] == [bool(e) for e in entries]
    for entry, again in zip(entries, back):
        for name, value in entry.items():
            assert again[name].shape == np.shape(value)
            assert np.asarray(again[name], float).tobytes() == \
                np.asarray(value, float).tobytes(), name
