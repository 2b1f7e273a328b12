"""run_sweep: numerical phi values, task errors, cache and resume, interruption, shards,
dask-jobqueue configuration."""

import re
import signal
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from granflow_cli.bvp import implied_depth, solve_phi
from granflow_cli.io.reader import task_errors
from granflow_cli.model import closures
from granflow_cli.model.status import Status
from granflow_cli.sweep import execute, executors, tasks
from granflow_cli.sweep.interrupts import Interrupts
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import SweepInterrupted, run_sweep

from ..results import data_of

REPO = Path(__file__).resolve().parents[2]

POINTS = """
[sweep]
theta = [15.0, 25.0, 28.0]
eta = [3.0, 7.3]
ratio = [-0.5, -1.0, -10.0, -100.0]
[grid]
n_y = 11
[compute]
scheduler = "synchronous"
chunk_size = 5
"""


def config_at(tmp_path, text, name="out.nc"):
    """``text`` writing to ``tmp_path/name``, given as -o would (the TOML text stays ``text``,
    so that runs into different files have the same config attribute)."""
    return parse_config(text, source="t.toml", output_path=tmp_path / name)


def test_numerical_phi_equals_solve_phi_and_theta_15_is_flagged(tmp_path):
    text = """
    [sweep]
    theta = [15.0, 25.0]
    [grid]
    n_y = 41
    [phi_bvp]
    [material]
    alpha_pa = 50.0
    rho_s = 2500.0
    [compute]
    scheduler = "synchronous"
    """.replace("    ", "")
    config = config_at(tmp_path, text)
    assert "depth" in config.output.variables
    stats = run_sweep(config)
    assert stats.bvp_solves == 1 and stats.n_points == 0
    y = np.linspace(0.0, 1.0, 41)
    direct = solve_phi(closures.phi_max(25.0), closures.phi_bar(25.0), 0.01, y=y)
    assert direct.status == Status.VALID
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        np.testing.assert_array_equal(ds.phi_bvp.sel(theta=25.0).values, direct.phi)
        assert float(ds.alpha_star.sel(theta=25.0)) == direct.alpha_star
        assert float(ds.phi_l2_error.sel(theta=25.0)) == direct.l2_error
        assert int(ds.phi_bvp_n_nodes.sel(theta=25.0)) == direct.n_nodes
        assert float(ds.depth.sel(theta=25.0)) == implied_depth(direct.alpha_star, 50.0,
                                                                2500.0, 9.81, 25.0)
        assert ds.phi_bvp_status.values.tolist() == [Status.NO_COMPRESSIBLE_SOLUTION, Status.VALID]
        assert np.isnan(ds.phi_bvp.sel(theta=15.0).values).all()
        assert int(ds.phi_bvp_n_nodes.sel(theta=15.0)) == 0
        lines = ds.phi_bvp_status.attrs["messages"].split("\n")
        assert lines[0].startswith("theta = 15: ") and "phi_bar >= phi_max" in lines[0]


def test_a_raising_task_becomes_task_error_points(tmp_path, monkeypatch):
    real = tasks.solve_point_chunk

    def fails_on_second_chunk(inputs):
        if inputs["start"] == 5:
            raise RuntimeError("injected failure")
        return real(inputs)

    monkeypatch.setattr(tasks, "solve_point_chunk", fails_on_second_chunk)
    stats = run_sweep(config_at(tmp_path, POINTS))
    assert stats.task_errors == 1 and stats.cache_kept  # kept: a rerun redoes only the failure
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        flat = ds.status.values.ravel()
        assert (flat[5:10] == Status.TASK_ERROR).all()
        assert (flat[:5] != Status.TASK_ERROR).all() and (flat[10:] != Status.TASK_ERROR).all()
        assert np.isnan(ds.C.values.ravel()[5:10]).all()
        assert ds.task_error_first_point.values.tolist() == [5]
        assert ds.task_error_last_point.values.tolist() == [9]
        # one text policy: the error is a line of task_error_kind's messages attribute,
        # not a string variable (cdo skips those, CF checkers flag them)
        assert not [n for n in ds.variables if ds[n].dtype.kind in "OUS"]
        assert ds.task_error_kind.attrs["flag_meanings"].split()[int(ds.task_error_kind[0])] \
            == "points"
        (line,) = ds.task_error_kind.attrs["messages"].split("\n")
        assert line.startswith("task_error = 0: RuntimeError: injected failure")
        assert task_errors(ds)[0][0] == "points" and task_errors(ds)[0][1:3] == (5, 9)
        assert ds.attrs["run_task_errors"] == 1
    # the rerun computes the failed chunk only and gives a complete file
    monkeypatch.setattr(tasks, "solve_point_chunk", real)
    again = run_sweep(config_at(tmp_path, POINTS), overwrite=True)
    assert again.tasks_computed == 1 and again.task_errors == 0
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert not (ds.status.values == Status.TASK_ERROR).any() and "task_error" not in ds.dims


