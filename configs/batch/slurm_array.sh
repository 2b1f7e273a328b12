#!/bin/bash
# A granflow sweep as a SLURM job array: N disjoint shards, then one merge job.
#
#   N=8
#   jid=$(sbatch --parsable --array=0-$((N - 1)) configs/batch/slurm_array.sh configs/large.toml)
#   sbatch --dependency=afterok:$jid --export=ALL,GRANFLOW_SHARDS=$N \
#       configs/batch/slurm_array.sh configs/large.toml
#
# Array task i (0-based, SLURM_ARRAY_TASK_ID) computes shard K = i + 1 of N
# (`granflow sweep CONFIG --shard K/N`) into outputs/part_K.nc; the job submitted without
# --array (the second sbatch, started once every shard succeeded) joins the parts with
# `granflow merge` into outputs/<config stem>.nc, the file a single run would have written.
# A killed or requeued shard resumes from its cache (outputs/part_K.nc.cache) when rerun.
# Run it from the project folder; GRANFLOW=/path/to/venv/bin/granflow if not on PATH.
#SBATCH --job-name=granflow
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=granflow-%A_%a.log

set -euo pipefail

CONFIG=${1:?usage: sbatch [--array=0-(N-1)] slurm_array.sh CONFIG}
GRANFLOW=${GRANFLOW:-granflow}
OUT=${GRANFLOW_OUTPUT_DIR:-outputs}
mkdir -p "$OUT"

if [[ -n "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    # one shard: array task ids 0..N-1 -> shards 1..N of N
    N=${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT is not set: submit with --array=0-(N-1)}
    K=$((SLURM_ARRAY_TASK_ID + 1))
    exec "$GRANFLOW" sweep "$CONFIG" --shard "$K/$N" -o "$OUT/part_$K.nc" \
        --workers "${SLURM_CPUS_PER_TASK:-1}" --quiet
else
    # the merge step, after every shard
    N=${GRANFLOW_SHARDS:?set GRANFLOW_SHARDS=N (the number of array tasks) for the merge job}
    parts=()
    for ((K = 1; K <= N; K++)); do
        parts+=("$OUT/part_$K.nc")
    done
    stem=$(basename "$CONFIG" .toml)
    exec "$GRANFLOW" merge "${parts[@]}" -o "$OUT/$stem.nc"
fi
