"""Refusals found by trying the CLI as a user: each is one line, exit 2, nothing touched."""

import os
import shutil

import pytest


def _one_line_error(result, *needles):
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:"), result.output
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], lines[0]


@pytest.fixture
def small_config(write_config):
    return write_config("""
        [sweep]
        theta = 25.0
        eta = 3.0
        ratio = -1.0
        [grid]
        n_y = 5
        """)


def test_absurd_n_y_is_refused_by_plan_without_allocating(cli, write_config):
    config = write_config("""
        [sweep]
        theta = 25.0
        eta = 3.0
        ratio = -1.0
        [grid]
        n_y = 99999999999999999
        """)
    _one_line_error(cli("plan", config), "grid.n_y", "at most")


def test_output_that_is_a_folder_is_one_line(cli, small_config, tmp_path):
    (tmp_path / "adir").mkdir()
    _one_line_error(cli("sweep", small_config, "-o", tmp_path / "adir"), "is a folder")


def test_non_regular_output_is_never_replaced_even_with_overwrite(cli, small_config, tmp_path):
    fifo = tmp_path / "pipe.nc"
    os.mkfifo(fifo)
    _one_line_error(cli("sweep", small_config, "-o", fifo, "--overwrite"),
                    "not a regular file")
    assert not fifo.is_file() and fifo.exists()


def test_merge_refuses_a_part_that_is_not_netcdf(cli, small_config, tmp_path):
    # cli runs in tmp_path: relative names keep the message short enough to name the file
    result = cli("sweep", small_config, "-o", "p.nc", "--shard", "1/2", "--quiet")
    assert result.exit_code == 0, result.output
    (tmp_path / "junk.nc").write_text("hi")
    _one_line_error(cli("merge", "junk.nc", "p.nc", "-o", "m.nc"), "PARTS", "junk.nc")
    assert not (tmp_path / "m.nc").exists()


def test_slurm_without_sbatch_is_refused_at_once(cli, small_config, tmp_path, monkeypatch):
    # dask-jobqueue would otherwise retry the submission forever, logging tracebacks.  The
    # PATH is this one without the folders that hold sbatch, so the test runs everywhere.
    folders = [d for d in os.environ.get("PATH", "").split(os.pathsep)
               if d and not os.path.exists(os.path.join(d, "sbatch"))]
    monkeypatch.setenv("PATH", os.pathsep.join(folders))
    assert shutil.which("sbatch") is None
    _one_line_error(cli("sweep", small_config, "-o", tmp_path / "s.nc", "--scheduler", "slurm"),
                    "compute.scheduler", "sbatch")
    # and with an sbatch on the PATH that accepts the job script (plan runs its
    # --test-only, then stops before submitting) the refusal is gone
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "sbatch").write_text("#!/bin/sh\nexit 0\n")
    (fake / "sbatch").chmod(0o755)
    monkeypatch.setenv("PATH", os.pathsep.join([str(fake)] + folders))
    planned = cli("plan", small_config, "-o", tmp_path / "s.nc", "--scheduler", "slurm")
    assert planned.exit_code == 0 and "scheduler: slurm" in planned.output, planned.output


def test_an_sbatch_that_refuses_without_a_word_is_one_line(cli, small_config, tmp_path,
                                                             monkeypatch):
    # sbatch --test-only failing with an empty stderr: the refusal still names the key
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "sbatch").write_text("#!/bin/sh\nexit 1\n")
    (fake / "sbatch").chmod(0o755)
    monkeypatch.setenv("PATH", os.pathsep.join([str(fake), os.environ.get("PATH", "")]))
    _one_line_error(cli("plan", small_config, "-o", tmp_path / "s.nc", "--scheduler", "slurm"),
                    "compute.scheduler", "refused the job")