def test_a_raising_task_under_dask_threads(tmp_path, monkeypatch):
    real = tasks.solve_point_chunk

    def fails(inputs):
        if inputs["start"] == 0:
            raise ValueError("boom")
        return real(inputs)

    monkeypatch.setattr(tasks, "solve_point_chunk", fails)
    text = POINTS.replace('"synchronous"', '"threads"\nworkers = 2')
    stats = run_sweep(config_at(tmp_path, text))
    assert stats.task_errors == 1 and stats.tasks_computed == 5
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert (ds.status.values.ravel()[:5] == Status.TASK_ERROR).all()
        assert "ValueError: boom" in task_errors(ds)[0][4]


def test_resume_computes_only_missing_chunks_and_gives_the_same_data(tmp_path):
    reference = run_sweep(config_at(tmp_path, POINTS, "ref.nc"))
    # (the data and the attributes other than history and run_* must match)
    assert reference.tasks_computed == 5 and not (tmp_path / "ref.nc.cache").exists()
    first = run_sweep(config_at(tmp_path, POINTS), keep_cache=True)
    entries = sorted((tmp_path / "out.nc.cache").glob("points-*.npz"))
    assert len(entries) == 5 and first.cache_kept
    (tmp_path / "out.nc").unlink()
    entries[0].unlink()
    entries[3].unlink()
    resumed = run_sweep(config_at(tmp_path, POINTS))
    assert resumed.tasks_computed == 2 and resumed.tasks_from_cache == 3
    xr.testing.assert_identical(data_of(tmp_path / "ref.nc"), data_of(tmp_path / "out.nc"))
    assert not (tmp_path / "out.nc.cache").exists()  # a clean run removes its cache


def test_a_changed_config_recomputes_only_what_it_changes(tmp_path):
    run_sweep(config_at(tmp_path, POINTS), keep_cache=True)
    # one more theta at the end: the chunks of the first 3 thetas (0..23) keep their keys
    more = POINTS.replace("28.0]", "28.0, 30.0]")
    stats = run_sweep(config_at(tmp_path, more), overwrite=True, keep_cache=True)
    assert stats.tasks_from_cache == 4  # chunks [0,5) .. [15,20); [20,25) now has a new point
    assert stats.tasks_computed == 3


def test_no_resume_recomputes_everything(tmp_path):
    run_sweep(config_at(tmp_path, POINTS), keep_cache=True)
    stats = run_sweep(config_at(tmp_path, POINTS), overwrite=True, resume=False)
    assert stats.tasks_from_cache == 0 and stats.tasks_computed == 5


def test_interrupt_keeps_finished_chunks_and_the_old_output(tmp_path, monkeypatch):
    (tmp_path / "out.nc").write_bytes(b"previous")
    real = tasks.solve_point_chunk

    def interrupted_at_third(inputs):
        if inputs["start"] == 10:
            raise KeyboardInterrupt
        return real(inputs)

    monkeypatch.setattr(tasks, "solve_point_chunk", interrupted_at_third)
    with pytest.raises(SweepInterrupted, match="rerun the same command"):
        run_sweep(config_at(tmp_path, POINTS), overwrite=True)
    assert (tmp_path / "out.nc").read_bytes() == b"previous"
    assert not (tmp_path / ".out.nc.partial").exists()
    assert len(list((tmp_path / "out.nc.cache").glob("points-*.npz"))) == 2
    monkeypatch.setattr(tasks, "solve_point_chunk", real)
    stats = run_sweep(config_at(tmp_path, POINTS), overwrite=True)
    assert stats.tasks_from_cache == 2 and stats.tasks_computed == 3


def test_shards_cover_the_sweep_once(tmp_path):
    full_path = tmp_path / "full.nc"
    run_sweep(config_at(tmp_path, POINTS, "full.nc"))
    with xr.open_dataset(full_path) as full:
        full = full.load()
    seen = np.zeros(full.status.shape, dtype=int)
    for k in (1, 2):
        stats = run_sweep(config_at(tmp_path, POINTS, f"part{k}.nc"), shard=(k, 2))
        assert stats.n_tasks == (3 if k == 1 else 2)
        with xr.open_dataset(tmp_path / f"part{k}.nc") as part:
            assert part.attrs["shard"] == f"{k}/2"
            mine = part.status.values != Status.NOT_COMPUTED
            seen += mine
            np.testing.assert_array_equal(part.status.values[mine], full.status.values[mine])
            np.testing.assert_array_equal(part.u.values[mine], full.u.values[mine])
            assert np.isnan(part.C.values[~mine]).all()
            np.testing.assert_array_equal(part.phi.values, full.phi.values)
    assert (seen == 1).all()


