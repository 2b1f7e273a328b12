"""Why a point is not_resolved, in the file: a line of the ``messages`` attribute of
``status`` per point with a reason, named by its coordinates; the same after a resume,
over merged shards and on every scheduler; read back by reader.messages, ncdump, h5py."""

import shutil
import subprocess

import h5py
import numpy as np
import pytest
import xarray as xr

import granflow_cli as gf
from granflow_cli.io.merge import merge_parts
from granflow_cli.io.reader import messages
from granflow_cli.model.accuracy import REFERENCE_C_MAX, resolve_points
from granflow_cli.model.status import Status
from granflow_cli.sweep import tasks
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import SweepInterrupted, run_sweep

from ..results import assert_same_bytes, data_of

#: eta L just below pi at y_m = 0.9: C ~ 1257, above REFERENCE_C_MAX, where u is not
#: redone in mpmath; at rtol 1e-13 the float64 u's bound (its rounding) is above rtol.
#: At y_m = 0.85 the same eta has no root (another flag, without a reason).
ETA = np.pi * 0.97 / 0.1
Y_M, RATIO = [0.85, 0.9], [-1.0, -10.0, -100.0]
TEXT = f"""
[sweep]
y_m = {Y_M}
eta = [{ETA!r}, 7.3]
ratio = {RATIO}
[grid]
n_y = 21
[accuracy]
rtol = 1e-13
[compute]
scheduler = "synchronous"
chunk_size = 2
"""
#: The not_resolved points, flat indices in (y_m, eta, ratio): y_m 0.9, eta near pi/L.
REASON_POINTS = [6, 7, 8]


def direct_reasons(y):
    M, E, R = np.meshgrid(Y_M, [ETA, 7.3], RATIO, indexing="ij")
    return resolve_points(y, E.ravel(), M.ravel(), R.ravel(), -1.0, 1e-13)


def lines(ds):
    return ds.status.attrs["messages"].split("\n")


def test_a_not_resolved_point_keeps_value_and_bound_and_its_line_names_it(tmp_path):
    ds = gf.run(TEXT, output=tmp_path / "out.nc")
    status = ds.status.values.ravel()
    assert np.flatnonzero(status == Status.NOT_RESOLVED).tolist() == REASON_POINTS
    assert (status == Status.NO_ROOT).any() and (status == Status.VALID).any()
    at = ds.sel(y_m=0.9, eta=ETA)
    assert (at.C.values > REFERENCE_C_MAX).all()
    for name in ("C", "C_error_bound", "u", "u_error_bound"):
        assert np.isfinite(at[name].values).all(), name
    assert (at.u_error_bound.values > 1e-13).all()
    # the values and bounds kept are the solve's, and the reasons its own, in the order of
    # the flat index, each after the coordinates of its point
    direct = direct_reasons(ds.y.values)
    assert sorted(direct["reasons"]) == REASON_POINTS
    np.testing.assert_array_equal(ds.u_error_bound.values.ravel(), direct["u_error_bound"])
    np.testing.assert_array_equal(ds.C.values.ravel(), direct["C"])
    assert lines(ds) == [f"y_m = 0.9, eta = 30.47344874, ratio = {r:g}: {direct['reasons'][i]}"
                         for i, r in zip(REASON_POINTS, RATIO)]
    assert "C = 1256.66 is above 200" in lines(ds)[0] and "rtol = 1e-13" in lines(ds)[0]
    # read back over the flag's shape: the reason where one is, "" elsewhere
    read = messages(ds, "status")
    assert read.shape == ds.status.shape
    assert (read != "").ravel().tolist() == (status == Status.NOT_RESOLVED).tolist()
    assert [read.ravel()[i] for i in REASON_POINTS] == [direct["reasons"][i]
                                                       for i in REASON_POINTS]


def test_without_a_reason_status_has_no_messages(tmp_path):
    ds = gf.run(TEXT.replace("rtol = 1e-13", "rtol = 1e-6"), output=tmp_path / "out.nc")
    assert not (ds.status.values == Status.NOT_RESOLVED).any()
    assert "messages" not in ds.status.attrs and messages(ds, "status") is None


