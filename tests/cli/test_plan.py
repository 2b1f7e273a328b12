"""`granflow plan` says what `granflow sweep` then does: the same task count, the same
scheduler (a single task runs in the process), and plain English ("1 value")."""

import re
from pathlib import Path

import pytest
import xarray as xr

REPO = Path(__file__).resolve().parents[2]

POINTS = """\
[sweep]
y_m = 0.92
eta = 7.3
ratio = [-0.1, -1.0, -10.0, -100.0]
[grid]
n_y = 11
[output]
path = "out.nc"
"""

THETA = """\
[sweep]
theta = [22.0, 25.0]
eta = 7.3
ratio = [-1.0, -10.0]
[grid]
n_y = 11
[phi_bvp]
l = 0.01
tol = 1e-3
[output]
path = "out.nc"
"""


def plan_line(out, key):
    (line,) = [line for line in out.splitlines() if line.startswith(f"{key}: ")]
    return line[len(key) + 2:]


@pytest.mark.parametrize("text, compute, scheduler, tasks", [
    # one point chunk and the default scheduler: run in the process, no cluster
    (POINTS, "", "synchronous", "1 task (1 point chunk)"),
    # the scheduler given: used even for a single task
    (POINTS, '[compute]\nscheduler = "threads"\nworkers = 2\n', "threads",
     "1 task (1 point chunk)"),
    # two point chunks: the default scheduler (threads) is started
    (POINTS, "[compute]\nchunk_size = 2\nworkers = 2\n", "threads", "2 tasks (2 point chunks)"),
    # numerical phi solves and a point chunk: each solve is a task
    (THETA, "[compute]\nworkers = 2\n", "threads",
     "3 tasks (2 numerical phi solves + 1 point chunk)"),
])
def test_plan_says_the_scheduler_and_tasks_the_sweep_uses(cli, tmp_path, text, compute,
                                                        scheduler, tasks):
    (tmp_path / "s.toml").write_text(text + compute)
    planned = cli("plan", "s.toml")
    assert planned.exit_code == 0, planned.output
    n_tasks, parts = re.fullmatch(r"(\d+) tasks? \((.*)\)", tasks).groups()
    assert plan_line(planned.stdout, "tasks").startswith(f"{n_tasks} ({parts})")
    assert plan_line(planned.stdout, "scheduler").startswith(scheduler + " (")

    ran = cli("sweep", "s.toml")
    assert ran.exit_code == 0, ran.output
    first, second = ran.stdout.splitlines()
    # and the slots it ran on, but for one task after the other in this process
    slots = "" if scheduler == "synchronous" else ", 2 slots"
    assert first.endswith(f", scheduler {scheduler}{slots}")
    assert second == f"{tasks}: {n_tasks} computed"
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert ds.attrs["run_scheduler"] == scheduler
        assert ds.attrs["run_tasks"] == int(n_tasks)


def test_plan_explains_why_a_single_task_runs_in_the_process(cli, tmp_path):
    (tmp_path / "s.toml").write_text(POINTS)
    out = cli("plan", "s.toml").stdout
    assert plan_line(out, "scheduler") == ("synchronous (a single task runs in this process; "
                                           "the default, threads, is started for 2 tasks or "
                                           "more)")
    with_workers = cli("plan", "s.toml", "--scheduler", "processes", "--workers", "3").stdout
    assert plan_line(with_workers, "scheduler") == "processes (3 worker processes)"


def test_plan_uses_singular_for_one(cli, tmp_path):
    (tmp_path / "s.toml").write_text(POINTS.replace("n_y = 11", "n_y = 3"))
    out = cli("plan", "s.toml").stdout
    assert "  y_m    1 value     0.92  (number)" in out
    assert "  ratio  4 values    -100 .. -0.1  (list)" in out
    assert "  y      3 nodes     0 .. 1" in out
    assert "tasks: 1 (1 point chunk), chunks of up to 4 points" in out
    assert not re.search(r"\b1 [a-z]+s\b", out), out


def _one_value_sets(path):
    """``--set`` options that shrink a shipped config's axes to their first value (the
    variables a file holds do not depend on the axes' lengths) and its grid to 11 nodes."""
    import tomllib

    doc = tomllib.loads(path.read_text())
    sets = []
    for key, value in doc["sweep"].items():
        if isinstance(value, list):
            sets.append(f"sweep.{key}=[{value[0]!r}]")
        elif isinstance(value, dict):
            sets.append(f"sweep.{key}=[{float(value['start'])!r}]")
    if "y" not in doc.get("grid", {}):
        sets.append("grid.n_y=11")
    return [arg for s in sets for arg in ("--set", s)]


@pytest.mark.parametrize("name", sorted(p.stem for p in
                                        (REPO / "configs").glob("*.toml")))
def test_plan_lists_exactly_the_variables_of_the_file(cli, tmp_path, name):
    import netCDF4

    config = REPO / "configs" / f"{name}.toml"
    options = _one_value_sets(config) + ["-o", tmp_path / "out.nc"]
    planned = cli("plan", config, *options)
    assert planned.exit_code == 0, planned.output
    listed = plan_line(planned.stdout, "variables").split(", ")
    ran = cli("sweep", config, "--quiet", "--yes", *options)
    assert ran.exit_code == 0, ran.output
    with netCDF4.Dataset(tmp_path / "out.nc") as nc:
        held = [n for n in nc.variables if n not in nc.dimensions]
    assert listed == held


def test_plan_and_sweep_warn_in_one_line_of_a_surface_grid_too_coarse(cli, tmp_path):
    (tmp_path / "s.toml").write_text(THETA.replace("n_y = 11", 'n_y = 41\nspacing = "surface"'))
    for command in (("plan",), ("sweep", "--quiet")):
        result = cli(*command, "s.toml")
        assert result.exit_code == 0, result.output
        warnings = [line for line in result.stderr.splitlines() if "surface" in line]
        assert warnings == ['warning: grid.n_y = 41 is too small for spacing = "surface" to '
                            "put 10 nodes in every surface layer: one 1e-08 thick holds 3; "
                            "n_y >= 156 holds 10"], result.stderr