@pytest.mark.parametrize("scheduler, directive", [("slurm", "#SBATCH"), ("pbs", "#PBS")])
def test_batch_cluster_is_configured_from_compute(scheduler, directive):
    text = f"""
    [sweep]
    y_m = 0.9
    eta = 3.0
    ratio = -1.0
    [compute]
    scheduler = "{scheduler}"
    cores = 4
    memory = "8GB"
    walltime = "01:30:00"
    queue = "short"
    account = "granular"
    workers = 2
    jobs = 3
    """.replace("    ", "")
    compute = parse_config(text).compute
    cluster = executors.make_cluster(compute)  # configured, never scaled: nothing submitted
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert directive in script and "short" in script and "granular" in script
    assert "01:30:00" in script and "--nworkers 2" in script and "--nthreads 2" in script
    assert compute.jobs == 3


def test_a_signal_inside_a_write_interrupts_when_the_write_ends():
    interrupts = Interrupts((signal.SIGUSR1,))
    previous = signal.getsignal(signal.SIGUSR1)
    steps = []
    with interrupts:
        with pytest.raises(KeyboardInterrupt):
            with interrupts.deferred():
                signal.raise_signal(signal.SIGUSR1)  # the handler runs before this returns
                steps.append("the write went on to its end")
            steps.append("never reached")
        with pytest.raises(KeyboardInterrupt):  # outside a write: at once
            signal.raise_signal(signal.SIGUSR1)
    assert steps == ["the write went on to its end"]
    assert signal.getsignal(signal.SIGUSR1) is previous


def test_a_swallowed_keyboard_interrupt_is_still_acted_on():
    interrupts = Interrupts((signal.SIGUSR1,))
    with interrupts:
        interrupts.check()  # nothing received: no-op
        try:
            signal.raise_signal(signal.SIGUSR1)
        except KeyboardInterrupt:
            pass  # what netCDF4 1.7.5 can do to it inside a write
        with pytest.raises(KeyboardInterrupt):
            interrupts.check()


def test_sigint_during_a_netcdf_write_that_swallows_it_still_interrupts(tmp_path, monkeypatch):
    from granflow_cli.io import writer as writer_module

    (tmp_path / "out.nc").write_bytes(b"previous")
    real = writer_module.ResultWriter.write_range

    def write_points(self, name, start, stop, data):
        if name == "C" and start == 10:
            try:
                signal.raise_signal(signal.SIGINT)  # Ctrl-C inside the third chunk's write
            except KeyboardInterrupt:
                pass  # lost in netCDF4, as measured with netCDF4 1.7.5
        return real(self, name, start, stop, data)

    monkeypatch.setattr(writer_module.ResultWriter, "write_range", write_points)
    with pytest.raises(SweepInterrupted, match="rerun the same command"):
        run_sweep(config_at(tmp_path, POINTS), overwrite=True)
    assert (tmp_path / "out.nc").read_bytes() == b"previous"
    assert not (tmp_path / ".out.nc.partial").exists()
    # the third chunk was cached before its write: the rerun computes the last two only
    assert len(list((tmp_path / "out.nc.cache").glob("points-*.npz"))) == 3
    monkeypatch.setattr(writer_module.ResultWriter, "write_range", real)
    stats = run_sweep(config_at(tmp_path, POINTS), overwrite=True)
    assert stats.tasks_from_cache == 3 and stats.tasks_computed == 2


EDGE = """
[sweep]
theta = {start = 20.0, stop = 32.0, num = 50}
eta = [3.0, 5.0, 7.3]
ratio = {start = -0.1, stop = -1000.0, num = 10, spacing = "log"}
[grid]
n_y = 201
[compute]
scheduler = "SCHEDULER"
[output]
variables = ["C", "status", "u", "u_normalized"]
formats = ["netcdf", "hdf5"]
compression = "shuffle+zlib1"
"""


