"""configs/batch/slurm_array.sh on a real SLURM cluster, with the exact commands of its
comment: a job array of 3 shards and its merge give the bytes of one run; a shard killed
part-way cancels the merge (no job left waiting for ever), and rerunning the failed task
id, then the whole array, resumes it, leaves the finished shards alone and merges; the
merge submitted by itself works too; the logs have sensible names."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from .conftest import GRANFLOW, cached, wait_for
from .test_cluster import LONG, same_data

pytestmark = [pytest.mark.slurm, pytest.mark.usefixtures("slurm_cluster")]

SCRIPT = Path(__file__).resolve().parents[2] / "configs" / "batch" / "slurm_array.sh"
N = 3
#: LONG on one machine (no [compute]): 96 numerical phi solves, 32 a shard.
ARRAY = LONG.split("[compute]")[0].replace("num = 30}", "num = 36}")
#: Cache entries of a finished task: its numerical phi and its full velocity (a block of
#: (theta, l*) entries, each kind cached on its own).
PER_TASK = 2


def commands(first_line):
    """The commands of the script's comment from the block that starts with
    ``first_line``, as one bash text (continuation lines joined)."""
    lines = SCRIPT.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"#   {first_line}"))
    block = []
    for line in lines[start:]:
        if not line.startswith("#   "):
            break
        block.append(line[4:])
    return "\n".join(block)


SUBMIT = commands("N=8; CONFIG=")
MERGE_ALONE = commands("sbatch --job-name=granflow-merge")


def submit(tmp_path, text, array=None):
    """Run the comment's commands in ``tmp_path`` for N = 3 and a.toml; returns the ids
    of the jobs they submitted: the array's (``$jid``), if any, then the merge's."""
    if "N=8; CONFIG=configs/large.toml" in text:
        text = text.replace("N=8; CONFIG=configs/large.toml", f"N={N}; CONFIG=a.toml")
    else:  # a later block of the comment, with the first block's N and CONFIG
        text = f"N={N}; CONFIG=a.toml\n" + text
    text = text.replace("configs/batch/slurm_array.sh", str(SCRIPT))
    if array is not None:
        text = text.replace("--array=0-$((N - 1))", f"--array={array}")
    assert str(SCRIPT) in text and "a.toml" in text
    env = dict(os.environ, GRANFLOW=GRANFLOW)
    env.pop("GRANFLOW_OUTPUT_DIR", None)
    run = subprocess.run(["bash", "-euc", text + '\necho "jid=$jid"'] if "jid=" in text
                         else ["bash", "-euc", text], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    return re.findall(r"^jid=(\d+)$", run.stdout, re.M) + \
        re.findall(r"^Submitted batch job (\d+)$", run.stdout, re.M)


def alive(job_id):
    run = subprocess.run(["squeue", "--noheader", f"--jobs={job_id}", "--format=%i %T"],
                         capture_output=True, text=True, timeout=20)
    return bool(run.stdout.split())


def wait_gone(*ids, timeout=240):
    wait_for(lambda: not any(alive(i) for i in ids), timeout, f"jobs {ids} ended")


def test_the_array_with_its_merge_a_killed_shard_and_the_reruns(tmp_path):
    (tmp_path / "a.toml").write_text(ARRAY)
    ref = subprocess.run([sys.executable, "-m", "granflow_cli.cli.main", "sweep", "a.toml",
                          "-o", "ref.nc", "--scheduler", "synchronous", "--quiet"],
                         cwd=tmp_path, capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    out = tmp_path / "outputs"

    # the array and its merge; shard 2 (task id 1) killed part-way
    array, merge = submit(tmp_path, SUBMIT)
    wait_for(lambda: cached(out / "part_2.nc.cache") >= 2 * PER_TASK, 180,
             "shard 2 was part-way")
    subprocess.run(["scancel", f"{array}_1"], check=True, timeout=20)
    wait_gone(array, merge)
    assert (out / "part_1.nc").is_file() and (out / "part_3.nc").is_file()
    assert not (out / "part_2.nc").exists() and \
        cached(out / "part_2.nc.cache") >= 2 * PER_TASK
    assert not (out / "a.nc").exists()  # the merge job was cancelled, not left waiting

    # only the failed task id again, with the same commands: it resumes, then the merge
    array, merge = submit(tmp_path, SUBMIT, array="1")
    wait_gone(array, merge)
    with xr.open_dataset(out / "part_2.nc") as part:
        assert part.attrs["shard"] == f"2/{N}" and part.attrs["run_tasks_from_cache"] >= 2
    same_data(tmp_path / "ref.nc", out / "a.nc")

    # the whole array again: every shard is finished and left alone; the merge runs again
    before = {k: (out / f"part_{k}.nc").stat().st_mtime_ns for k in range(1, N + 1)}
    array, merge = submit(tmp_path, SUBMIT)
    wait_gone(array, merge)
    assert before == {k: (out / f"part_{k}.nc").stat().st_mtime_ns for k in range(1, N + 1)}
    logs = sorted(tmp_path.glob(f"granflow-{array}_*.log"))
    assert len(logs) == N and all("left alone" in p.read_text() for p in logs)
    same_data(tmp_path / "ref.nc", out / "a.nc")

    # the merge by itself
    (out / "a.nc").unlink()
    (merge,) = submit(tmp_path, MERGE_ALONE)
    wait_gone(merge)
    same_data(tmp_path / "ref.nc", out / "a.nc")
    assert (tmp_path / f"granflow-merge-{merge}.log").is_file()
    assert not [p.name for p in tmp_path.iterdir() if "4294967294" in p.name]
