#!/usr/bin/env bash
# Distance matrix as a Slurm array job: one array task per block of rows,
# then a dependent job that merges them.
#
# Submit (N shards, here 16):
#   N=16
#   jid=$(sbatch --parsable --array=0-$((N-1)) --export=ALL,N=$N,LEVEL=body,METRIC=elastic,\
#   MOTIONS=$PWD/out/motions.jsonl,KEYFRAMES=$PWD/out/keyframes.jsonl,OUT=$PWD/out/dist-body.csv \
#     scripts/shards/slurm-array.sbatch)
#   sbatch --dependency=afterok:$jid --export=ALL,MERGE=1,OUT=$PWD/out/dist-body.csv \
#     scripts/shards/slurm-array.sbatch
#
# SLURM_ARRAY_TASK_ID is the 0-based shard index I of `--shard I/N` (use
# --array=0-(N-1), not 1-N). Paths must be on a file system every node sees.
#SBATCH --job-name=elastic-matrix
#SBATCH --cpus-per-task=8
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=elastic-%A_%a.log
set -euo pipefail
parts="$OUT.parts"

if [ "${MERGE:-0}" = 1 ]; then
  # The dependent job: exactly the bytes of an unsharded run, or a clear
  # error (exit 2) naming the missing or doubled rows.
  elastic merge -o "$OUT" "$parts"/part-*.csv
  rm -r "$parts"
  exit 0
fi

mkdir -p "$parts"
# -j matches the cores Slurm gave the task; the bytes do not depend on it.
elastic matrix --level "$LEVEL" --metric "$METRIC" \
  --motions "$MOTIONS" --keyframes "$KEYFRAMES" \
  --shard "$SLURM_ARRAY_TASK_ID/$N" -j "${SLURM_CPUS_PER_TASK:-1}" \
  -o "$parts/part-$SLURM_ARRAY_TASK_ID.csv"
