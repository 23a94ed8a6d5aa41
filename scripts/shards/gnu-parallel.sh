#!/usr/bin/env bash
# Distance matrix over several hosts with GNU parallel.
#
# Each job runs `elastic matrix --shard I/N` for one block of rows (I is
# 0-based) and writes its own CSV; `elastic merge` then joins the blocks into
# exactly the bytes one machine would have written, checking that every row
# is covered once and that all shards used the same parameters
# (<shard>.params.json).
#
# Usage: shards/gnu-parallel.sh LEVEL METRIC MOTIONS KEYFRAMES OUT [N] [HOSTS]
#   HOSTS: GNU parallel --sshlogin list, e.g. "8/node1,8/node2,:" (":" = here).
#   Every host needs `elastic` on its PATH and the inputs and output folder
#   at the same paths (a shared file system); otherwise add --transferfile
#   and --return to the parallel line.
# Example:
#   shards/gnu-parallel.sh body elastic out/motions.jsonl out/keyframes.jsonl \
#     out/dist-body.csv 16 "4/node1,4/node2"
set -euo pipefail
level=$1 metric=$2 motions=$3 keyframes=$4 out=$5
n=${6:-8}
hosts=${7:-:}
parts="$out.parts"
mkdir -p "$parts"

# One job per shard; -j1 per host slot keeps each elastic to its own cores
# (elastic itself uses every core of its host unless -j is given).
seq 0 $((n - 1)) | parallel --sshlogin "$hosts" --halt now,fail=1 \
  elastic matrix --level "$level" --metric "$metric" \
    --motions "$motions" --keyframes "$keyframes" \
    --shard "{}/$n" -o "$parts/part-{}.csv"

# Shards may be listed in any order; merge refuses gaps, overlaps or
# mismatched headers/parameters, and writes OUT and OUT.params.json atomically.
elastic merge -o "$out" "$parts"/part-*.csv
rm -r "$parts"
