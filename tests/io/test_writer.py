"""The streaming writer: identical NetCDF and HDF5, dimension scales, atomic publication."""

import fcntl
import os
import shutil
import subprocess
import threading
from dataclasses import replace

import h5py
import numpy as np
import pytest
import xarray as xr

from granflow_cli.io.schema import FileSchema, VariableSpec, flag_attrs, storage_chunks
from granflow_cli.io.writer import ResultWriter, partial_path, reopen
from granflow_cli.model.status import FLAG_MEANINGS, FLAG_VALUES


def small_schema():
    flags = flag_attrs(FLAG_VALUES, FLAG_MEANINGS)
    return FileSchema(
        dims={"theta": 2, "eta": 3, "ratio": 4, "y": 5},
        coords={"theta": np.array([20.0, 25.0]), "eta": np.array([3.0, 7.3, 9.0]),
                "ratio": np.array([-0.1, -1.0, -10.0, -100.0]), "y": np.linspace(0, 1, 5)},
        variables=(VariableSpec("phi", ("theta", "y")),
                   VariableSpec("phi_bvp_message", ("theta",), "str"),
                   VariableSpec("C", ("theta", "eta", "ratio")),
                   VariableSpec("u", ("theta", "eta", "ratio", "y")),
                   VariableSpec("status", ("theta", "eta", "ratio"), "i1", flags)),
        attrs={"Conventions": "CF-1.10", "title": "test", "config": "[sweep]\ntheta = 1\n"})


def write_small(tmp_path, formats=("netcdf", "hdf5")):
    targets = [(f, tmp_path / ("r.nc" if f == "netcdf" else "r.h5")) for f in formats]
    writer = ResultWriter(targets, small_schema(), point_dims=("theta", "eta", "ratio"))
    writer.write("phi", np.arange(10.0).reshape(2, 5))
    writer.write("phi_bvp_message", np.array(["converged", "ü: no solution"], dtype=object))
    values = np.arange(24.0)
    # two "chunks" that split rows: [0, 7) and [7, 24)
    for start, stop in ((7, 24), (0, 7)):
        writer.write_points("C", start, stop, values[start:stop])
        writer.write_points("u", start, stop, np.outer(values[start:stop], np.ones(5)))
        writer.write_points("status", start, stop, np.zeros(stop - start, np.int8))
    writer.set_attrs({"run_wall_time": 1.5})
    return writer


def test_netcdf_and_hdf5_open_to_identical_datasets(tmp_path):
    writer = write_small(tmp_path)
    paths = writer.publish()
    with xr.open_dataset(paths[0], engine="netcdf4") as a, \
            xr.open_dataset(paths[1], engine="h5netcdf") as b:
        a.load(), b.load()
        xr.testing.assert_identical(a, b)
        np.testing.assert_array_equal(a.C.values.ravel(), np.arange(24.0))
        np.testing.assert_array_equal(a.u.values[..., 3].ravel(), np.arange(24.0))
        assert a.status.dtype == np.int8
        np.testing.assert_array_equal(a.status.attrs["flag_values"], FLAG_VALUES)
        assert a.status.attrs["flag_meanings"].split()[2] == "no_compressible_solution"
        assert "units" not in a.status.attrs  # CF: flags have no units
        assert a.theta.attrs["units"] == "degree" and a.C.attrs["long_name"]
        assert list(a.phi_bvp_message.values) == ["converged", "ü: no solution"]
        assert a.attrs["run_wall_time"] == 1.5 and a.attrs["Conventions"] == "CF-1.10"
        assert a.C.encoding["zlib"] and a.C.encoding["shuffle"]


def test_plain_h5py_sees_dimension_scales(tmp_path):
    paths = write_small(tmp_path).publish()
    with h5py.File(paths[1], "r") as f:
        for axis in ("theta", "eta", "ratio", "y"):
            assert f[axis].is_scale
        dims = f["u"].dims
        assert [dims[i][0].name for i in range(4)] == ["/theta", "/eta", "/ratio", "/y"]
        np.testing.assert_array_equal(f["u"].dims[2][0][()], [-0.1, -1.0, -10.0, -100.0])
        assert f["u"].compression == "gzip"


@pytest.mark.skipif(shutil.which("ncdump") is None, reason="ncdump (netcdf-bin) not installed")
def test_ncdump_shows_flags_without_units(tmp_path):
    for path in write_small(tmp_path).publish():
        out = subprocess.run(["ncdump", "-h", str(path)], capture_output=True, text=True,
                             timeout=60, check=True).stdout
        assert "status:flag_meanings" in out and "status:units" not in out
        assert 'C:units = "1"' in out


def test_nothing_at_the_final_path_until_published(tmp_path):
    final = tmp_path / "r.nc"
    final.write_bytes(b"old")
    writer = write_small(tmp_path, formats=("netcdf",))
    assert final.read_bytes() == b"old" and partial_path(final).exists()
    writer.publish()
    assert final.read_bytes()[:4] == b"\x89HDF" and not partial_path(final).exists()