def test_a_resume_from_the_cache_writes_the_same_lines(tmp_path, monkeypatch):
    reference = gf.run(TEXT, output=tmp_path / "ref.nc")
    real = tasks.solve_point_chunk

    def interrupted_at_last(inputs):  # after the chunks of the reasons, [6, 8) and [8, 10)
        if inputs["start"] == 10:
            raise KeyboardInterrupt
        return real(inputs)

    monkeypatch.setattr(tasks, "solve_point_chunk", interrupted_at_last)
    with pytest.raises(SweepInterrupted):
        gf.run(TEXT, output=tmp_path / "out.nc")
    monkeypatch.setattr(tasks, "solve_point_chunk", real)
    resumed = gf.run(TEXT, output=tmp_path / "out.nc")
    assert (resumed.attrs["run_tasks_from_cache"], resumed.attrs["run_tasks_computed"]) == (5, 1)
    assert lines(resumed) == lines(reference)
    xr.testing.assert_identical(data_of(tmp_path / "ref.nc"), data_of(tmp_path / "out.nc"))


@pytest.mark.parametrize("chunk_size, parts_with_reasons", [(2, 2), (3, 1)])
def test_merged_shards_have_the_lines_of_one_run(tmp_path, chunk_size, parts_with_reasons):
    # ranges dealt to the shards in turn: chunks of 2 put reasons in both shards, chunks
    # of 3 all of them in the first (the second has no attribute)
    text = TEXT.replace("chunk_size = 2", f"chunk_size = {chunk_size}")

    def config(path):
        return parse_config(text, source="t.toml", output_path=path)

    run_sweep(config(tmp_path / "full.nc"))
    with xr.open_dataset(tmp_path / "full.nc") as full:
        full = full.load()
    parts = [tmp_path / f"p{k}.nc" for k in (1, 2)]
    seen = []
    for k, path in enumerate(parts, 1):
        run_sweep(config(path), shard=(k, 2))
        with xr.open_dataset(path) as part:
            if "messages" in part.status.attrs:
                seen.append(lines(part))
    assert len(seen) == parts_with_reasons
    assert sorted(line for part in seen for line in part) == sorted(lines(full))
    for order in (parts, parts[::-1]):
        merge_parts(order, [("netcdf", tmp_path / "m.nc")])
        with xr.open_dataset(tmp_path / "m.nc") as merged:
            assert lines(merged) == lines(full)
        xr.testing.assert_identical(data_of(tmp_path / "full.nc", without_wall_time=True),
                                    data_of(tmp_path / "m.nc", without_wall_time=True))
        (tmp_path / "m.nc").unlink()


def test_h5py_and_ncdump_read_the_lines(tmp_path):
    ds = gf.run(TEXT, output=tmp_path / "out.nc", formats=["netcdf", "hdf5"])
    with h5py.File(tmp_path / "out.h5", "r") as f:
        text = f["status"].attrs["messages"]
    assert (text.decode() if isinstance(text, bytes) else str(text)).split("\n") == lines(ds)
    if shutil.which("ncdump") is None:
        pytest.skip("ncdump (netcdf-bin) not installed")
    out = subprocess.run(["ncdump", "-h", str(tmp_path / "out.nc")], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert 'status:messages = "y_m = 0.9, eta = 30.47344874, ratio = -1: u' in out
    assert out.count("\\ny_m = 0.9, eta = 30.47344874, ratio = -10: u") == 1


def test_schedulers_write_the_same_lines_and_values(tmp_path):
    reference = gf.run(TEXT, output=tmp_path / "sync.nc")
    for scheduler in ("threads", "processes"):
        other = gf.run(TEXT, output=tmp_path / f"{scheduler}.nc", scheduler=scheduler,
                       workers=2)
        assert other.attrs["run_scheduler"] == scheduler
        assert lines(other) == lines(reference), scheduler
        assert_same_bytes(reference, other, scheduler)
