"""`granflow sweep --skip-complete` (what a rerun job array passes): a finished output of
this very sweep and shard is left alone, exit 0; an output of another sweep is refused."""

import xarray as xr

CONFIG = """\
[sweep]
theta = [22.0, 25.0]
eta = [3.0, 7.3]
ratio = [-1.0]
[grid]
n_y = 11
[compute]
chunk_size = 2
"""


def test_a_finished_shard_is_left_alone_and_another_sweeps_file_refused(cli, tmp_path):
    (tmp_path / "s.toml").write_text(CONFIG)
    first = cli("sweep", "s.toml", "--shard", "1/2", "-o", "p.nc", "--quiet")
    assert first.exit_code == 0, first.output
    stamp = (tmp_path / "p.nc").stat().st_mtime_ns
    again = cli("sweep", "s.toml", "--shard", "1/2", "-o", "p.nc", "--skip-complete")
    assert again.exit_code == 0, again.output
    assert again.output == "p.nc already holds this sweep (shard 1/2); left alone " \
                           "(--skip-complete)\n"
    assert (tmp_path / "p.nc").stat().st_mtime_ns == stamp
    # another shard of the same sweep in that file: refused, saying why
    other = cli("sweep", "s.toml", "--shard", "2/2", "-o", "p.nc", "--skip-complete")
    assert other.exit_code == 2 and "holds another sweep" in other.output, other.output
    # a changed config: refused too; --overwrite recomputes it
    (tmp_path / "s.toml").write_text(CONFIG.replace("n_y = 11", "n_y = 13"))
    changed = cli("sweep", "s.toml", "--shard", "1/2", "-o", "p.nc", "--skip-complete")
    assert changed.exit_code == 2 and "pass --overwrite" in changed.output, changed.output
    assert (tmp_path / "p.nc").stat().st_mtime_ns == stamp
    redone = cli("sweep", "s.toml", "--shard", "1/2", "-o", "p.nc", "--skip-complete",
                 "--overwrite", "--quiet")
    assert redone.exit_code == 0, redone.output
    with xr.open_dataset(tmp_path / "p.nc") as ds:
        assert ds.sizes["y"] == 13


def test_without_the_output_the_sweep_runs(cli, tmp_path):
    (tmp_path / "s.toml").write_text(CONFIG)
    run = cli("sweep", "s.toml", "-o", "w.nc", "--skip-complete", "--quiet")
    assert run.exit_code == 0 and (tmp_path / "w.nc").is_file(), run.output