def test_abort_removes_the_partial_file_and_keeps_the_old_one(tmp_path):
    final = tmp_path / "r.nc"
    final.write_bytes(b"old")
    writer = write_small(tmp_path, formats=("netcdf",))
    writer.abort()
    assert final.read_bytes() == b"old" and not partial_path(final).exists()


def test_unwritten_floats_read_as_nan(tmp_path):
    writer = ResultWriter([("netcdf", tmp_path / "r.nc")], small_schema(),
                          point_dims=("theta", "eta", "ratio"))
    writer.write_points("C", 0, 3, np.ones(3))
    path = writer.publish()[0]
    with xr.open_dataset(path) as ds:
        assert np.isnan(ds.C.values.ravel()[3:]).all() and (ds.C.values.ravel()[:3] == 1).all()


@pytest.mark.parametrize("shape, itemsize, expected", [
    ((40, 30, 100, 201), 8, (1, 6, 100, 201)),
    ((3, 5), 8, (3, 5)),
    ((10,), 1, (10,)),
])
def test_storage_chunks_span_trailing_axes(shape, itemsize, expected):
    assert storage_chunks(shape, itemsize) == expected


def _opener(library, path):
    import netCDF4

    if library == "h5py":
        return lambda: h5py.File(path, "r+")
    return lambda: netCDF4.Dataset(path, "a")


@pytest.mark.parametrize("library", ["h5py", "netCDF4"])
def test_a_reopen_waits_for_a_child_that_holds_the_files_lock(tmp_path, library):
    # What CI met: a nanny restarting a killed worker forked while the file was open, and
    # the child still shared the closed handle (and its lock) when the writer reopened it.
    import netCDF4

    path = tmp_path / "f.nc"
    netCDF4.Dataset(path, "w").close()
    fd = os.open(path, os.O_RDWR)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    child = subprocess.Popen(["cat"], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                             pass_fds=(fd,))
    os.close(fd)
    try:
        open_file = _opener(library, path)
        with pytest.raises(OSError):
            open_file()
        threading.Timer(0.2, child.stdin.close).start()  # the child lets go
        reopen(open_file).close()
    finally:
        child.stdin.close()
        child.wait()


def test_a_reopen_gives_up_on_a_lock_that_stays_and_at_once_on_other_errors(tmp_path):
    import netCDF4

    path = tmp_path / "f.nc"
    netCDF4.Dataset(path, "w").close()
    with open(path, "rb") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        with pytest.raises(BlockingIOError):
            reopen(_opener("h5py", path), wait=0.1)
    with pytest.raises(FileNotFoundError):
        reopen(_opener("h5py", tmp_path / "missing.nc"), wait=1e6)


def test_held_ranges_are_written_whole_in_order_and_before_any_later_write(tmp_path,
                                                                           monkeypatch):
    # write_range holds numeric ranges and writes them as the fewest contiguous blocks:
    # out of order, with a gap, a later write() over part of them, and publish
    from granflow_cli.io import writer as writer_module

    calls = []
    real = writer_module.ResultWriter._write_range_now

    def counted(self, name, start, stop, data):
        calls.append((name, start, stop))
        return real(self, name, start, stop, data)

    monkeypatch.setattr(writer_module.ResultWriter, "_write_range_now", counted)
    writer = ResultWriter([("netcdf", tmp_path / "r.nc")], small_schema(),
                          point_dims=("theta", "eta", "ratio"))
    values = np.arange(24.0)
    for start, stop in ((12, 18), (0, 5), (5, 12), (20, 24)):  # 18..20 never written
        writer.write_range("C", start, stop, values[start:stop])
        writer.write_range("status", start, stop, np.full(stop - start, 2, np.int8))
    assert calls == []  # all held
    writer.write("status", np.int8(5), index=(0, 0, slice(0, 2)))  # over held entries
    assert calls == [("status", 0, 18), ("status", 20, 24)]
    writer.publish()
    assert calls[2:] == [("C", 0, 18), ("C", 20, 24)]
    with xr.open_dataset(tmp_path / "r.nc") as ds:
        c = ds.C.values.ravel()
        status = ds.status.values.ravel()
    expected = values.copy()
    expected[18:20] = np.nan
    np.testing.assert_array_equal(c, expected)
    assert status[:2].tolist() == [5, 5] and (status[2:18] == 2).all()
    assert (status[20:] == 2).all()


