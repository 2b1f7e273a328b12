"""The example batch scripts (configs/batch/) as text: valid bash, and their shard
arithmetic gives each of the shards 1..N of `--shard K/N` exactly once, then a merge of all
N parts.  PBS is tested so only (Debian ships no PBS server); the SLURM script also runs
against a real cluster in tests/slurm/test_array.py."""

import os
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from granflow_cli.sweep.plan import parse_shard

BATCH = Path(__file__).resolve().parents[2] / "configs" / "batch"
SCRIPTS = {"slurm": BATCH / "slurm_array.sh", "pbs": BATCH / "pbs_array.sh"}
N = 4


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_script_is_valid_bash(name):
    run = subprocess.run(["bash", "-n", str(SCRIPTS[name])], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def run_script(name, tmp_path, env):
    """Run the script with a stand-in `granflow` that records its arguments."""
    log = tmp_path / "calls.txt"
    fake = tmp_path / "granflow"
    fake.write_text(f'#!/bin/bash\nprintf "%q " "$@" >> {shlex.quote(str(log))}\necho >> '
                    f'{shlex.quote(str(log))}\n')
    fake.chmod(0o755)
    clean = {k: v for k, v in os.environ.items()
             if not k.startswith(("SLURM_", "PBS_", "GRANFLOW"))}
    clean.update(env, GRANFLOW=str(fake), GRANFLOW_OUTPUT_DIR=str(tmp_path / "outputs"))
    args = ["bash", str(SCRIPTS[name])] + (["configs/large.toml"] if name == "slurm" else [])
    run = subprocess.run(args, cwd=tmp_path, env=clean, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    lines = log.read_text().splitlines()
    log.unlink()
    assert len(lines) == 1
    return shlex.split(lines[0])


def array_env(name, index):
    if name == "slurm":
        return {"SLURM_ARRAY_TASK_ID": str(index), "SLURM_ARRAY_TASK_COUNT": str(N),
                "SLURM_CPUS_PER_TASK": "2", "GRANFLOW_SHARDS": str(N)}
    return {"PBS_ARRAY_INDEX": str(index), "CONFIG": "configs/large.toml",
            "GRANFLOW_SHARDS": str(N), "NCPUS": "2"}


@pytest.mark.skipif(shutil.which("bash") is None, reason="bash not installed")
@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_array_tasks_cover_each_shard_once_then_merge_all_parts(name, tmp_path):
    out = tmp_path / "outputs"
    shards = []
    for index in range(N):  # array indices 0..N-1, as in the scripts' usage
        args = run_script(name, tmp_path, array_env(name, index))
        assert args[:2] == ["sweep", "configs/large.toml"]
        k, n = parse_shard(args[args.index("--shard") + 1])  # what `--shard` accepts
        assert args[args.index("-o") + 1] == str(out / f"part_{k}.nc")
        assert args[args.index("--workers") + 1] == "2"
        assert "--skip-complete" in args  # a rerun array leaves finished shards alone
        shards.append((k, n))
    assert sorted(shards) == [(k, N) for k in range(1, N + 1)]
    merge_env = {"GRANFLOW_SHARDS": str(N)}
    if name == "pbs":
        merge_env["CONFIG"] = "configs/large.toml"
    args = run_script(name, tmp_path, merge_env)
    assert args == ["merge"] + [str(out / f"part_{k}.nc") for k in range(1, N + 1)] + \
        ["-o", str(out / "large.nc"), "--overwrite"]


def test_torque_array_id_is_read_too(tmp_path):
    env = {"PBS_ARRAYID": "2", "CONFIG": "c.toml", "GRANFLOW_SHARDS": "3"}
    args = run_script("pbs", tmp_path, env)
    assert parse_shard(args[args.index("--shard") + 1]) == (3, 3)


def test_a_rerun_of_one_slurm_task_is_still_a_shard_of_n(tmp_path):
    """--array=2 alone: SLURM counts one task, but the shard is 3 of N (GRANFLOW_SHARDS)."""
    env = {"SLURM_ARRAY_TASK_ID": "2", "SLURM_ARRAY_TASK_COUNT": "1",
           "GRANFLOW_SHARDS": str(N)}
    args = run_script("slurm", tmp_path, env)
    assert parse_shard(args[args.index("--shard") + 1]) == (3, N)


@pytest.mark.parametrize("env, needle", [
    ({"SLURM_ARRAY_TASK_ID": "0", "SLURM_ARRAY_TASK_COUNT": "4"}, "GRANFLOW_SHARDS"),
    ({"SLURM_ARRAY_TASK_ID": "4", "GRANFLOW_SHARDS": "4"}, "not below GRANFLOW_SHARDS=4")])
def test_the_slurm_script_refuses_a_missing_or_short_shard_count(tmp_path, env, needle):
    clean = {k: v for k, v in os.environ.items()
             if not k.startswith(("SLURM_", "PBS_", "GRANFLOW"))}
    clean.update(env, GRANFLOW="false", GRANFLOW_OUTPUT_DIR=str(tmp_path / "outputs"))
    run = subprocess.run(["bash", str(SCRIPTS["slurm"]), "c.toml"], cwd=tmp_path, env=clean,
                         capture_output=True, text=True)
    assert run.returncode != 0 and needle in run.stderr, run.stderr
