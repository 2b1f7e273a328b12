"""`granflow sweep` end to end: values equal the physics functions, the schema, the flags,
the NetCDF/HDF5 round trip, real clients (ncdump, h5dump, h5py), a real subprocess."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

from granflow_cli.io.reader import normalized
from granflow_cli.model import closures
from granflow_cli.model.phi import phi_asymptotic
from granflow_cli.model.ratio import solve_c
from granflow_cli.model.status import FLAG_MEANINGS, FLAG_VALUES, Status
from granflow_cli.model.velocity import u_normalized, u_profile

REPO = Path(__file__).resolve().parents[2]

# theta 15: no compressible solution (fits); ratio -0.02 lies between R0 (-0.044 and -0.061
# at eta 3, theta 25 and 28) and 0: no root.  Both must be NaN with their flag.
SMALL = """\
title = "end-to-end test"
[sweep]
theta = [15.0, 25.0, 28.0]
eta = [3.0, 7.3]
ratio = [-0.02, -1.0, -100.0]
[grid]
n_y = 21
[compute]
scheduler = "synchronous"
[output]
path = "res/small.nc"
formats = ["netcdf", "hdf5"]
"""


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One CliRunner run of SMALL, shared by the schema and value tests."""
    from click.testing import CliRunner

    from granflow_cli.cli.main import main

    folder = tmp_path_factory.mktemp("small")
    (folder / "res").mkdir()
    (folder / "small.toml").write_text(SMALL)
    import os

    cwd = os.getcwd()
    os.chdir(folder)
    try:
        result = CliRunner().invoke(main, ["sweep", "small.toml"], catch_exceptions=False)
    finally:
        os.chdir(cwd)
    assert result.exit_code == 0, result.output
    return folder, result


def open_nc(folder):
    return xr.open_dataset(folder / "res" / "small.nc", engine="netcdf4")


