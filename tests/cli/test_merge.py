"""`granflow sweep --shard K/N` + `granflow merge` equals a single run."""

import xarray as xr

from ..results import data_of


CONFIG = """\
[sweep]
theta = [15.0, 22.0, 25.0, 28.0, 30.0]
eta = [3.0, 7.3]
ratio = [-0.02, -1.0, -10.0]
[grid]
n_y = 11
[phi_bvp]
[compute]
scheduler = "synchronous"
chunk_size = 4
[output]
path = "out.nc"
"""


def test_shards_merge_into_the_single_run(cli, tmp_path):
    (tmp_path / "s.toml").write_text(CONFIG)
    assert cli("sweep", "s.toml", "-q").exit_code == 0
    for k in (1, 2, 3):
        result = cli("sweep", "s.toml", "--shard", f"{k}/3", "-q")
        assert result.exit_code == 0, result.output
    parts = [f"out.shard-{k}-of-3.nc" for k in (3, 1, 2)]  # any order
    result = cli("merge", *parts, "-o", "merged.nc", "--format", "both")
    assert result.exit_code == 0, result.output
    single = data_of(tmp_path / "out.nc", without_wall_time=True)
    merged = data_of(tmp_path / "merged.nc", without_wall_time=True)
    xr.testing.assert_identical(single, merged)
    xr.testing.assert_identical(merged, data_of(tmp_path / "merged.h5", without_wall_time=True))
    with xr.open_dataset(tmp_path / "merged.nc") as ds:
        assert "shard" not in ds.attrs and "granflow merge" in ds.attrs["history"]


def test_merge_refuses_parts_of_different_configs_or_missing_parts(cli, tmp_path):
    (tmp_path / "a.toml").write_text(CONFIG)
    (tmp_path / "b.toml").write_text(CONFIG.replace("-10.0]", "-20.0]"))
    for name in ("a", "b"):
        for k in (1, 2):
            assert cli("sweep", f"{name}.toml", "-o", f"{name}{k}.nc", "--shard", f"{k}/2",
                       "-q").exit_code == 0
    mixed = cli("merge", "a1.nc", "b2.nc", "-o", "m.nc")
    assert mixed.exit_code == 2 and "different sweeps" in mixed.stderr
    missing = cli("merge", "a1.nc", "-o", "m.nc")
    assert missing.exit_code == 2 and "missing 2/2" in missing.stderr
    repeated = cli("merge", "a1.nc", "a1.nc", "-o", "m.nc")
    assert repeated.exit_code == 2 and "repeated 1/2" in repeated.stderr
    assert not (tmp_path / "m.nc").exists()
