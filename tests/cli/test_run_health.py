"""A run that went wrong says so: flag counts, the likely cause, and --strict's exit status."""

from click.testing import CliRunner

from granflow_cli.cli.main import main


def _sweep(tmp_path, text, *args):
    (tmp_path / "c.toml").write_text(text)
    return CliRunner().invoke(main, ["sweep", str(tmp_path / "c.toml"), "-o",
                                     str(tmp_path / "out.nc"), *args], catch_exceptions=False)


RADIANS = "[sweep]\ntheta = [0.38, 0.45, 0.52]\neta = 3.0\nratio = [-1.0, -10.0]\n"


def test_theta_in_radians_is_named_as_the_likely_cause(tmp_path):
    result = _sweep(tmp_path, RADIANS)
    assert result.exit_code == 0  # the file is honest: every point flagged
    assert "status: 6 of 6 values not valid (no_compressible_solution 6)" in result.output
    assert ("warning: all of closure_status and status is no_compressible_solution: all theta "
            "below 18.08 deg: no compressible solution (phi_bar >= phi_max by the fits (8)); "
            "degrees expected") in result.stderr


def test_strict_exits_3_with_one_line_and_keeps_the_file(tmp_path):
    result = _sweep(tmp_path, RADIANS, "--strict", "--quiet")
    assert result.exit_code == 3
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("granflow: --strict: closure_status: 3 of 3 values not valid")
    assert (tmp_path / "out.nc").is_file()


def test_mu_s_above_tan_theta_warns_about_eta(tmp_path):
    text = ("[sweep]\ntheta = [25.0, 30.0]\nratio = -1.0\n"
            "[material]\nmu_s = 0.6\nl = 0.01\nalpha = 1e-9\n")
    result = _sweep(tmp_path, text)
    assert result.exit_code == 0
    assert "eta_undefined" in result.output
    assert "needs tan(theta) > mu_s" in result.stderr


def test_a_valid_run_prints_no_counts_and_strict_passes(tmp_path):
    text = "[sweep]\ny_m = 0.92\neta = 7.3\nratio = [-1.0, -10.0]\n"
    result = _sweep(tmp_path, text, "--strict")
    assert result.exit_code == 0 and "not valid" not in result.output
    assert "warning" not in result.stderr


def test_the_sweeps_own_reading_of_the_flags_is_the_datasets(tmp_path):
    # `granflow sweep` reads the flags with netCDF4 alone; `info` and the API through xarray
    import numpy as np

    from granflow_cli.io.reader import Flags, open_result, read_flags

    text = RADIANS.replace("0.52]", "0.52, 25.0]") + "[material]\nmu_s = 0.5\nl = 0.01\n" \
        "[phi_bvp]\n[output]\nformats = [\"hdf5\"]\n"
    text = text.replace("eta = 3.0", "eta = \"bvp\"")
    (tmp_path / "c.toml").write_text(text)
    result = CliRunner().invoke(main, ["sweep", str(tmp_path / "c.toml"), "-o",
                                       str(tmp_path / "out.h5")], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    flags = read_flags(tmp_path / "out.h5")
    with open_result(tmp_path / "out.h5") as ds:
        expected = Flags.of_dataset(ds)
    assert flags.counts == expected.counts and flags.config == expected.config
    np.testing.assert_array_equal(flags.theta, expected.theta)
    assert {"closure_status", "status", "phi_bvp_status"} <= set(flags.counts)
    assert flags.counts["closure_status"]["no_compressible_solution"] == 3


def test_flags_counted_slab_by_slab_are_the_whole_variables_counts(tmp_path, monkeypatch):
    # Read whole, the status of 3e6 points cost 45 MB of HDF5 selections: the counts are
    # taken a slab at a time, and must not depend on the slab.
    import numpy as np

    from granflow_cli.io import reader

    text = ("[sweep]\ntheta = { start = 15.0, stop = 30.0, num = 7 }\neta = [3.0, 7.3]\n"
            "ratio = { start = -0.1, stop = -100.0, num = 5, spacing = \"log\" }\n")
    assert _sweep(tmp_path, text).exit_code == 0
    path = tmp_path / "out.nc"
    with reader.open_result(path) as ds:
        whole = {name: dict(zip(*np.unique(ds[name].values, return_counts=True)))
                 for name in ("status", "closure_status")}
        codes = {name: np.asarray(ds[name].attrs["flag_values"]).tolist() for name in whole}
    for block in (1, 3, 7, 10, 1 << 20):
        monkeypatch.setattr(reader, "FLAG_BLOCK_ELEMENTS", block)
        flags = reader.read_flags(path)
        with reader.open_result(path) as ds:
            assert reader.Flags.of_dataset(ds).counts == flags.counts
        for name, found in whole.items():
            meanings = flags.counts[name]
            assert sum(meanings.values()) == sum(found.values())
            by_code = dict(zip(codes[name], meanings.values()))
            assert {c: n for c, n in by_code.items() if n} == \
                {int(c): int(n) for c, n in found.items()}