@pytest.mark.parametrize("scheduler", ["synchronous", "threads"])
def test_profiles_compressed_in_the_tasks_read_back_as_computed(tmp_path, scheduler,
                                                               monkeypatch):
    """u and u_normalized: chunks compressed by the tasks (shuffle + deflate, the file's
    own filters), the edge chunk of the theta axis padded; both engines read the values
    the tasks computed, uncompressed, exactly."""
    import h5py

    from granflow_cli.sweep.plan import make_plan, unit_inputs

    config = config_at(tmp_path, EDGE.replace("SCHEDULER", scheduler))
    plan = make_plan(config)
    storage = plan.schema.variable("u").chunks
    assert storage[0] > 1 and 50 % storage[0]  # chunks along theta, the last one cut
    seen = []
    real = execute.ResultWriter.write_chunks

    def write_chunks(self, name, chunks):
        seen.append(name)
        return real(self, name, chunks)

    monkeypatch.setattr(execute.ResultWriter, "write_chunks", write_chunks)
    run_sweep(config, keep_cache=True)
    assert set(seen) == {"u", "u_normalized"} and len(seen) == 2 * len(plan.chunks)

    expected = {"u": [], "u_normalized": []}
    for index in range(len(plan.chunks)):
        out = tasks.solve_point_chunk(unit_inputs(plan, "points", index))
        for name in expected:
            expected[name].append(out[name])
    shape = plan.point_shape + (201,)
    expected = {k: np.concatenate(v).reshape(shape) for k, v in expected.items()}
    assert np.isfinite(expected["u"]).any()

    path = tmp_path / "out.nc"
    with h5py.File(path, "r") as f:
        for name in expected:
            dset = f[name]
            assert dset.compression == "gzip" and dset.shuffle and dset.compression_opts == 1
            plist = dset.id.get_create_plist()
            assert [plist.get_filter(i)[0] for i in range(plist.get_nfilters())] == \
                [h5py.h5z.FILTER_SHUFFLE, h5py.h5z.FILTER_DEFLATE]
            assert dset.id.get_num_chunks() == -(-50 // storage[0])
            np.testing.assert_array_equal(dset[...], expected[name])
    for file, engine in [(path, "netcdf4"), (path, "h5netcdf"),
                         (tmp_path / "out.h5", "netcdf4"), (tmp_path / "out.h5", "h5netcdf")]:
        with xr.open_dataset(file, engine=engine) as ds:
            for name in expected:
                np.testing.assert_array_equal(ds[name].values, expected[name])
            assert ds["u"].dims == plan.point_dims + ("y",)
    # a resume copies the cached chunk bytes into the file as they are (never
    # decoded and encoded again): same values
    seen.clear()
    first = data_of(path)
    stats = run_sweep(config, overwrite=True)
    assert stats.tasks_from_cache == len(plan.chunks) and stats.tasks_computed == 0
    assert len(seen) == 2 * len(plan.chunks)
    xr.testing.assert_identical(data_of(path), first)


def test_references_point_to_the_paper_and_the_project_docs(tmp_path):
    text = """
    [sweep]
    theta = 25.0
    eta = 3.0
    ratio = -1.0
    [grid]
    n_y = 11
    [phi_bvp]
    [compute]
    scheduler = "synchronous"
    """.replace("    ", "")
    run_sweep(config_at(tmp_path, text))
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        references = ds.attrs["references"]
        assert "docs/model.md" in references and "docs/bvp.md" in references
        assert "Compressibility and nonlocality on inclined surfaces" in references
        assert "docs/model.md" in ds.attrs["velocity_solver"]
        # every document an attribute cites is a file of the repository
        texts = [str(v) for v in ds.attrs.values()] + [
            str(v) for name in ds.variables for v in ds[name].attrs.values()]
        cited = {m for t in texts for m in re.findall(r"[\w./-]+\.md\b", t)}
        assert cited and all((REPO / m).is_file() for m in cited), cited


def test_a_kept_cache_serves_a_changed_config_and_stays_within_its_limit(tmp_path):
    """[output] cache = "keep": after a clean run the cache stays, so a config with one
    more theta computes that theta's chunk only; cache_limit drops the oldest entries."""
    base = ("[sweep]\ntheta = [22.0, 25.0]\neta = [3.0, 7.3]\nratio = [-0.1, -1.0]\n"
            "[grid]\nn_y = 11\n[compute]\nscheduler = \"synchronous\"\nchunk_size = 4\n"
            "[output]\ncache = \"keep\"\n")
    first = run_sweep(config_at(tmp_path, base))
    assert first.cache_kept and first.tasks_computed == 2
    more = base.replace("[22.0, 25.0]", "[22.0, 25.0, 28.0]")
    second = run_sweep(config_at(tmp_path, more), overwrite=True)
    assert (second.tasks_from_cache, second.tasks_computed) == (2, 1)
    from granflow_cli.io.cache import ChunkCache, cache_dir_for

    cache = ChunkCache(cache_dir_for(tmp_path / "out.nc"))
    one = max(cache.entry_size(p) for p in cache.entries())
    limited = more + f"cache_limit = {2 * one}\n"
    run_sweep(config_at(tmp_path, limited), overwrite=True)
    assert len(cache.entries()) == 2 and cache.nbytes() <= 2 * one