def test_a_range_is_written_once_its_variable_holds_enough(tmp_path, monkeypatch):
    # past PARTIAL_CHUNKS_BYTES, partly filled storage chunks are written too
    from granflow_cli.io import writer as writer_module

    monkeypatch.setattr(writer_module, "RANGE_BUFFER_BYTES", 8 * 10)
    monkeypatch.setattr(writer_module, "PARTIAL_CHUNKS_BYTES", 8 * 10)
    writer = ResultWriter([("netcdf", tmp_path / "r.nc")], small_schema(),
                          point_dims=("theta", "eta", "ratio"))
    writer.write_range("C", 0, 6, np.arange(6.0))
    assert writer._held["C"] == 48
    writer.write_range("C", 6, 12, np.arange(6.0, 12.0))  # 96 bytes: written
    assert "C" not in writer._ranges
    writer.abort()


def _writer_with_chunks_of_12(tmp_path):
    """A writer of small_schema() with C stored in chunks of 12 entries (one theta)."""
    schema = replace(small_schema(), variables=tuple(
        replace(v, chunks=(1, 3, 4)) if v.name == "C" else v for v in small_schema().variables))
    return ResultWriter([("netcdf", tmp_path / "r.nc")], schema,
                        point_dims=("theta", "eta", "ratio"))


def test_held_ranges_are_written_by_whole_storage_chunks(tmp_path, monkeypatch):
    # A partly written chunk is inflated and deflated again at every later write: below
    # PARTIAL_CHUNKS_BYTES, only the chunks the held ranges fill are written, and the
    # rest waits (the file is the same).
    import netCDF4

    from granflow_cli.io import writer as writer_module

    monkeypatch.setattr(writer_module, "RANGE_BUFFER_BYTES", 8 * 10)
    writer = _writer_with_chunks_of_12(tmp_path)
    assert writer._flat_chunk("C") == 12
    written = []
    real = writer._write_range_now

    def spy(name, start, stop, data):
        written.append((name, start, stop))
        real(name, start, stop, data)

    monkeypatch.setattr(writer, "_write_range_now", spy)
    values = np.arange(24.0)
    writer.write_range("C", 0, 6, values[0:6])
    writer.write_range("C", 6, 15, values[6:15])   # 120 bytes: chunk [0, 12) is full
    assert written == [("C", 0, 12)]
    assert [(a, b) for a, b, _ in writer._ranges["C"]] == [(12, 15)]
    writer.write_range("C", 15, 24, values[15:24])
    writer.publish()
    assert written == [("C", 0, 12), ("C", 12, 24)]  # each chunk once, whole
    with netCDF4.Dataset(tmp_path / "r.nc") as ds:
        assert np.array_equal(np.asarray(ds["C"][:]).ravel(), values)


@pytest.mark.parametrize("capped", [True, False])
def test_the_streaming_phase_does_not_keep_every_chunk_index(tmp_path, monkeypatch, capped):
    # HDF5's metadata cache (2 MiB, resized up to 32 MiB) kept the chunk index of each
    # dataset as chunks were appended: the heap of a 3e6-point sweep grew with it.  The
    # streaming phase fixes it at STREAM_METADATA_CACHE_BYTES; left to grow (monkeypatched
    # off), it holds more than that after the same writes.
    from granflow_cli.io import writer as writer_module

    if not capped:
        monkeypatch.setattr(writer_module, "STREAM_METADATA_CACHE_BYTES", 32 << 20)
    sink = writer_module._Sink(tmp_path / "o.nc")
    n_chunks, per_chunk, n_vars = 3000, 50, 7
    sink.ds.createDimension("p", n_chunks * per_chunk)
    for i in range(n_vars):
        sink.ds.createVariable(f"v{i}", "f8", ("p",), zlib=True, complevel=1, shuffle=True,
                               chunksizes=(per_chunk,))
    block = np.linspace(0.0, 1.0, 20 * per_chunk)
    for start in range(0, n_chunks * per_chunk, block.size):
        for i in range(n_vars):
            sink.dataset(f"v{i}")[start:start + block.size] = block
    held = sink.points().id.get_mdc_size()[2]
    sink.close()
    cap = writer_module.STREAM_METADATA_CACHE_BYTES
    if capped:
        assert held <= cap == 1 << 17
    else:
        assert held > 1 << 17
    with xr.open_dataset(partial_path(tmp_path / "o.nc")) as ds:  # the writes all landed
        assert np.array_equal(ds["v3"].values[-block.size:], block)


def test_a_run_inside_one_chunk_is_held_once(tmp_path, monkeypatch):
    # a run that fills no chunk waits whole, once (held twice, it was written twice)
    from granflow_cli.io import writer as writer_module

    monkeypatch.setattr(writer_module, "RANGE_BUFFER_BYTES", 8 * 4)
    writer = _writer_with_chunks_of_12(tmp_path)
    writer.write_range("C", 13, 18, np.arange(13.0, 18.0))  # inside chunk [12, 24)
    assert [(a, b) for a, b, _ in writer._ranges["C"]] == [(13, 18)]
    assert writer._held["C"] == 40
    writer.abort()