def test_summary_of_a_sweep_over_theta_alone(tmp_path):
    # no eta or ratio: per-theta results (closures, numerical phi) and no points
    from click.testing import CliRunner

    from granflow_cli.cli.main import main

    config = tmp_path / "theta_only.toml"
    config.write_text('[sweep]\ntheta = [25.0, 30.0]\n[grid]\nn_y = 11\n'
                      '[phi_bvp]\nl = 0.01\ntol = 1e-3\n'
                      f'[output]\npath = "{tmp_path / "t.nc"}"\n')
    result = CliRunner().invoke(main, ["sweep", str(config)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    first, second = result.stdout.splitlines()
    # two fast solves are too few for the threads' start-up: they run in this process
    assert re.fullmatch(r"wrote \S+t\.nc: per-theta results for 2 values in \d+\.\d\d s, "
                        r"scheduler synchronous", first), first
    assert second == "2 tasks (2 numerical phi solves): 2 computed"


def test_summary_line_and_no_leftovers(small_run):
    folder, result = small_run
    first, second, counts, *rest = result.stdout.splitlines()
    assert re.fullmatch(r"wrote res/small.nc and res/small.h5: 18 points in \d+\.\d\d s, "
                        "scheduler synchronous", first), first
    assert second == "1 task (1 point chunk): 1 computed"
    # theta 15 has no compressible solution: what is not valid is counted, flag by flag
    assert counts == "  closure_status: 1 of 3 values not valid (no_compressible_solution 1)"
    assert rest == ["  status: 8 of 18 values not valid (no_compressible_solution 6, no_root 2)"]
    # the cache and the partial files are gone after a clean run
    assert sorted(p.name for p in (folder / "res").iterdir()) == ["small.h5", "small.nc"]


def test_values_equal_the_physics_functions(small_run):
    folder, _ = small_run
    with open_nc(folder) as ds:
        theta, eta, ratio, y = (ds[k].values for k in ("theta", "eta", "ratio", "y"))
        phi_max = closures.phi_max(theta)
        phi_bar = closures.phi_bar(theta)
        y_m = closures.matching_point(phi_max, phi_bar)
        np.testing.assert_array_equal(ds.phi_max.values, phi_max)
        np.testing.assert_array_equal(ds.phi_bar.values, phi_bar)
        np.testing.assert_array_equal(ds.y_m.values, y_m)
        np.testing.assert_array_equal(ds.phi.values, phi_asymptotic(y, phi_max, phi_bar))
        # the valid thetas (25, 28): C and u by the model functions, directly
        Y, E, R = np.meshgrid(y_m[1:], eta, ratio, indexing="ij")
        direct = solve_c(E, Y, R)
        np.testing.assert_array_equal(ds.C.values[1:], direct.C)
        np.testing.assert_array_equal(ds.C_sensitivity.values[1:], direct.sensitivity)
        np.testing.assert_array_equal(ds.ratio_limit.values[1:], direct.ratio_limit)
        np.testing.assert_array_equal(ds.n_roots.values[1:], direct.n_roots)
        np.testing.assert_array_equal(ds.status.values[1:], direct.status)
        ok = direct.status == Status.VALID
        u = np.full(ok.shape + (len(y),), np.nan)
        u[ok] = u_profile(y, direct.C[ok], E[ok], Y[ok], gamma_s_prime=-1.0, ratio=R[ok])
        np.testing.assert_array_equal(ds.u.values[1:], u)
        # not written by default; the reader's u / u(1) has the bits the sweep would write
        assert "u_normalized" not in ds
        with np.errstate(all="ignore"):
            np.testing.assert_array_equal(normalized(ds).values[1:], u_normalized(u))


def test_flagged_points_are_nan_with_their_flag(small_run):
    folder, _ = small_run
    with open_nc(folder) as ds:
        # theta 15: phi_bar >= phi_max
        assert ds.closure_status.values.tolist() == [Status.NO_COMPRESSIBLE_SOLUTION,
                                                     Status.VALID, Status.VALID]
        assert (ds.status.sel(theta=15.0).values == Status.NO_COMPRESSIBLE_SOLUTION).all()
        assert np.isnan(ds.C.sel(theta=15.0).values).all()
        assert np.isnan(ds.u.sel(theta=15.0).values).all()
        assert np.isnan(ds.phi.sel(theta=15.0).values).all()
        # ratio -0.02 at eta 3 is between R0 and 0: no real root
        point = ds.sel(theta=25.0, eta=3.0, ratio=-0.02)
        assert int(point.status) == Status.NO_ROOT and int(point.n_roots) == 0
        assert np.isnan(float(point.C)) and np.isnan(point.u.values).all()
        assert float(point.ratio_limit) < -0.02 < 0  # between R0 and 0
        # everything else is valid and finite
        valid = ds.status.values == Status.VALID
        assert valid.sum() == 10 and (ds.status.values == Status.NO_ROOT).sum() == 2
        assert np.isfinite(ds.u.values[valid]).all()


def test_schema_dims_coords_flags_and_global_attrs(small_run):
    folder, _ = small_run
    with open_nc(folder) as ds:
        assert dict(ds.sizes) == {"theta": 3, "eta": 2, "ratio": 3, "y": 21}
        assert ds.u.dims == ("theta", "eta", "ratio", "y")
        assert ds.phi.dims == ("theta", "y") and ds.y_m.dims == ("theta",)
        assert ds.theta.attrs["units"] == "degree"
        for name in ("theta", "eta", "ratio", "y"):
            assert ds[name].attrs["long_name"] and ds[name].attrs["units"]
        # each flag lists the meanings it can take, and only those
        assert ds.closure_status.attrs["flag_meanings"] == \
            "valid no_compressible_solution y_m_out_of_range eta_undefined"
        np.testing.assert_array_equal(ds.closure_status.attrs["flag_values"], [0, 2, 3, 4])
        assert ds.status.attrs["flag_meanings"] == (
            "valid valid_ill_conditioned no_compressible_solution y_m_out_of_range "
            "eta_undefined no_root root_not_converged task_error not_computed u_not_resolved "
                "not_resolved")
        for name in ("status", "closure_status"):
            assert ds[name].dtype == np.int8
            values = ds[name].attrs["flag_values"]
            assert [FLAG_MEANINGS[list(FLAG_VALUES).index(v)] for v in values] == \
                ds[name].attrs["flag_meanings"].split()
        attrs = ds.attrs
        assert attrs["Conventions"] == "CF-1.10" and attrs["title"] == "end-to-end test"
        assert attrs["source"].startswith("granflow ")
        assert attrs["history"].endswith(": granflow sweep small.toml")
        assert attrs["config"] == SMALL
        assert "(8a)" in attrs["closure_fits"] and "solve_c" in attrs["C_solver"]
        assert attrs["run_tasks"] == 1 and attrs["run_task_errors"] == 0
        assert "task_error_kind" not in ds  # no task failed
        assert "phi_bvp" not in ds  # not asked for (no [phi_bvp])


def test_netcdf_and_hdf5_reopen_identical(small_run):
    folder, _ = small_run
    with open_nc(folder) as a, xr.open_dataset(folder / "res" / "small.h5",
                                               engine="h5netcdf") as b:
        xr.testing.assert_identical(a.load(), b.load())


def test_plain_h5py_sees_the_axes(small_run):
    folder, _ = small_run
    with h5py.File(folder / "res" / "small.h5", "r") as f:
        u = f["u"]
        assert [u.dims[i][0].name for i in range(4)] == ["/theta", "/eta", "/ratio", "/y"]
        np.testing.assert_array_equal(u.dims[0][0][()], [15.0, 25.0, 28.0])
        assert f["theta"].attrs["units"] in ("degree", b"degree")


@pytest.mark.skipif(shutil.which("ncdump") is None, reason="ncdump (netcdf-bin) not installed")
def test_ncdump_reads_both_files(small_run):
    folder, _ = small_run
    for name in ("small.nc", "small.h5"):
        out = subprocess.run(["ncdump", "-h", str(folder / "res" / name)], capture_output=True,
                             text=True, timeout=60, check=True).stdout
        assert "double u(theta, eta, ratio, y)" in out
        assert "status:flag_meanings" in out and 'theta:units = "degree"' in out
        assert ':Conventions = "CF-1.10"' in out


@pytest.mark.skipif(shutil.which("h5dump") is None, reason="h5dump (hdf5-tools) not installed")
def test_h5dump_reads_the_hdf5_file(small_run):
    folder, _ = small_run
    out = subprocess.run(["h5dump", "-H", str(folder / "res" / "small.h5")], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert 'DATASET "u"' in out and 'ATTRIBUTE "DIMENSION_LIST"' in out
    assert 'DATASET "theta"' in out and 'ATTRIBUTE "CLASS"' in out  # a dimension scale


def test_info_prints_axes_variables_and_flag_counts(small_run, cli):
    folder, _ = small_run
    result = cli("info", folder / "res" / "small.nc")
    assert result.exit_code == 0
    out = result.stdout
    assert "theta            3   15 .. 28 degree" in out
    assert "u                  (theta, eta, ratio, y)" in out
    assert "no_compressible_solution             6" in out
    assert "no_root" in out and "wall_time" in out


def test_plan_prints_counts_without_computing(cli, tmp_path):
    (tmp_path / "s.toml").write_text(SMALL.replace("[compute]", "[phi_bvp]\n[compute]"))
    # plan refuses what sweep refuses, with the same line: here the missing folder res/
    refused = cli("plan", "s.toml")
    assert refused.exit_code == 2 and refused.output == cli("sweep", "s.toml").output
    assert "the folder res does not exist" in refused.output
    (tmp_path / "res").mkdir()
    result = cli("plan", "s.toml")
    assert result.exit_code == 0
    out = result.stdout
    assert "points: 18 (3 x 2 x 3)" in out
    assert "phi closures (8a, 8b, 7)          3" in out
    assert "numerical phi (BVP)               2" in out
    assert "C (13)                           12" in out
    assert "  theta  3 values    15 .. 28 deg  (list)" in out
    assert "tasks: 3 (2 numerical phi solves + 1 point chunk), chunks of up to 18 points" in out
    assert "res/small.nc, res/small.h5" in out
    assert "scheduler: synchronous (in this process, one task after the other)" in out
    assert list((tmp_path / "res").iterdir()) == []  # nothing written


def test_default_config_creates_outputs_folder(cli, tmp_path):
    shutil.copy(REPO / "configs" / "default.toml", tmp_path / "default.toml")
    result = cli("sweep", "default.toml", "--quiet")
    assert result.exit_code == 0 and result.output == ""
    with xr.open_dataset(tmp_path / "outputs" / "default.nc") as ds:
        assert (ds.status.values == Status.VALID).all() and np.isfinite(ds.u.values).all()
    # a second run refuses to overwrite, --overwrite replaces
    assert cli("sweep", "default.toml", "--quiet").exit_code == 2
    assert cli("sweep", "default.toml", "--quiet", "--overwrite").exit_code == 0


def test_format_option_and_output_option(cli, tmp_path):
    (tmp_path / "s.toml").write_text(SMALL)
    result = cli("sweep", "s.toml", "-o", "x.nc", "--format", "hdf5", "--quiet")
    assert result.exit_code == 0
    assert (tmp_path / "x.h5").exists() and not (tmp_path / "x.nc").exists()


def test_real_subprocess_with_the_console_entry(tmp_path):
    (tmp_path / "s.toml").write_text(SMALL.replace('scheduler = "synchronous"',
                                                   'scheduler = "threads"\nworkers = 2\n'
                                                   "chunk_size = 5"))
    (tmp_path / "res").mkdir()
    run = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "s.toml"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "\n4 tasks (4 point chunks): 4 computed\n" in run.stdout, run.stdout
    # no progress bar when stderr is not a terminal (dask may still log a warning on a
    # heavily loaded machine, e.g. an unresponsive event loop, so stderr is not asserted empty)
    assert "granflow:" not in run.stderr and "task/s" not in run.stderr, run.stderr
    assert "Traceback" not in run.stderr, run.stderr
    with xr.open_dataset(tmp_path / "res" / "small.nc") as ds:
        assert ds.attrs["run_scheduler"] == "threads" and ds.attrs["run_tasks"] == 4
        assert int((ds.status == Status.VALID).sum()) == 10


def test_version_and_help(cli):
    from granflow_cli import __version__

    assert cli("--version").stdout.strip() == f"granflow, version {__version__}"
    for command in ("sweep", "plan", "info"):
        result = cli(command, "--help")
        assert result.exit_code == 0 and "Example" in result.stdout


def test_help_does_not_import_heavy_modules():
    code = ("import sys; from granflow_cli.cli.main import main\n"
            "try:\n    main(['sweep', '--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('xarray', 'dask', 'distributed', 'scipy', 'netCDF4') "
            "if m in sys.modules]\nprint(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, check=True).stdout
    assert out.strip().endswith("[]")
