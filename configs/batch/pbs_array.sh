#!/bin/bash
# A granflow sweep as a PBS job array: N disjoint shards, then one merge job.
#
#   N=8
#   jid=$(qsub -J 0-$((N - 1)) -v CONFIG=configs/large.toml,GRANFLOW_SHARDS=$N \
#       configs/batch/pbs_array.sh)
#   qsub -W depend=afterok:$jid -N granflow-merge -v CONFIG=configs/large.toml,GRANFLOW_SHARDS=$N \
#       configs/batch/pbs_array.sh
#
# (Torque: `qsub -t 0-7` instead of `-J 0-7`; PBS_ARRAYID is read as well.)  Sub-job i
# (0-based, PBS_ARRAY_INDEX) computes shard K = i + 1 of N (`granflow sweep CONFIG
# --shard K/N`) into outputs/part_K.nc; the job submitted without -J joins the parts with
# `granflow merge` into outputs/<config stem>.nc.  N is GRANFLOW_SHARDS (PBS does not tell
# a sub-job the size of its array), so pass it to both submissions: -v ...,GRANFLOW_SHARDS=$N.
# A killed shard keeps its finished tasks in outputs/part_K.nc.cache: submit the same two
# commands again (the whole array, or `-J` with the failed indices): a finished shard is
# left alone (--skip-complete), an unfinished one resumes from its cache.  The merge can be
# submitted by itself (the second command without -W) once every part is there.
# This script is checked as text only (Debian ships no PBS server to test it against);
# the same commands are run against a real SLURM in tests/slurm/.
#PBS -N granflow
#PBS -l select=1:ncpus=2:mem=4gb
#PBS -l walltime=02:00:00
#PBS -j oe

set -euo pipefail

cd "${PBS_O_WORKDIR:-.}"
CONFIG=${CONFIG:-${1:-}}
: "${CONFIG:?pass the config with qsub -v CONFIG=path/to/config.toml}"
N=${GRANFLOW_SHARDS:?pass the number of shards with qsub -v ...,GRANFLOW_SHARDS=N}
GRANFLOW=${GRANFLOW:-granflow}
OUT=${GRANFLOW_OUTPUT_DIR:-outputs}
mkdir -p "$OUT"
INDEX=${PBS_ARRAY_INDEX:-${PBS_ARRAYID:-}}

if [[ -n "$INDEX" ]]; then
    # one shard: sub-job indices 0..N-1 -> shards 1..N of N
    K=$((INDEX + 1))
    exec "$GRANFLOW" sweep "$CONFIG" --shard "$K/$N" -o "$OUT/part_$K.nc" \
        --workers "${NCPUS:-1}" --skip-complete --quiet
else
    # the merge step, after every shard
    parts=()
    for ((K = 1; K <= N; K++)); do
        parts+=("$OUT/part_$K.nc")
    done
    stem=$(basename "$CONFIG" .toml)
    exec "$GRANFLOW" merge "${parts[@]}" -o "$OUT/$stem.nc" --overwrite
fi
