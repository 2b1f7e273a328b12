#!/bin/bash
# A granflow sweep as a SLURM job array: N disjoint shards, then one merge job.
#
#   N=8; CONFIG=configs/large.toml
#   jid=$(sbatch --parsable --array=0-$((N - 1)) --export=ALL,GRANFLOW_SHARDS=$N \
#       configs/batch/slurm_array.sh "$CONFIG")
#   sbatch --dependency=afterok:$jid --kill-on-invalid-dep=yes --job-name=granflow-merge \
#       --output=granflow-merge-%j.log --export=ALL,GRANFLOW_SHARDS=$N \
#       configs/batch/slurm_array.sh "$CONFIG"
#
# Array task i (0-based, SLURM_ARRAY_TASK_ID) computes shard K = i + 1 of N
# (`granflow sweep CONFIG --shard K/N`) into outputs/part_K.nc; the job submitted without
# --array (the second sbatch, started once every shard succeeded) joins the parts with
# `granflow merge` into outputs/<config stem>.nc, the file a single run would have written.
# N is GRANFLOW_SHARDS, given to both: SLURM_ARRAY_TASK_COUNT counts only the task ids of
# one submission, and a rerun of some of them would make each the whole sweep.
#
# A shard that failed or was killed (walltime, scancel, a node lost) leaves its finished
# tasks in outputs/part_K.nc.cache, and the merge job is cancelled
# (--kill-on-invalid-dep) instead of waiting for ever.  Run the same two commands again,
# with the whole array or only the failed task ids (--array=2,5): a finished shard is left
# alone (--skip-complete), an unfinished one resumes from its cache, and the merge follows.
# The merge step can be submitted by itself once every part is there (it replaces an
# earlier merged file):
#   sbatch --job-name=granflow-merge --output=granflow-merge-%j.log \
#       --export=ALL,GRANFLOW_SHARDS=$N configs/batch/slurm_array.sh "$CONFIG"
# (After `scontrol requeue` of a shard, submit the merge again in the same way, with
# --dependency=afterok:$jid.)  Run it from the project folder;
# GRANFLOW=/path/to/venv/bin/granflow if granflow is not on PATH.
#SBATCH --job-name=granflow
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=granflow-%A_%a.log

set -euo pipefail

CONFIG=${1:?usage: sbatch [--array=0-(N-1)] --export=ALL,GRANFLOW_SHARDS=N slurm_array.sh CONFIG}
N=${GRANFLOW_SHARDS:?pass the number of shards to every submission: --export=ALL,GRANFLOW_SHARDS=N}
GRANFLOW=${GRANFLOW:-granflow}
OUT=${GRANFLOW_OUTPUT_DIR:-outputs}
mkdir -p "$OUT"

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    # one shard: array task ids 0..N-1 -> shards 1..N of N
    if ((SLURM_ARRAY_TASK_ID >= N)); then
        echo "array task id $SLURM_ARRAY_TASK_ID is not below GRANFLOW_SHARDS=$N" >&2
        exit 2
    fi
    K=$((SLURM_ARRAY_TASK_ID + 1))
    exec "$GRANFLOW" sweep "$CONFIG" --shard "$K/$N" -o "$OUT/part_$K.nc" \
        --workers "${SLURM_CPUS_PER_TASK:-1}" --skip-complete --quiet
else
    # the merge step, after every shard
    parts=()
    for ((K = 1; K <= N; K++)); do
        parts+=("$OUT/part_$K.nc")
    done
    stem=$(basename "$CONFIG" .toml)
    exec "$GRANFLOW" merge "${parts[@]}" -o "$OUT/$stem.nc" --overwrite
fi
