"""merge_parts: the merged file carries the runs of all the shards (history, run_*), an
empty shard is refused by the sweep and named by the merge, and `granflow info` gives the
timings in seconds."""

from dataclasses import replace

import pytest
import xarray as xr

from granflow_cli.io.errors import UserError
from granflow_cli.io.merge import merge_parts
from granflow_cli.io.reader import format_summary, summarize
from granflow_cli.sweep.config import parse_config
from granflow_cli.sweep.execute import run_sweep
from granflow_cli.sweep.plan import make_plan

from ..results import data_of

# 24 points in chunks of 5: 5 point tasks, and 2 numerical-phi tasks (theta 25 and 28;
# theta 15 has no compressible solution)
POINTS = """
[sweep]
theta = [15.0, 25.0, 28.0]
eta = [3.0, 7.3]
ratio = [-0.5, -1.0, -10.0, -100.0]
[grid]
n_y = 11
[phi_bvp]
tol = 1e-3
[compute]
scheduler = "synchronous"
chunk_size = 5
"""


def config_at(tmp_path, name):
    return parse_config(POINTS, source="t.toml", output_path=tmp_path / name)


def attrs_of(path):
    with xr.open_dataset(path) as ds:
        return dict(ds.attrs)


def test_the_merged_file_carries_the_timings_and_history_of_every_shard(tmp_path):
    run_sweep(config_at(tmp_path, "full.nc"))
    parts = []
    for k in (1, 2):
        run_sweep(config_at(tmp_path, f"p{k}.nc"), shard=(k, 2))
        parts.append(tmp_path / f"p{k}.nc")
    merge_parts(parts[::-1], [("netcdf", tmp_path / "m.nc")], command_line="granflow merge x")
    xr.testing.assert_identical(data_of(tmp_path / "full.nc", without_wall_time=True),
                                data_of(tmp_path / "m.nc", without_wall_time=True))
    shard = [attrs_of(p) for p in parts]
    merged = attrs_of(tmp_path / "m.nc")
    # each file's config records the output it is: the shard's own, then the merged one
    assert str(parse_config(shard[0]["config"]).output.path) == str(parts[0])
    assert str(parse_config(merged["config"]).output.path) == str(tmp_path / "m.nc")
    assert merged["run_tasks"] == shard[0]["run_tasks"] + shard[1]["run_tasks"] == 7
    assert merged["run_tasks_computed"] == 7 and merged["run_task_errors"] == 0
    for key in ("run_wall_time", "run_compute_time_points", "run_compute_time_bvp",
                "run_write_time"):
        assert merged[key] == pytest.approx(shard[0][key] + shard[1][key], abs=2e-3), key
    assert merged["run_time_units"] == "s" and merged["run_scheduler"] == "synchronous"
    lines = merged["run_shards"].split("\n")
    assert "sums over these 2 shards" in lines[0] and "in s" in lines[0]
    assert lines[1].startswith("1/2: ") and lines[2].startswith("2/2: ")
    assert f"wall_time = {float(shard[1]['run_wall_time'])!r}, " in lines[2]
    # history: each shard's run, in shard order, then the merge
    history = merged["history"].split("\n")
    assert history[:2] == [shard[0]["history"], shard[1]["history"]]
    assert history[2].endswith(": granflow merge x") and "shard" not in merged
    # granflow info prints the timings in seconds and one line per shard
    text = format_summary(summarize(tmp_path / "m.nc"))
    assert f"wall_time              {merged['run_wall_time']} s" in text
    assert "\n" + " " * 27 + "2/2: " in text


def test_a_shard_without_a_task_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(UserError, match=r"shard 6 would compute nothing: this sweep has 2 "
                       r"numerical phi solves and 5 "
                       r"point chunks.*use N <= 5") as info:
        run_sweep(config_at(tmp_path, "p6.nc"), shard=(6, 6))
    assert str(info.value).startswith("--shard = '6/6': ")
    assert list(tmp_path.iterdir()) == []
    # no task at all (closed formulas only): nothing to share
    closures = parse_config("[sweep]\ntheta = [20.0, 25.0]\n")
    with pytest.raises(UserError, match="no task to share.*without --shard"):
        make_plan(closures, shard=(1, 1))


def test_an_empty_shard_of_an_older_version_is_named_in_the_merged_file(tmp_path):
    """Older versions wrote a shard with no task (all not_computed) silently."""
    run_sweep(config_at(tmp_path, "full.nc"))
    parts = []
    for k in range(1, 7):
        config = config_at(tmp_path, f"p{k}.nc")
        if k < 6:
            run_sweep(config, shard=(k, 6))
        else:  # what --shard 6/6 wrote before it was refused
            plan = make_plan(config, shard=(1, 6))
            plan = replace(plan, shard=(6, 6), own={key: () for key in plan.own})
            stats = run_sweep(config, plan=plan)
            assert stats.n_tasks == 0
        parts.append(tmp_path / f"p{k}.nc")
    merge_parts(parts, [("netcdf", tmp_path / "m.nc")])
    xr.testing.assert_identical(data_of(tmp_path / "full.nc", without_wall_time=True),
                                data_of(tmp_path / "m.nc", without_wall_time=True))
    lines = attrs_of(tmp_path / "m.nc")["run_shards"].split("\n")
    assert lines[6].startswith("6/6: ") and lines[6].endswith("(no task: computed nothing)")
    assert not any("computed nothing" in line for line in lines[1:6])
